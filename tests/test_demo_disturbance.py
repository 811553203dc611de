"""The disturbance on the follower during demonstrations: an unsteady push of the stated size and correlation time,
the same push in both action spaces, and labels that stay the operator's command."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from wrench_act.control.impedance import ImpedanceGains, impedance_wrench
from wrench_act.features import POSE_ACTION_NAMES, WRENCH_ACTION_NAMES
from wrench_act.sim.demo_disturbance import DemoDisturbance, DisturbanceForce, disturbed_action

PERIOD_S = 0.02


def _forces(spec: DemoDisturbance, seed: int, steps: int) -> np.ndarray:
    push = DisturbanceForce(spec, seed, PERIOD_S)
    return np.array([push.step() for _ in range(steps)])


def test_disturbance_force_has_the_requested_spread_and_correlation_time() -> None:
    spec = DemoDisturbance(force_std_n=3.0, time_constant_s=0.3)
    forces = np.concatenate([_forces(spec, seed, 2000) for seed in range(20)])  # 800 s of pushing
    assert np.allclose(forces.std(axis=0), 3.0, rtol=0.08)
    assert np.allclose(forces.mean(axis=0), 0.0, atol=0.3)
    lag = round(0.3 / PERIOD_S)  # one correlation time: autocorrelation 1/e
    x = _forces(spec, 0, 200_000)[:, 0]
    autocorrelation = np.corrcoef(x[:-lag], x[lag:])[0, 1]
    assert autocorrelation == pytest.approx(np.exp(-1.0), abs=0.05)


def test_an_episodes_push_is_reproducible_from_its_scene_seed_and_differs_between_scenes() -> None:
    spec = DemoDisturbance(force_std_n=2.0)
    assert np.array_equal(_forces(spec, 7, 50), _forces(spec, 7, 50))
    assert not np.allclose(_forces(spec, 7, 50), _forces(spec, 8, 50))


def test_a_wrench_action_gets_the_push_on_its_force_and_nothing_else() -> None:
    action = dict(zip(WRENCH_ACTION_NAMES, [1.0, -2.0, 3.0, 0.1, 0.2, 0.3, 0.5], strict=True))
    push = np.array([4.0, -5.0, 6.0])
    out = disturbed_action(action, push, ImpedanceGains())
    assert [out[n] - action[n] for n in WRENCH_ACTION_NAMES] == pytest.approx([4.0, -5.0, 6.0, 0, 0, 0, 0])


def test_no_disturbance_leaves_the_command_as_the_operator_gave_it() -> None:
    action = dict(zip(WRENCH_ACTION_NAMES, [1.0, -2.0, 3.0, 0.1, 0.2, 0.3, 0.5], strict=True))
    assert DisturbanceForce(DemoDisturbance(), 0, PERIOD_S).disturb(action, ImpedanceGains()) == action


def test_a_pose_target_moves_by_the_offset_the_impedance_law_turns_into_the_same_force() -> None:
    gains = ImpedanceGains(kp_linear_n_m=(400.0, 500.0, 800.0))
    pose = np.array([0.4, -0.1, 0.3, 3.1, 0.1, -0.2])  # where the TCP is (m, rotation vector rad)
    target = pose + np.array([0.01, 0.0, -0.02, 0.0, 0.05, 0.0])
    action = dict(zip(POSE_ACTION_NAMES, [*target, 1.0], strict=True))
    push = np.array([3.0, -4.0, 2.0])
    out = disturbed_action(action, push, gains)
    moved = np.array([out[n] for n in POSE_ACTION_NAMES[:6]])
    zero = np.zeros(6)
    extra = impedance_wrench(moved, pose, zero, zero, gains) - impedance_wrench(target, pose, zero, zero, gains)
    assert extra == pytest.approx([3.0, -4.0, 2.0, 0.0, 0.0, 0.0], abs=1e-9)
    assert out["gripper.pos"] == 1.0


def test_a_disturbance_that_is_not_a_force_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="force_std_n"):
        DemoDisturbance(force_std_n=float("nan"))
    with pytest.raises(ValueError, match="time_constant_s"):
        DemoDisturbance(force_std_n=1.0, time_constant_s=0.0)


@pytest.mark.slow
def test_a_disturbed_demonstration_records_the_operators_command_while_the_follower_executes_the_push(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from wrench_act.robots.ur5e_follower import UR5eFollower
    from wrench_act.scripts.cli_args import InputError
    from wrench_act.scripts.generate import GenerateConfig, generate

    executed: list[list[float]] = []
    send_action = UR5eFollower.send_action

    def recording_send_action(self: UR5eFollower, action: dict) -> dict:
        executed.append([float(action[n]) for n in WRENCH_ACTION_NAMES])
        return send_action(self, action)

    monkeypatch.setattr(UR5eFollower, "send_action", recording_send_action)
    cfg = GenerateConfig(
        repo_id="local/disturbed",
        root=tmp_path / "ds",
        num_episodes=1,
        seed=3,
        camera_height=32,
        camera_width=48,
        keep_failures=True,
        disturbance_force_n=3.0,
        progress=False,
    )
    generate(cfg)
    ds = LeRobotDataset("local/disturbed", root=cfg.root)
    recorded = np.stack([np.asarray(a) for a in ds.hf_dataset["action"]])
    executed_arr = np.array(executed)
    assert len(recorded) == len(executed_arr) > 50
    difference = executed_arr - recorded
    assert np.allclose(difference[:, 3:], 0.0, atol=1e-5)  # torques and gripper as commanded
    expected = _forces(DemoDisturbance(3.0), cfg.seed, len(recorded))
    assert difference[:, :3] == pytest.approx(expected, abs=1e-4)  # exactly the episode's own push

    card = (cfg.root / "README.md").read_text()  # the hub card says the labels are not what was executed
    assert "| disturbance | a random push on the follower" in card and "standard deviation 3 N" in card

    with pytest.raises(InputError, match="disturbance_force_n"):  # a resume must not mix two disturbances
        generate(dataclasses.replace(cfg, num_episodes=2, disturbance_force_n=1.0))
