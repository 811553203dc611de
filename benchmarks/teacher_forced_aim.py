"""Does a trained pick-and-place wrench policy push towards a seat it sees off to the side? Teacher-forced.

On the carry's last stretch of demonstration episodes (fingers closed, the tcp at least `--min_height_m` up and
between `--from_y_m` and `--before_seat_m` short of the seat along the carry's +y, base frame), the policy sees the
recorded observation and predicts a chunk. Its first action's fx is set against the recorded fx, and both are
fitted by least squares on the seat's x offset from the tcp and the tcp's x velocity (N per m, N per m/s): the
offset's coefficient is the gain with which each pushes the part along the rail towards the seat. A policy whose
gain falls well below the demonstrations' under-corrects even on the frames it learnt from.

    python benchmarks/teacher_forced_aim.py --run /work/runs/fuse --json results/teacher_forced_aim/fuse_clipping
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from teacher_forced_press import predicted_first_actions  # noqa: E402

from wrench_act.provenance import provenance, write_result  # noqa: E402

SETTINGS = ("episode_stride", "frame_stride", "min_height_m", "from_y_m", "before_seat_m")


def fit(offset_m: np.ndarray, velocity_m_s: np.ndarray, fx_n: np.ndarray) -> dict[str, float]:
    """fx = a * offset + b * velocity + c, by least squares."""
    design = np.column_stack([offset_m, velocity_m_s, np.ones(len(offset_m))])
    a, b, c = np.linalg.lstsq(design, fx_n, rcond=None)[0]
    return {"n_per_m_offset": round(float(a), 1), "ns_per_m_velocity": round(float(b), 1), "n": round(float(c), 2)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--run", type=Path, required=True, help="a wrench-act-demo output folder (dataset/, train/)")
    p.add_argument("--checkpoint", default="last", help="the checkpoint folder under train/checkpoints/")
    p.add_argument("--episode_stride", type=int, default=5, help="every k-th demonstration episode")
    p.add_argument("--frame_stride", type=int, default=2, help="every k-th frame of the stretch")
    p.add_argument("--min_height_m", type=float, default=0.11)
    p.add_argument("--from_y_m", type=float, default=-0.03)
    p.add_argument("--before_seat_m", type=float, default=0.02)
    p.add_argument("--json", type=Path, required=True, help="writes <json>.json")
    args = p.parse_args()
    started = provenance()
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset("local/teacher_forced_aim", root=args.run / "dataset", video_backend="pyav")
    table = dataset.hf_dataset.with_format("numpy")
    state = np.stack(table["observation.state"]).astype(float)
    objects = np.stack(table["twin.object_positions"]).astype(float)
    recorded = np.stack(table["action"]).astype(float)
    episode_of = np.asarray(table["episode_index"])
    column = {
        key: {name: i for i, name in enumerate(dataset.meta.features[key]["names"])}
        for key in ("action", "observation.state", "twin.object_positions")
    }
    fx = column["action"]["wrench.fx"]
    ee_x, ee_y, ee_z = (column["observation.state"][f"ee.{axis}"] for axis in "xyz")
    ee_vx, gripper_pos = column["observation.state"]["ee_vel.x"], column["observation.state"]["gripper.pos"]
    place_x, place_y = column["twin.object_positions"]["place.x"], column["twin.object_positions"]["place.y"]
    frames: list[int] = []
    for episode in range(0, int(episode_of.max()) + 1, args.episode_stride):
        rows = np.flatnonzero(episode_of == episode)
        seat_y = objects[rows[0], place_y]
        on_stretch = (
            (state[rows, gripper_pos] > 0.5)
            & (state[rows, ee_z] > args.min_height_m)
            & (state[rows, ee_y] > args.from_y_m)
            & (state[rows, ee_y] < seat_y - args.before_seat_m)
        )
        frames += rows[on_stretch][:: args.frame_stride].tolist()
    checkpoint = args.run / "train" / "checkpoints" / args.checkpoint / "pretrained_model"
    predicted = predicted_first_actions(checkpoint, dataset, frames)
    offset = objects[frames, place_x] - state[frames, ee_x]
    velocity = state[frames, ee_vx]
    report = {
        "run": str(args.run),
        "checkpoint": args.checkpoint,
        "settings": {k: getattr(args, k) for k in SETTINGS},
        "frames": len(frames),
        "seat_x_offset_std_mm": round(float(1e3 * offset.std()), 1),
        "recorded_fx_std_n": round(float(recorded[frames, fx].std()), 2),
        "fx_rms_error_n": round(float(np.sqrt(np.mean((predicted[:, fx] - recorded[frames, fx]) ** 2))), 2),
        "recorded_fit": fit(offset, velocity, recorded[frames, fx]),
        "predicted_fit": fit(offset, velocity, predicted[:, fx]),
    }
    write_result(args.json.with_suffix(".json"), report, started)
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
