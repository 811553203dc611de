"""Success rate of the scripted operators (bilateral wrench and VR pose) on every twin task, seeded episodes.

Run: `.venv/bin/python benchmarks/operator_success.py --episodes 50`. No cameras are rendered (the operators
do not look at images), so 50 episodes per task and style take about a minute.
"""

import argparse
import time

import numpy as np

from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
from wrench_act.sim.tasks import TASKS
from wrench_act.stats import wilson_interval
from wrench_act.teleop.ur5e_bilateral_leader import UR5eBilateralLeader, UR5eBilateralLeaderConfig
from wrench_act.teleop.ur5e_vr_pose import UR5eVRPose, UR5eVRPoseConfig


def run_episode(task: str, style: str, seed: int) -> tuple[bool, float, float]:
    """(success, simulated time to success or the limit in s, 99th-percentile TCP force in N)."""
    twin_id = f"bench-{task}-{style}-{seed}"
    space = "wrench" if style == "bilateral" else "pose"
    robot = UR5eFollower(
        UR5eFollowerConfig(task=task, seed=seed, action_space=space, camera_height=16, camera_width=16, twin_id=twin_id)
    )
    if style == "bilateral":
        teleop = UR5eBilateralLeader(UR5eBilateralLeaderConfig(task=task, seed=seed, twin_id=twin_id))
    else:
        teleop = UR5eVRPose(UR5eVRPoseConfig(task=task, seed=seed, twin_id=twin_id))
    teleop.connect()
    robot.connect()
    robot.cameras = {}
    twin = robot.arm.twin
    forces, success = [], False
    for _ in range(round(twin.task.time_limit_s * 50)):
        obs = robot.get_observation()
        forces.append(float(np.linalg.norm([obs["ft.fx"], obs["ft.fy"], obs["ft.fz"]])))
        robot.send_action(teleop.get_action())
        if twin.is_success():
            success = True
            break
    elapsed = twin.time_s
    robot.disconnect()
    teleop.disconnect()
    return success, elapsed, float(np.percentile(forces, 99))


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    print(f"{'task':22s} {'style':10s} {'success':>9s} {'95% CI':>12s} {'median t':>9s} {'median p99 F':>13s}")
    for task in TASKS:
        for style in ("bilateral", "vr"):
            t0 = time.perf_counter()
            results = [run_episode(task, style, args.seed + k) for k in range(args.episodes)]
            n_ok = sum(r[0] for r in results)
            lo, hi = wilson_interval(n_ok, len(results))
            print(
                f"{task:22s} {style:10s} {n_ok:3d}/{len(results):<5d} {100 * lo:5.0f}-{100 * hi:3.0f} % "
                f"{np.median([r[1] for r in results]):8.2f}s {np.median([r[2] for r in results]):11.1f} N"
                f"   ({time.perf_counter() - t0:.0f} s wall)"
            )


if __name__ == "__main__":
    main()
