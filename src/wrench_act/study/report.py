"""`report.md` of the study: the twin's Table II beside the paper's, the pairwise tests, both ablations, the
figures, and a verdict on each of the paper's claims, all computed from the finished cells' files."""

import json
from dataclasses import dataclass, field
from pathlib import Path

from wrench_act.package_files import packaged_config
from wrench_act.study import figures
from wrench_act.study.analysis import Rate, average, comparisons, rate, success_table, verdicts
from wrench_act.study.cells import POLICIES, find, read_cells


@dataclass
class StudyLayout:
    """Which cells make up the study: its tasks, the inference-frequency ablation and the box-height ablation."""

    tasks: list[str] = field(
        default_factory=lambda: [
            "peg_insertion",
            "fuse_clipping",
            "fan_insertion",
            "connector_insertion",
            "pen_writing",
        ]
    )
    # BW re-inferring at each rate in simulated time (`--policy.inference_hz`); the nominal rate re-infers every
    # 20 ms step, the paper's setting, whatever the task's recipe runs between inferences.
    frequency_task: str = "connector_insertion"
    frequency_rates_hz: list[float] = field(default_factory=lambda: [30.0, 15.0, 5.0, 1.0])
    nominal_hz: float = 50.0
    box_nominal_task: str = "pen_writing"
    box_raised_task: str = "pen_writing_raised"


def paper_results() -> dict:
    """The paper's numbers (`configs/paper_results.json`, success in %)."""
    return json.loads(packaged_config("paper_results.json").read_text())


def _pct(r: Rate | None) -> str:
    if r is None:
        return "-"
    lo, hi = r.interval
    return f"{100 * r.value:.0f} % ({100 * lo:.0f}-{100 * hi:.0f})"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


def write_report(cells_dir: Path, out_dir: Path, layout: StudyLayout | None = None) -> Path:
    """Build `out_dir/report.md` and its figures (PNG + CSV each) from the cells in `cells_dir`."""
    layout = layout or StudyLayout()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cells = read_cells(cells_dir)
    paper = paper_results()
    policies = list(POLICIES)
    table = success_table(cells, layout.tasks, policies)
    lines = ["# The paper's study on the twin", ""]
    lines += [f"{len(cells)} finished cells from `{cells_dir}`. Success with its 95 % Wilson interval; the paper's"]
    lines += ["real-arm result in brackets.", ""]
    rows = []
    for task in layout.tasks:
        row = [task]
        for policy in policies:
            paper_pct = paper["success_pct"].get(task, {}).get(policy)
            row.append(_pct(table[task].get(policy)) + ("" if paper_pct is None else f" [{paper_pct} %]"))
        rows.append(row)
    averages = ["average"]
    for policy in policies:
        mean = average(table, policy)
        paper_mean = sum(paper["success_pct"][t][policy] for t in layout.tasks) / len(layout.tasks)
        averages.append(("-" if mean is None else f"{100 * mean:.1f} %") + f" [{paper_mean:.1f} %]")
    lines += _table(["task", *policies], rows + [averages]) + [""]

    found = comparisons(table)
    if found:
        alpha = found[0].alpha
        lines += [f"Pairwise tests within each task (Bonferroni alpha' = {alpha:.3g}):", ""]
        rows = [
            [c.task, f"{c.a} vs {c.b}", c.test, f"{c.p_value:.3g}", "yes" if c.significant else "no"] for c in found
        ]
        lines += _table(["task", "comparison", "test", "p", "significant"], rows) + [""]

    pictures = [figures.success_heatmap(table, policies, out_dir)]
    pictures.append(figures.contact_force_distributions(cells, layout.tasks, policies, out_dir))

    lines += [f"## Inference frequency: BW on {layout.frequency_task}", ""]
    paper_hz = paper["inference_hz_ablation"]["success_pct"]
    rows = []
    for hz in [layout.nominal_hz, *layout.frequency_rates_hz]:
        r = rate(find(cells, layout.frequency_task, "BW", hz))
        rows.append([f"{hz:g}", _pct(r), f"{paper_hz.get(f'{hz:g}', '-')} %"])
    lines += _table(["inference rate (Hz)", "twin", "paper"], rows) + [""]
    pictures.append(
        figures.frequency_curve(cells, layout.frequency_task, layout.frequency_rates_hz, layout.nominal_hz, out_dir)
    )

    lines += [f"## Box height: {layout.box_nominal_task} and {layout.box_raised_task}", ""]
    paper_box = paper["box_height_ablation"]["success_pct"]
    rows = []
    for task, label in ((layout.box_nominal_task, "nominal"), (layout.box_raised_task, "raised")):
        row = [label]
        for policy in policies:
            row.append(_pct(rate(find(cells, task, policy))) + f" [{paper_box[label][policy]} %]")
        rows.append(row)
    lines += _table(["box", *policies], rows) + [""]
    pictures.append(figures.box_height_bars(cells, layout.box_nominal_task, layout.box_raised_task, policies, out_dir))

    lines += ["## The paper's claims", ""]
    found_verdicts = verdicts(
        cells,
        layout.tasks,
        frequency=(layout.frequency_task, layout.frequency_rates_hz, layout.nominal_hz),
        box=(layout.box_nominal_task, layout.box_raised_task),
    )
    rows = [
        [v.claim, {True: "holds", False: "does not hold", None: "not measured"}[v.holds], v.evidence]
        for v in found_verdicts
    ]
    lines += _table(["claim", "on the twin", "evidence"], rows) + [""]
    lines += ["## Figures", ""] + [f"![{p.stem}]({p.name}) (numbers: `{p.stem}.csv`)" for p in pictures] + [""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines))
    return path
