"""How tight can the twin's peg-in-hole be? Scripted operators at decreasing clearances, with solver health.

For each total clearance (hole width minus peg width) it runs seeded episodes of both scripted operators and
reports the success rate, the median time to success, and what the contact solver does with the gap:
- the deepest peg-into-wall penetration seen (m) and the largest peg-wall normal force (N): soft contacts let
  the peg sink into a wall under load, and a gap smaller than that penetration is not resolved as a gap;
- MuJoCo's warnings (bad accelerations, full contact buffers) and non-finite states.

Run: `.venv/bin/python benchmarks/peg_clearance.py --episodes 20`. No cameras; about 2 s per episode.
"""

import argparse
import functools
import time

import mujoco
import numpy as np

from wrench_act.scripts.scripted_episode import STYLES, run_scripted_episode
from wrench_act.sim import tasks
from wrench_act.sim.tasks.peg_insertion import HOLE_WALLS, PegInsertion, PegInsertionParams
from wrench_act.sim.twin import Ur5eTwin
from wrench_act.stats import wilson_interval

CLEARANCES_M = (0.001, 0.0005, 0.0002, 0.0001, 0.00005, 0.00002)


class SolverHealth:
    """Accumulates, over 20 ms steps, the deepest peg-wall penetration and MuJoCo's warning counts."""

    def __init__(self) -> None:
        self.max_penetration_m = 0.0
        self.max_wall_force_n = 0.0
        self.warnings = 0
        self.finite = True
        self._ids: tuple[int, set[int]] | None = None  # peg geom, wall geoms: resolved on the first step

    def __call__(self, twin: Ur5eTwin) -> None:
        m, d = twin.model, twin.data
        if self._ids is None:
            self._ids = m.geom("peg").id, {m.geom(name).id for name, _ in HOLE_WALLS}
        peg, walls = self._ids
        wrench = np.zeros(6)
        for i, c in enumerate(d.contact[: d.ncon]):
            if {c.geom1, c.geom2} & walls and peg in (c.geom1, c.geom2):
                self.max_penetration_m = max(self.max_penetration_m, -float(c.dist))
                mujoco.mj_contactForce(m, d, i, wrench)
                self.max_wall_force_n = max(self.max_wall_force_n, float(wrench[0]))
        self.warnings = int(sum(d.warning[i].number for i in range(mujoco.mjtWarning.mjNWARNING)))
        self.finite &= bool(np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all())


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--clearances-mm", type=float, nargs="+", default=[1000 * c for c in CLEARANCES_M])
    args = p.parse_args()
    print(
        f"{'clearance':>10s} {'style':10s} {'success':>9s} {'95% CI':>11s} {'median t':>9s} "
        f"{'max penetration':>16s} {'at wall force':>14s} {'warnings':>9s} {'finite':>7s}"
    )
    for clearance_mm in args.clearances_mm:
        params = PegInsertionParams(clearance_m=clearance_mm / 1000)
        # The twin builds its task from the registry by name; this process's registry gets the resized hole.
        tasks.TASKS["peg_insertion"] = functools.partial(PegInsertion, params)
        for style in STYLES:
            t0 = time.perf_counter()
            healths, results = [], []
            for k in range(args.episodes):
                health = SolverHealth()
                results.append(run_scripted_episode("peg_insertion", style, args.seed + k, on_step=health))
                healths.append(health)
            n_ok = sum(r.success for r in results)
            lo, hi = wilson_interval(n_ok, len(results))
            t_ok = [r.sim_time_s for r in results if r.success]
            print(
                f"{clearance_mm:8.3f}mm {style:10s} {n_ok:3d}/{len(results):<5d} {100 * lo:4.0f}-{100 * hi:3.0f} % "
                f"{np.median(t_ok) if t_ok else float('nan'):8.2f}s "
                f"{1000 * max(h.max_penetration_m for h in healths):13.3f} mm "
                f"{max(h.max_wall_force_n for h in healths):12.1f} N "
                f"{sum(h.warnings for h in healths):9d} {all(h.finite for h in healths)!s:>7s}"
                f"   ({time.perf_counter() - t0:.0f} s wall)",
                flush=True,
            )


if __name__ == "__main__":
    main()
