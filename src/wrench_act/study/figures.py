"""The study's figures: each a matplotlib PNG with a CSV of the numbers drawn in it, side by side in one folder.

matplotlib is imported when a figure is drawn (`pip install 'lerobot-robot-wrench-act[study]'`).
"""

import csv
from pathlib import Path

import numpy as np

from wrench_act.study.analysis import Rate, rate
from wrench_act.study.cells import CellResult, find


def _pyplot():
    try:
        import matplotlib
    except ImportError as exc:
        raise ImportError("the study's figures need matplotlib: pip install 'lerobot-robot-wrench-act[study]'") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


RATE_COLUMNS = ["successes", "trials", "rate", "wilson_lo", "wilson_hi"]


def _rate_columns(r: Rate) -> list:
    lo, hi = r.interval
    return [r.successes, r.trials, f"{r.value:.4f}", f"{lo:.4f}", f"{hi:.4f}"]


def _save(plt, fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _write_csv(path: Path, header: list[str], rows: list[list]) -> None:
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)


def success_heatmap(table: dict[str, dict[str, Rate]], policies: list[str], out_dir: Path) -> Path:
    """Success per task and policy, coloured by rate, each cell labelled with its rate and Wilson interval."""
    plt = _pyplot()
    tasks = list(table)
    values = np.full((len(tasks), len(policies)), np.nan)
    rows = []
    for i, task in enumerate(tasks):
        for j, policy in enumerate(policies):
            r = table[task].get(policy)
            if r is not None:
                values[i, j] = r.value
                rows.append([task, policy, *_rate_columns(r)])
    _write_csv(out_dir / "success_table.csv", ["task", "policy", *RATE_COLUMNS], rows)
    fig, ax = plt.subplots(figsize=(1.6 * len(policies) + 2.5, 0.6 * len(tasks) + 1.5))
    ax.imshow(values, vmin=0.0, vmax=1.0, cmap="viridis", aspect="auto")
    for i, task in enumerate(tasks):
        for j, policy in enumerate(policies):
            r = table[task].get(policy)
            if r is not None:
                lo, hi = r.interval
                label = f"{100 * r.value:.0f} %\n{100 * lo:.0f}-{100 * hi:.0f}"
                ax.text(j, i, label, ha="center", va="center", color="w" if r.value < 0.6 else "k", fontsize=8)
    ax.set_xticks(range(len(policies)), policies)
    ax.set_yticks(range(len(tasks)), [t.replace("_", " ") for t in tasks])
    ax.set_title("Success (95 % Wilson interval)")
    return _save(plt, fig, out_dir / "success_table.png")


def contact_force_distributions(cells: list[CellResult], tasks: list[str], policies: list[str], out_dir: Path) -> Path:
    """Per task, the distribution over rollouts of the p99 measured force magnitude, one box per policy."""
    plt = _pyplot()
    rows = [
        [c.task, c.policy, e.seed, int(e.success), f"{e.p99_force_n:.3f}"]
        for task in tasks
        for policy in policies
        if (c := find(cells, task, policy)) is not None
        for e in c.episodes
    ]
    _write_csv(out_dir / "contact_force.csv", ["task", "policy", "seed", "success", "p99_force_n"], rows)
    fig, axes = plt.subplots(1, len(tasks), figsize=(3.0 * len(tasks), 3.2), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        present = [p for p in policies if find(cells, task, p) is not None]
        data = [[e.p99_force_n for e in find(cells, task, p).episodes] for p in present]
        if data:
            ax.boxplot(data, tick_labels=present)
        ax.set_title(task.replace("_", " "), fontsize=9)
        ax.set_ylabel("p99 |F| per rollout (N)")
    return _save(plt, fig, out_dir / "contact_force.png")


def frequency_curve(
    cells: list[CellResult], task: str, rates_hz: list[float], nominal_hz: float, out_dir: Path
) -> Path:
    """BW's success against its inference rate on `task` (the ablation's cells, `inference_hz` set), with Wilson
    intervals."""
    plt = _pyplot()
    points = []
    for hz in sorted({*rates_hz, nominal_hz}):
        r = rate(find(cells, task, "BW", hz))
        if r is not None:
            points.append((hz, r))
    rows = [[hz, *_rate_columns(r)] for hz, r in points]
    _write_csv(out_dir / "inference_frequency.csv", ["inference_hz", *RATE_COLUMNS], rows)
    fig, ax = plt.subplots(figsize=(4.5, 3.2))
    if points:
        hz = np.array([p[0] for p in points])
        value = np.array([p[1].value for p in points])
        lo = np.array([p[1].interval[0] for p in points])
        hi = np.array([p[1].interval[1] for p in points])
        ax.errorbar(hz, 100 * value, yerr=[100 * (value - lo), 100 * (hi - value)], marker="o", capsize=3)
    ax.set_xscale("log")
    ax.set_xlabel("inference rate (Hz)")
    ax.set_ylabel("success (%)")
    ax.set_ylim(0, 100)
    ax.set_title(f"BW on {task.replace('_', ' ')}")
    return _save(plt, fig, out_dir / "inference_frequency.png")


def box_height_bars(
    cells: list[CellResult], nominal_task: str, raised_task: str, policies: list[str], out_dir: Path
) -> Path:
    """Each policy's success at the nominal and the raised box height, with Wilson intervals."""
    plt = _pyplot()
    rows = []
    fig, ax = plt.subplots(figsize=(4.8, 3.2))
    width = 0.38
    for k, (task, label) in enumerate(((nominal_task, "nominal"), (raised_task, "raised"))):
        xs, values, errors = [], [], [[], []]
        for j, policy in enumerate(policies):
            r = rate(find(cells, task, policy))
            if r is None:
                continue
            lo, hi = r.interval
            rows.append([label, policy, *_rate_columns(r)])
            xs.append(j + (k - 0.5) * width)
            values.append(100 * r.value)
            errors[0].append(100 * (r.value - lo))
            errors[1].append(100 * (hi - r.value))
        ax.bar(xs, values, width, yerr=errors, capsize=3, label=label)
    _write_csv(out_dir / "box_height.csv", ["box", "policy", *RATE_COLUMNS], rows)
    ax.set_xticks(range(len(policies)), policies)
    ax.set_ylabel("success (%)")
    ax.set_ylim(0, 100)
    ax.legend()
    ax.set_title("Pen writing: box height")
    return _save(plt, fig, out_dir / "box_height.png")
