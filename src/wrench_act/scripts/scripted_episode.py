"""Run one scripted demonstration on the twin through the public robot and teleoperator classes."""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
from wrench_act.sim.config_twin import self_reset_physics
from wrench_act.sim.demo_disturbance import DemoDisturbance, DisturbanceForce
from wrench_act.sim.twin import Ur5eTwin
from wrench_act.teleop.ur5e_bilateral_leader import UR5eBilateralLeader, UR5eBilateralLeaderConfig
from wrench_act.teleop.ur5e_vr_pose import UR5eVRPose, UR5eVRPoseConfig

STYLES = ("bilateral", "vr")


@dataclass
class ScriptedEpisode:
    success: bool
    sim_time_s: float  # to success, or the time limit
    p99_force_n: float  # 99th percentile of the TCP force magnitude


def run_scripted_episode(
    task: str,
    style: str,
    seed: int,
    on_step: Callable[[Ur5eTwin], None] | None = None,
    disturbance: DemoDisturbance = DemoDisturbance(),
) -> ScriptedEpisode:
    """One seeded episode of `task` by the scripted `style` operator, without cameras (the operators need none).
    `on_step` sees the twin after every 20 ms step (to measure what the episode does to the scene). The follower
    executes the operator's command with `disturbance` added, as `wrench-act-generate` does."""
    if style not in STYLES:
        raise ValueError(f"unknown operator style {style!r}; available: {list(STYLES)}")
    twin_id = f"scripted-{task}-{style}-{seed}"
    robot = UR5eFollower(
        UR5eFollowerConfig(
            task=task,
            seed=seed,
            action_space="wrench" if style == "bilateral" else "pose",
            camera_height=16,
            camera_width=16,
            twin_id=twin_id,
            twin_physics=self_reset_physics(),
        )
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
    try:
        period_s = robot.config.twin_physics.control_period_s
        push = DisturbanceForce(disturbance, seed, period_s)
        for _ in range(round(twin.task.time_limit_s / period_s)):
            obs = robot.get_observation()
            forces.append(float(np.linalg.norm([obs["ft.fx"], obs["ft.fy"], obs["ft.fz"]])))
            action = teleop.get_action()
            robot.send_action(push.disturb(action, robot.config.impedance))
            if on_step is not None:
                on_step(twin)
            if twin.is_success():
                success = True
                break
        return ScriptedEpisode(success, twin.time_s, float(np.percentile(forces, 99)))
    finally:
        robot.disconnect()
        teleop.disconnect()
