"""`wrench-act-convert`: a LeRobotDataset of one action space becomes a new one of the other (same observations).

pose -> wrench evaluates the impedance model on the recorded trajectory; wrench -> pose inverts it (the paper's
argmin). Observations, videos and episodes are copied unchanged with LeRobot's own dataset tools; only `action`
is replaced, with the other space's names. `meta/wrench_act_conversion.json` records how the dataset was made.
"""

import dataclasses
import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wrench_act.control.impedance import ImpedanceGains
from wrench_act.control.wrench_law import WrenchLawGains
from wrench_act.conversion import pose_to_wrench, wrench_to_pose
from wrench_act.dataset_card import CONVERSION_FILE, generation_record, write_card
from wrench_act.features import POSE_NAMES, STATE_NAMES, TWIST_NAMES, action_names, action_space_of
from wrench_act.scripts.cli_args import dataset_dir, flag, new_dir, parse_config, positive, run


def _space_of(names: list[str]) -> str:
    try:
        return action_space_of(names)
    except ValueError as e:
        from wrench_act.scripts.cli_args import InputError

        raise InputError(str(e)) from None


def convert_actions(
    actions: np.ndarray,
    states: np.ndarray,
    episodes: np.ndarray,
    source_space: str,
    gains: ImpedanceGains,
    dt: float,
    law_kd: np.ndarray | None,
) -> np.ndarray:
    """(N, 7) actions of the other space for every frame; the gripper column is copied."""
    pose_idx = [STATE_NAMES.index(n) for n in POSE_NAMES]
    twist_idx = [STATE_NAMES.index(n) for n in TWIST_NAMES]
    out = np.array(actions, dtype=np.float64)
    for ep in np.unique(episodes):
        rows = np.flatnonzero(episodes == ep)
        poses, twists = states[rows][:, pose_idx], states[rows][:, twist_idx]
        if source_space == "pose":
            out[rows, :6] = pose_to_wrench(actions[rows, :6], poses, twists, gains, dt, law_kd)
        else:
            out[rows, :6] = wrench_to_pose(actions[rows, :6], poses, twists, gains, dt, law_kd)
    return out.astype(np.float32)


def convert_dataset(
    src_repo_id: str,
    src_root: Path,
    dst_repo_id: str,
    dst_root: Path,
    gains: ImpedanceGains,
    law: WrenchLawGains | None = None,
) -> Path:
    """Write the converted dataset to `dst_root`; returns it."""
    from lerobot.datasets.dataset_tools import modify_features, recompute_stats
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    if dst_root.exists():
        raise FileExistsError(f"{dst_root} exists; choose a new --dst_root")
    src = LeRobotDataset(src_repo_id, root=src_root)
    names = list(src.meta.features["action"]["names"])
    source_space = _space_of(names)
    target_space = "wrench" if source_space == "pose" else "pose"
    table = src.hf_dataset.with_format("numpy")
    actions = np.stack(table["action"]).astype(np.float64)
    states = np.stack(table["observation.state"]).astype(np.float64)
    episodes = np.asarray(table["episode_index"])
    law_kd = None if law is None else law.as_vector()
    converted = convert_actions(actions, states, episodes, source_space, gains, 1.0 / src.meta.fps, law_kd)

    staging = dst_root.with_name(dst_root.name + ".staging")
    if staging.exists():
        shutil.rmtree(staging)
    without_action = modify_features(src, remove_features="action", output_dir=staging, repo_id=dst_repo_id)
    new_names = list(action_names(target_space))
    info = {"dtype": "float32", "shape": [7], "names": new_names}
    converted_ds = modify_features(
        without_action, add_features={"action": (converted, info)}, output_dir=dst_root, repo_id=dst_repo_id
    )
    recompute_stats(converted_ds)  # the new action needs normalization stats for training
    shutil.rmtree(staging)
    record = {
        "source": {"repo_id": src_repo_id, "root": str(src_root), "action_space": source_space},
        "action_space": target_space,
        "model": "w = Kp (x_des - x) + Kd (xdot_des - xdot), xdot_des = (x_des_t - x_des_{t-1}) / dt",
        "gains": dataclasses.asdict(gains),
        "execution_law_damping": None if law is None else dataclasses.asdict(law),
        "dt_s": 1.0 / src.meta.fps,
        "source_generation": generation_record(src_root),
    }
    (dst_root / "meta" / CONVERSION_FILE).write_text(json.dumps(record, indent=1))
    write_card(dst_root, dst_repo_id)
    return dst_root


_DEFAULT_GAINS = ImpedanceGains()


@dataclass
class ConvertConfig:
    """The flags of `wrench-act-convert`: source and destination, and the impedance model's gains."""

    src_repo_id: str
    # A local dataset folder (never the hub).
    src_root: Path = flag(check=dataset_dir)
    dst_repo_id: str = flag()
    # A new folder.
    dst_root: Path = flag(check=new_dir)
    kp_linear: float = flag(_DEFAULT_GAINS.kp_linear_n_m[0], check=positive)  # N/m, all three axes
    kp_angular: float = flag(_DEFAULT_GAINS.kp_angular_nm_rad[0], check=positive)  # Nm/rad
    kd_linear: float = flag(_DEFAULT_GAINS.kd_linear_ns_m[0], check=positive)  # Ns/m
    kd_angular: float = flag(_DEFAULT_GAINS.kd_angular_nms_rad[0], check=positive)  # Nms/rad
    # Do not account for the execution law's -Kd xdot (the bare impedance wrench).
    no_law_damping: bool = False

    def gains(self) -> ImpedanceGains:
        kp_linear, kp_angular = (self.kp_linear,) * 3, (self.kp_angular,) * 3
        return ImpedanceGains(kp_linear, kp_angular, (self.kd_linear,) * 3, (self.kd_angular,) * 3)


def main(argv: list[str] | None = None) -> None:
    a = parse_config(ConvertConfig, argv, "wrench-act-convert")
    law = None if a.no_law_damping else WrenchLawGains()

    def body() -> None:
        converted = convert_dataset(a.src_repo_id, a.src_root, a.dst_repo_id, a.dst_root, a.gains(), law)
        print(f"converted dataset: {converted}")

    run("wrench-act-convert", body)


if __name__ == "__main__":
    main()
