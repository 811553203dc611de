"""The study's statistics agree with scipy, its report is built from the cells' files alone, and each verdict on
the paper's claims follows the numbers: the paper's own numbers reproduce every claim, and flipped numbers flip
the verdict."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as scipy_stats

from wrench_act.stats import (
    compare_success_rates,
    fisher_exact_test,
    mcnemar_exact_test,
    two_proportion_z_test,
    wilson_interval,
)
from wrench_act.study.analysis import verdicts
from wrench_act.study.cells import POLICIES, CellResult, EpisodeOutcome, read_cells
from wrench_act.study.report import StudyLayout, paper_results, write_report

EVAL_SEED = 100_000


def _cell(task: str, policy: str, successes: int, trials: int, inference_hz: float | None = None) -> CellResult:
    """A cell whose first `successes` of `trials` rollouts succeed, with p99 forces spread over 5-15 N."""
    episodes = [
        EpisodeOutcome(EVAL_SEED + k, k < successes, 5.0 + 10.0 * k / max(trials - 1, 1)) for k in range(trials)
    ]
    return CellResult(task, policy, episodes, inference_hz, meta={"scale": "test"})


def _paper_cells() -> list[CellResult]:
    """The paper's reported rates as cells (50 rollouts a policy, 25 per reduced inference rate)."""
    paper = paper_results()
    cells = [
        _cell(task, policy, round(pct * 50 / 100), 50)
        for task, row in paper["success_pct"].items()
        for policy, pct in row.items()
    ]
    hz = paper["inference_hz_ablation"]
    for rate, pct in hz["success_pct"].items():
        if True:
            cells.append(
                _cell(hz["task"], "BW", round(pct * hz["rollouts"][rate] / 100), hz["rollouts"][rate], float(rate))
            )
    box = paper["box_height_ablation"]
    for policy, pct in box["success_pct"]["raised"].items():
        cells.append(_cell(box["raised_task"], policy, round(pct * 50 / 100), 50))
    return cells


@pytest.fixture
def paper_cells_dir(tmp_path: Path) -> Path:
    for cell in _paper_cells():
        cell.write(tmp_path / "cells")
    return tmp_path / "cells"


def test_statistics_match_scipy_on_random_tables() -> None:
    rng = np.random.default_rng(0)
    for _ in range(200):
        n_a, n_b = rng.integers(5, 80, size=2)
        k_a, k_b = rng.integers(0, n_a + 1), rng.integers(0, n_b + 1)
        lo, hi = wilson_interval(int(k_a), int(n_a))
        ci = scipy_stats.binomtest(int(k_a), int(n_a)).proportion_ci(method="wilson")
        assert (lo, hi) == pytest.approx((ci.low, ci.high), abs=1e-6)
        table = [[k_a, n_a - k_a], [k_b, n_b - k_b]]
        assert fisher_exact_test(int(k_a), int(n_a), int(k_b), int(n_b)) == pytest.approx(
            scipy_stats.fisher_exact(table).pvalue, rel=1e-6, abs=1e-12
        )
        if 0 < k_a + k_b < n_a + n_b:
            pooled = (k_a + k_b) / (n_a + n_b)
            z = (k_a / n_a - k_b / n_b) / np.sqrt(pooled * (1 - pooled) * (1 / n_a + 1 / n_b))
            assert two_proportion_z_test(int(k_a), int(n_a), int(k_b), int(n_b)) == pytest.approx(
                2 * scipy_stats.norm.sf(abs(z)), rel=1e-6, abs=1e-12
            )
        expected = np.outer([k_a + k_b, n_a + n_b - k_a - k_b], [n_a, n_b]) / (n_a + n_b)
        test, p = compare_success_rates(int(k_a), int(n_a), int(k_b), int(n_b))
        assert test == ("fisher" if (expected < 5).any() else "z")
        only_a, only_b = rng.integers(0, 15, size=2)
        if only_a + only_b > 0:
            assert mcnemar_exact_test(int(only_a), int(only_b)) == pytest.approx(
                scipy_stats.binomtest(int(only_a), int(only_a + only_b), 0.5).pvalue, rel=1e-6
            )


def test_the_report_holds_every_table_figure_and_csv_built_from_the_cell_files(paper_cells_dir, tmp_path) -> None:
    report = write_report(paper_cells_dir, tmp_path / "report").read_text()
    out = tmp_path / "report"
    for name in ("success_table", "contact_force", "inference_frequency", "box_height"):
        assert (out / f"{name}.png").stat().st_size > 5_000, name
        assert (out / f"{name}.csv").is_file() and f"({name}.png)" in report
    rows = list(csv.DictReader((out / "success_table.csv").open()))
    assert len(rows) == 20
    peg_bw = next(r for r in rows if (r["task"], r["policy"]) == ("peg_insertion", "BW"))
    assert (int(peg_bw["successes"]), int(peg_bw["trials"])) == (37, 50)
    assert "| peg_insertion | 74 % (60-84) [74 %] |" in report
    assert "| average | 76.8 % [76.8 %] |" in report
    force_rows = list(csv.DictReader((out / "contact_force.csv").open()))
    assert len(force_rows) == 20 * 50
    hz_rows = {float(r["inference_hz"]): r for r in csv.DictReader((out / "inference_frequency.csv").open())}
    assert sorted(hz_rows) == [1.0, 5.0, 15.0, 30.0, 50.0]
    assert (int(hz_rows[50.0]["successes"]), int(hz_rows[1.0]["successes"])) == (40, 3)
    assert "Bonferroni alpha' = 0.01" in report


def test_the_papers_own_numbers_reproduce_every_one_of_its_claims(paper_cells_dir) -> None:
    layout = StudyLayout()
    found = verdicts(
        read_cells(paper_cells_dir),
        layout.tasks,
        frequency=(layout.frequency_task, layout.frequency_rates_hz, layout.nominal_hz),
        box=(layout.box_nominal_task, layout.box_raised_task),
    )
    assert len(found) == 5
    assert all(v.holds for v in found), [(v.claim, v.evidence) for v in found if not v.holds]


def _swap(cells: list[CellResult], a: str, b: str, tasks: set[str] | None = None) -> list[CellResult]:
    """The cells with policies `a` and `b` exchanged (on `tasks`, or everywhere)."""
    swapped = []
    for c in cells:
        if c.policy in (a, b) and (tasks is None or c.task in tasks):
            c = CellResult(c.task, b if c.policy == a else a, c.episodes, c.inference_hz, c.meta)
        swapped.append(c)
    return swapped


@pytest.mark.parametrize(
    ("claim_index", "flip"),
    [
        (0, lambda cells: _swap(cells, "BW", "VP")),
        (1, lambda cells: _swap(cells, "BW", "VP", {"fan_insertion"})),
        (2, lambda cells: _swap(cells, "BW", "BP")),
        (
            3,
            lambda cells: (
                [c for c in cells if c.inference_hz != 1.0] + [_cell("connector_insertion", "BW", 20, 25, 1.0)]
            ),
        ),
        (4, lambda cells: _swap(cells, "BW", "BP", {"pen_writing", "pen_writing_raised"})),
    ],
    ids=["average", "significance", "interface_match", "frequency", "box_height"],
)
def test_a_verdict_flips_when_the_numbers_behind_it_flip(paper_cells_dir, claim_index: int, flip) -> None:
    layout = StudyLayout()
    args = dict(
        frequency=(layout.frequency_task, layout.frequency_rates_hz, layout.nominal_hz),
        box=(layout.box_nominal_task, layout.box_raised_task),
    )
    cells = read_cells(paper_cells_dir)
    assert verdicts(cells, layout.tasks, **args)[claim_index].holds is True
    assert verdicts(flip(cells), layout.tasks, **args)[claim_index].holds is False


def test_a_claim_whose_cells_are_missing_gets_no_verdict(paper_cells_dir) -> None:
    layout = StudyLayout()
    cells = [c for c in read_cells(paper_cells_dir) if not (c.task == "fan_insertion" and c.policy == "VP")]
    found = verdicts(cells, layout.tasks)
    assert [v.holds for v in found] == [None, None, True]


def test_a_cell_file_round_trips_and_an_unknown_policy_is_refused(tmp_path) -> None:
    cell = _cell("peg_insertion", "BW", 3, 5, inference_hz=15.0)
    path = cell.write(tmp_path)
    assert path.name == "peg_insertion__BW__15hz.json"
    (back,) = read_cells(tmp_path)
    assert (back.successes, back.trials, back.inference_hz, back.meta) == (3, 5, 15.0, {"scale": "test"})
    assert json.loads(path.read_text())["episodes"][0] == {"seed": EVAL_SEED, "success": True, "p99_force_n": 5.0}
    with pytest.raises(ValueError, match="BW"):
        CellResult("peg_insertion", "XX", [])
    assert set(POLICIES) == {"BW", "BP", "VW", "VP"}
