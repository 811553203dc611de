"""The paper's statistics on the study's cells, and a verdict on each of its claims computed from them.

Every comparison is the paper's: the two-proportion z-test, or Fisher's exact test where any expected cell
count is below 5 (`wrench_act.stats.compare_success_rates`), at the Bonferroni-corrected alpha' = 0.05 / the
number of tasks compared (0.01 over the five tasks). A claim whose cells are not all there gets no verdict.
"""

from dataclasses import dataclass

import numpy as np

from wrench_act.stats import compare_success_rates, wilson_interval
from wrench_act.study.cells import CellResult, find

FAMILY_ALPHA = 0.05
# Table II's pairwise comparisons, (a, b): the paper's text tests each within a task.
COMPARISONS: tuple[tuple[str, str], ...] = (("BW", "VP"), ("BW", "BP"), ("BW", "VW"), ("VP", "BP"), ("VW", "VP"))
# Tasks on which the paper finds BW significantly better than VP.
BW_OVER_VP_SIGNIFICANT_ON = ("peg_insertion", "fan_insertion", "connector_insertion")
# "Interface and action space must match": BW significantly better than BP and than VW on at least this many
# of the five tasks (the paper: four of five for each).
MATCH_MIN_TASKS = 3


@dataclass(frozen=True)
class Rate:
    """A success rate with its Wilson 95 % interval (fractions)."""

    successes: int
    trials: int

    @property
    def value(self) -> float:
        return self.successes / self.trials

    @property
    def interval(self) -> tuple[float, float]:
        return wilson_interval(self.successes, self.trials)


@dataclass(frozen=True)
class Comparison:
    task: str
    a: str
    b: str
    test: str  # "z" or "fisher"
    p_value: float
    alpha: float

    @property
    def significant(self) -> bool:
        return self.p_value < self.alpha


@dataclass(frozen=True)
class Verdict:
    claim: str
    holds: bool | None  # None: the cells it needs are not all there
    evidence: str


def rate(cell: CellResult | None) -> Rate | None:
    return None if cell is None or cell.trials == 0 else Rate(cell.successes, cell.trials)


def success_table(cells: list[CellResult], tasks: list[str], policies: list[str]) -> dict[str, dict[str, Rate]]:
    """{task: {policy: Rate}} at the nominal inference rate, for the cells that exist."""
    table: dict[str, dict[str, Rate]] = {}
    for task in tasks:
        row = {p: r for p in policies if (r := rate(find(cells, task, p))) is not None}
        table[task] = row
    return table


def average(table: dict[str, dict[str, Rate]], policy: str) -> float | None:
    """A policy's success averaged over tasks (the paper's "Average" row); None unless every task has it."""
    values = [row[policy].value for row in table.values() if policy in row]
    return float(np.mean(values)) if values and len(values) == len(table) else None


def comparisons(table: dict[str, dict[str, Rate]]) -> list[Comparison]:
    """Each task's pairwise tests, at alpha' = 0.05 / the number of tasks in the table."""
    alpha = FAMILY_ALPHA / max(len(table), 1)
    out = []
    for task, row in table.items():
        for a, b in COMPARISONS:
            if a in row and b in row:
                ra, rb = row[a], row[b]
                test, p = compare_success_rates(ra.successes, ra.trials, rb.successes, rb.trials)
                out.append(Comparison(task, a, b, test, p, alpha))
    return out


def _find_comparison(found: list[Comparison], task: str, a: str, b: str) -> Comparison | None:
    return next((c for c in found if (c.task, c.a, c.b) == (task, a, b)), None)


def _significantly_better(c: Comparison | None, table: dict[str, dict[str, Rate]]) -> bool:
    return c is not None and c.significant and table[c.task][c.a].value > table[c.task][c.b].value


def verdicts(
    cells: list[CellResult],
    tasks: list[str],
    frequency: tuple[str, list[float], float] | None = None,
    box: tuple[str, str] | None = None,
) -> list[Verdict]:
    """A verdict on each of the paper's claims. `frequency`: (task, the ablation's reduced rates in Hz, the nominal
    rate), each an ablation cell of BW at that `inference_hz`; `box`: (nominal task, raised task)."""
    table = success_table(cells, tasks, ["BW", "BP", "VW", "VP"])
    found = comparisons(table)
    out = []

    bw, vp = average(table, "BW"), average(table, "VP")
    claim = "BW at least matches VP on average over the tasks"
    if bw is None or vp is None:
        out.append(Verdict(claim, None, "BW or VP is missing on some task"))
    else:
        out.append(Verdict(claim, bw >= vp, f"BW {100 * bw:.1f} % against VP {100 * vp:.1f} %"))

    claim = "BW is significantly better than VP on " + ", ".join(BW_OVER_VP_SIGNIFICANT_ON)
    tests = {t: _find_comparison(found, t, "BW", "VP") for t in BW_OVER_VP_SIGNIFICANT_ON if t in table}
    if len(tests) < len(BW_OVER_VP_SIGNIFICANT_ON) or None in tests.values():
        out.append(Verdict(claim, None, "BW or VP is missing on one of these tasks"))
    else:
        better = {t: _significantly_better(c, table) for t, c in tests.items()}
        evidence = "; ".join(
            f"{t}: p = {c.p_value:.2g} ({c.test}), {'yes' if better[t] else 'no'}" for t, c in tests.items()
        )
        out.append(Verdict(claim, all(better.values()), evidence))

    claim = (
        f"interface and action space must match: BW significantly beats BP and VW, each on at least "
        f"{MATCH_MIN_TASKS} of the {len(tasks)} tasks"
    )
    wins = {}
    for other in ("BP", "VW"):
        per_task = [_find_comparison(found, t, "BW", other) for t in tasks]
        wins[other] = None if None in per_task else sum(_significantly_better(c, table) for c in per_task)
    if None in wins.values():
        out.append(Verdict(claim, None, "BW, BP or VW is missing on some task"))
    else:
        evidence = f"BW beats BP on {wins['BP']}, VW on {wins['VW']} of {len(tasks)} tasks"
        out.append(Verdict(claim, min(wins.values()) >= MATCH_MIN_TASKS, evidence))

    if frequency is not None:
        task, rates_hz, nominal_hz = frequency
        claim = (
            f"success on {task} is sensitive to inference frequency ({nominal_hz:g} Hz against {min(rates_hz):g} Hz)"
        )
        nominal = rate(find(cells, task, "BW", nominal_hz))
        slowest = rate(find(cells, task, "BW", min(rates_hz)))
        if nominal is None or slowest is None:
            out.append(Verdict(claim, None, "the nominal or the slowest rate's cell is missing"))
        else:
            test, p = compare_success_rates(nominal.successes, nominal.trials, slowest.successes, slowest.trials)
            holds = p < FAMILY_ALPHA and nominal.value > slowest.value
            evidence = (
                f"{100 * nominal.value:.0f} % at {nominal_hz:g} Hz against {100 * slowest.value:.0f} % at "
                f"{min(rates_hz):g} Hz, p = {p:.2g} ({test})"
            )
            out.append(Verdict(claim, holds, evidence))

    if box is not None:
        nominal_task, raised_task = box
        claim = "wrench policies are more robust to the raised box (a smaller mean drop in success than pose policies)"
        changes = {}
        for policy in ("BW", "VW", "BP", "VP"):
            before, after = rate(find(cells, nominal_task, policy)), rate(find(cells, raised_task, policy))
            changes[policy] = None if before is None or after is None else after.value - before.value
        if None in changes.values():
            out.append(Verdict(claim, None, "a nominal or raised cell is missing"))
        else:
            wrench, pose = np.mean([changes["BW"], changes["VW"]]), np.mean([changes["BP"], changes["VP"]])
            listed = ", ".join(f"{p} {100 * d:+.0f}" for p, d in changes.items())
            evidence = (
                f"raised minus nominal (points): {listed}; wrench mean {100 * wrench:+.0f}, pose mean {100 * pose:+.0f}"
            )
            out.append(Verdict(claim, bool(wrench > pose), evidence))
    return out
