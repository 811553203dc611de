"""Can a policy that perceives perfectly imitate a task's scripted bilateral expert? Closed-loop rollouts of an MLP
fitted on the expert's demonstrations, with the 19 state values and the task's object positions from the twin
(`Task.oracle_keys`) as inputs, and the 7-D wrench action (gripper included) as output.

An expert whose decisions rest on what a policy observes gives a predictor that succeeds in closed loop; one that
decides from timers or from information the inputs lack gives a predictor that stalls where those decisions fall.
This separates the expert's imitability from the camera's perception before any ACT training.

Like ACT with `n_action_steps`, the predictor outputs a chunk of `--action_steps` actions per observation and runs
them all before observing again (1 = a per-step policy).

Run: `.venv/bin/python benchmarks/oracle_imitation.py --task fuse_clipping --episodes 50 --rollouts 20 \
    --json results/oracle_imitation/fuse_clipping.json`
(about 10 minutes on 2 cores).
"""

import argparse
import time
from pathlib import Path

import numpy as np
import torch
from action_predictability import fit_mlp

from wrench_act.features import STATE_NAMES, WRENCH_ACTION_NAMES
from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
from wrench_act.sim.tasks import make_task
from wrench_act.stats import wilson_interval
from wrench_act.teleop.ur5e_bilateral_leader import UR5eBilateralLeader, UR5eBilateralLeaderConfig

FPS = 50


def _connect_robot(task: str, seed: int, twin_id: str) -> UR5eFollower:
    robot = UR5eFollower(UR5eFollowerConfig(task=task, seed=seed, camera_height=16, camera_width=16, twin_id=twin_id))
    robot.connect()
    robot.cameras = {}  # the predictor reads no image
    return robot


def _observation(robot: UR5eFollower) -> np.ndarray:
    """The 19 state values and the task's object positions (m, base frame) from the twin."""
    obs = robot.get_observation()
    twin = robot.arm.twin
    oracle = twin.task.oracle_state(twin.model, twin.data)
    return np.concatenate([[obs[name] for name in STATE_NAMES], oracle])


def record_demonstration(task: str, seed: int) -> dict[str, np.ndarray]:
    """One scripted bilateral episode: inputs (T, 19 + 3 k), actions (T, 7), and whether the expert succeeded."""
    twin_id = f"oracle-imitation-demo-{task}-{seed}-{time.monotonic_ns()}"
    teleop = UR5eBilateralLeader(UR5eBilateralLeaderConfig(task=task, seed=seed, twin_id=twin_id))
    teleop.connect()
    robot = _connect_robot(task, seed, twin_id)
    rows: dict[str, list] = {"inputs": [], "actions": []}
    try:
        for _ in range(round(robot.arm.twin.task.time_limit_s * FPS)):
            rows["inputs"].append(_observation(robot))
            action = teleop.get_action()
            rows["actions"].append([action[name] for name in WRENCH_ACTION_NAMES])
            robot.send_action(action)
            if robot.arm.twin.is_success():
                break
        success = bool(robot.arm.twin.is_success())
    finally:
        robot.disconnect()
        teleop.disconnect()
    return {"inputs": np.asarray(rows["inputs"]), "actions": np.asarray(rows["actions"]), "success": success}


def chunk_targets(actions: np.ndarray, steps: int) -> np.ndarray:
    """(T, 7 * steps): at each frame the next `steps` actions, the last one repeated past the episode's end."""
    padded = np.concatenate([actions, np.repeat(actions[-1:], steps - 1, axis=0)])
    return np.concatenate([padded[k : k + len(actions)] for k in range(steps)], axis=1)


def rollout(task: str, predict, steps: int, seed: int) -> dict:
    """One closed-loop episode of the predictor on scene `seed`: success and how far it got."""
    robot = _connect_robot(task, seed, f"oracle-imitation-{task}-{seed}-{time.monotonic_ns()}")
    twin = robot.arm.twin
    held, frames, chunk, fz_cmd = False, 0, [], []
    try:
        for frames in range(1, round(twin.task.time_limit_s * FPS) + 1):
            if not chunk:
                chunk = list(predict(_observation(robot)[None])[0].reshape(steps, len(WRENCH_ACTION_NAMES)))
            action = chunk.pop(0)
            fz_cmd.append(float(action[WRENCH_ACTION_NAMES.index("wrench.fz")]))
            robot.send_action(dict(zip(WRENCH_ACTION_NAMES, map(float, action), strict=True)))
            held = held or bool(getattr(twin.task, "is_held", lambda m, d: False)(twin.model, twin.data))
            if twin.is_success():
                break
        return {
            "seed": seed,
            "success": bool(twin.is_success()),
            "ever_held_part": held,
            "done": bool(twin.goal().get("done", False)),
            "time_s": round(frames / FPS, 2),
            "final_tcp_z_mm": round(1000 * float(robot.arm.read_state().tcp_pose[2]), 1),
            "median_fz_cmd_last_s_n": round(float(np.median(fz_cmd[-FPS:])), 2),
        }
    finally:
        robot.disconnect()


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--task", default="fuse_clipping")
    p.add_argument("--episodes", type=int, default=50, help="expert demonstrations to fit on (seeds from --seed)")
    p.add_argument("--rollouts", type=int, default=20, help="closed-loop episodes, unseen seeds")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--eval-seed", type=int, default=100_000)
    p.add_argument("--action-steps", type=int, nargs="+", default=[1, 10], help="actions run per prediction")
    p.add_argument("--steps", type=int, default=3000, help="MLP optimisation steps")
    p.add_argument("--label", default="", help="a name for the operator version measured (stored in the JSON)")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args()
    torch.set_num_threads(2)

    t0 = time.perf_counter()
    demos = [record_demonstration(args.task, args.seed + k) for k in range(args.episodes)]
    inputs = np.concatenate([d["inputs"] for d in demos])
    expert_wins = sum(d["success"] for d in demos)
    print(f"{args.task}: expert {expert_wins}/{len(demos)}, {len(inputs)} frames, {time.perf_counter() - t0:.0f} s")
    result: dict = {
        "task": args.task,
        "label": args.label,
        "demonstrations": args.episodes,
        "expert_successes": expert_wins,
        "demo_seeds": [args.seed, args.seed + args.episodes - 1],
        "eval_seeds": [args.eval_seed, args.eval_seed + args.rollouts - 1],
        "inputs": list(STATE_NAMES) + make_task(args.task).oracle_state_names(),
        "mlp_steps": args.steps,
        "predictors": {},
    }
    for steps in args.action_steps:
        targets = np.concatenate([chunk_targets(d["actions"], steps) for d in demos])
        predict = fit_mlp(inputs, targets, args.steps, args.seed)
        episodes = [rollout(args.task, predict, steps, args.eval_seed + k) for k in range(args.rollouts)]
        wins = sum(e["success"] for e in episodes)
        lo, hi = wilson_interval(wins, len(episodes))
        result["predictors"][f"{steps}_actions_per_prediction"] = summary = {
            "successes": wins,
            "rollouts": len(episodes),
            "wilson95": [round(lo, 3), round(hi, 3)],
            "ever_held_part": sum(e["ever_held_part"] for e in episodes),
            "done": sum(e["done"] for e in episodes),
            "episodes": episodes,
        }
        print(f"{steps:2d} actions per prediction: success {wins}/{len(episodes)} ({100 * lo:.0f}-{100 * hi:.0f} %),"
              f" held the part {summary['ever_held_part']}, done {summary['done']}"
              f" ({time.perf_counter() - t0:.0f} s)", flush=True)  # fmt: skip
    if args.json is not None:
        from wrench_act.provenance import write_result

        write_result(args.json, result)


if __name__ == "__main__":
    main()
