"""Commanded force in wrench-action datasets: the median over episodes of each episode's 99th-percentile
|F_cmd| (N), the paper's contact-force statistic applied to the action rather than the measured force.

Run on the study data: `.venv/bin/python benchmarks/commanded_force.py data/study` (compares every
`<task>_bilateral` with `<task>_vr_wrench`, the VR data converted to wrenches, when both exist).
"""

import argparse
from pathlib import Path

import numpy as np

from wrench_act.scripts.generate_study import converted_name
from wrench_act.sim.tasks import TRAINING_TASKS


def episode_p99_force_n(root: Path) -> np.ndarray:
    """Per-episode 99th percentile of the commanded force magnitude (N) of a wrench-action dataset."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    table = LeRobotDataset(f"local/{root.name}", root=root).hf_dataset.with_format("numpy")
    force_n = np.linalg.norm(np.stack(table["action"])[:, :3], axis=1)
    episodes = np.asarray(table["episode_index"])
    return np.array([np.percentile(force_n[episodes == e], 99) for e in np.unique(episodes)])


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("study_root", type=Path)
    args = p.parse_args()
    print(f"{'task':22s} {'bilateral wrench':>26s} {'VR converted to wrench':>26s}")
    for task in TRAINING_TASKS:
        roots = (args.study_root / f"{task}_bilateral", args.study_root / converted_name(task, "vr"))
        if not all(r.exists() for r in roots):
            continue
        cells = []
        for root in roots:
            p99 = episode_p99_force_n(root)
            q1, med, q3 = np.percentile(p99, [25, 50, 75])
            cells.append(f"{med:6.1f} N (IQR {q1:.1f}-{q3:.1f})")
        print(f"{task:22s} {cells[0]:>26s} {cells[1]:>26s}")


if __name__ == "__main__":
    main()
