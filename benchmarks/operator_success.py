"""Success rate of the scripted operators (bilateral wrench and VR pose) on every twin task, seeded episodes.

Run: `.venv/bin/python benchmarks/operator_success.py --episodes 50`. No cameras are rendered (the operators
do not look at images), so 50 episodes per task and style take about a minute.
"""

import argparse
import time
from pathlib import Path

import numpy as np

from wrench_act.scripts.scripted_episode import STYLES, run_scripted_episode
from wrench_act.sim.demo_disturbance import DemoDisturbance
from wrench_act.sim.tasks import TASKS
from wrench_act.stats import wilson_interval


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--tasks", nargs="+", default=list(TASKS), choices=list(TASKS))
    p.add_argument("--json", type=Path, default=None, help="write the result here")
    p.add_argument("--disturbance_n", type=float, default=0.0, help="per-axis std of the follower's push (N)")
    p.add_argument("--disturbance_time_constant_s", type=float, default=0.3, help="its correlation time (s)")
    args = p.parse_args()
    disturbance = DemoDisturbance(args.disturbance_n, args.disturbance_time_constant_s)
    rows = []
    print(f"{'task':22s} {'style':10s} {'success':>9s} {'95% CI':>12s} {'median t':>9s} {'median p99 F':>13s}")
    for task in args.tasks:
        for style in STYLES:
            t0 = time.perf_counter()
            results = [
                run_scripted_episode(task, style, args.seed + k, disturbance=disturbance) for k in range(args.episodes)
            ]
            n_ok = sum(r.success for r in results)
            lo, hi = wilson_interval(n_ok, len(results))
            rows.append(
                {
                    "task": task,
                    "style": style,
                    "successes": n_ok,
                    "episodes": len(results),
                    "seeds": [args.seed, args.seed + args.episodes - 1],
                    "disturbance_force_n": args.disturbance_n,
                    "disturbance_time_constant_s": args.disturbance_time_constant_s,
                    "wilson95": [round(lo, 3), round(hi, 3)],
                    "failed_seeds": [args.seed + k for k, r in enumerate(results) if not r.success],
                    "median_time_s": round(float(np.median([r.sim_time_s for r in results])), 2),
                    "median_p99_force_n": round(float(np.median([r.p99_force_n for r in results])), 1),
                }
            )
            print(
                f"{task:22s} {style:10s} {n_ok:3d}/{len(results):<5d} {100 * lo:5.0f}-{100 * hi:3.0f} % "
                f"{np.median([r.sim_time_s for r in results]):8.2f}s "
                f"{np.median([r.p99_force_n for r in results]):11.1f} N"
                f"   ({time.perf_counter() - t0:.0f} s wall)"
            )
    if args.json is not None:
        from wrench_act.provenance import write_result

        write_result(args.json, {"operators": rows})


if __name__ == "__main__":
    main()
