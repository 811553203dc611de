"""Wall time of stock `lerobot-eval` on the twin against `--eval.batch_size` (LeRobot's async vector env).

Run: `.venv/bin/python benchmarks/eval_batch.py --checkpoint <pretrained_model> --task peg_insertion
--episodes 10 --batch_sizes 1 2 --json results/eval_batch/<name>.json`. Every batch size evaluates the same
scenes (from `--seed`) with the checkpoint's recipe settings; the per-scene outcomes are reported beside the
time, since batched inference may change the numbers in the last bits.
"""

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from wrench_act.scripts.demo import evaluate_policy


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--checkpoint", type=Path, required=True)
    p.add_argument("--task", default="peg_insertion")
    p.add_argument("--action_space", default="wrench", choices=("wrench", "pose"))
    p.add_argument("--camera_size", type=int, nargs=2, default=(96, 128))
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seed", type=int, default=100_000)
    p.add_argument("--n_action_steps", type=int, default=10)
    p.add_argument("--batch_sizes", type=int, nargs="+", default=[1, 2])
    p.add_argument("--json", type=Path, default=None, help="write the result here")
    args = p.parse_args()
    rows = []
    for batch_size in args.batch_sizes:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            episodes = evaluate_policy(
                args.checkpoint,
                device="cpu",
                task=args.task,
                action_space=args.action_space,
                camera_size=tuple(args.camera_size),
                episodes=args.episodes,
                seed=args.seed,
                eval_dir=Path(tmp),
                log_path=Path(tmp) / "eval.log",
                policy_arguments=[f"--policy.n_action_steps={args.n_action_steps}"],
                batch_size=batch_size,
            )
            wall_s = time.perf_counter() - t0
        sim_s = sum(e["sim_time_s"] for e in episodes)
        rows.append(
            {
                "batch_size": batch_size,
                "wall_s": round(wall_s, 1),
                "sim_s": round(sim_s, 1),
                "real_time_x": round(sim_s / wall_s, 2),
                "successes": sum(bool(e["success"]) for e in episodes),
                "per_scene_success": [bool(e["success"]) for e in episodes],
                "median_p99_force_n": round(float(np.median([e["p99_force_n"] for e in episodes])), 2),
            }
        )
        print(
            f"batch {batch_size}: {wall_s:6.1f} s for {args.episodes} episodes ({sim_s / wall_s:.2f}x real time), "
            f"{rows[-1]['successes']}/{args.episodes} successes",
            flush=True,
        )
    base = rows[0]["wall_s"]
    for row in rows:
        row["speedup_vs_first"] = round(base / row["wall_s"], 2)
    if args.json is not None:
        from wrench_act.provenance import write_result

        write_result(args.json, {"task": args.task, "episodes": args.episodes, "seed": args.seed, "runs": rows})


if __name__ == "__main__":
    main()
