"""`wrench-act-study` at smoke scale: cells trained and evaluated through `wrench-act-demo`, the frequency
ablation through stock `lerobot-eval`, a report from the cells' files, and a rerun that skips finished cells."""

import json
from pathlib import Path

import pytest

from tests.cli import run_cli
from wrench_act.scripts.study import StudyConfig, planned_cells, waves
from wrench_act.study.cells import POLICIES
from wrench_act.study.report import StudyLayout


def test_the_full_study_plans_every_cell_of_the_paper_once() -> None:
    config = StudyConfig()
    plan = planned_cells(config, StudyLayout())
    stages = [cell.stage for cell in plan]
    assert stages.count("cells") == 20 and stages.count("frequency") == 5 and stages.count("box") == 4
    frequency = [cell for cell in plan if cell.stage == "frequency"]
    assert [cell.inference_hz for cell in frequency] == [50.0, 30.0, 15.0, 5.0, 1.0]
    assert [cell.episodes for cell in frequency] == [50, 25, 25, 25, 25]  # the paper's rollouts per rate
    assert {cell.eval_task for cell in plan if cell.stage == "box"} == {"pen_writing_raised"}


def test_jobs_run_in_waves_that_never_share_a_dataset_and_ablations_come_after_their_policies() -> None:
    plan = planned_cells(StudyConfig(), StudyLayout())
    first, second, ablations = waves(plan)
    for wave in (first, second):
        datasets = [(cell.task, POLICIES[cell.policy][0]) for cell in wave]
        assert len(datasets) == len(set(datasets))  # two jobs never generate the same demonstrations
    assert len(first) == 10 and len(second) == 10  # one cell per task and interface makes its dataset
    assert {cell.stage for cell in ablations} == {"frequency", "box"} and len(ablations) == 9


def test_an_ablation_whose_task_is_not_in_the_study_is_not_planned() -> None:
    config = StudyConfig(tasks=["peg_insertion"])
    assert {cell.stage for cell in planned_cells(config, StudyLayout(tasks=["peg_insertion"]))} == {"cells"}


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_smoke_study_trains_evaluates_reports_and_resumes(tmp_path: Path) -> None:
    out = tmp_path / "study"
    arguments = [
        f"--output_dir={out}", "--scale=smoke", "--tasks=[connector_insertion]", "--policies=[BW,BP]",
        "--stages=[cells,frequency,report]", "--frequency_rates_hz=[1]",
    ]  # fmt: skip
    # As submitit jobs on this machine (the SLURM path's engine, its local executor), two at a time.
    first = run_cli("wrench-act-study", *arguments, "--executor=local", "--max_parallel_jobs=2", "--job_gpus=0")
    assert first.returncode == 0, first.stdout[-3000:]
    assert first.stdout.count(": job ") == 4 and list((out / "jobs").glob("*_log.out"))
    cells = sorted(p.name for p in (out / "cells").glob("*.json"))
    assert cells == sorted(
        ["connector_insertion__BW.json", "connector_insertion__BP.json"]
        + [f"connector_insertion__BW__{hz}hz.json" for hz in (50, 1)]
    )
    # BW and BP learn from the same bilateral demonstrations, generated once; BP from their pose conversion.
    assert sorted(p.name for p in (out / "data").iterdir()) == ["connector_insertion_bilateral"]
    bp = json.loads((out / "runs" / "connector_insertion_BP" / "result.json").read_text())
    assert bp["converted_from"]["root"] == str(out / "data" / "connector_insertion_bilateral")
    cell = json.loads((out / "cells" / "connector_insertion__BW__1hz.json").read_text())
    assert cell["inference_hz"] == 1.0 and len(cell["episodes"]) == 1 and cell["meta"]["scale"] == "smoke"
    assert len(cell["meta"]["commit"].removesuffix("-dirty")) == 40
    report = (out / "report" / "report.md").read_text()
    assert "## Inference frequency: BW on connector_insertion" in report
    assert "| success on connector_insertion is sensitive to inference frequency" in report
    assert "not measured" in report  # the claims over tasks and policies this study left out

    again = run_cli("wrench-act-study", *arguments)
    assert again.returncode == 0, again.stdout[-3000:]
    assert again.stdout.count("is finished, skipped") == 4
    assert "lerobot-train" not in again.stdout
