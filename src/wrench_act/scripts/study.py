"""`wrench-act-study`: the paper's study on the twin, resumable, one cell at a time.

Stages (`--stages`, all by default, in this order):

1. `cells`: every (task, policy) of `--tasks` x `--policies` trained and evaluated by `wrench-act-demo` with the
   task's recipe at `--scale` (BW, BP on the task's bilateral demonstrations, VW, VP on its VR ones: one dataset
   per task and interface, shared by its two policies, generated on first use);
2. `frequency`: BW of `--frequency_task` re-inferring at 50, 30, 15, 5 and 1 Hz in simulated time
   (`--policy.inference_hz`), the paper's inference-frequency ablation;
3. `box`: the pen-writing policies evaluated with the box raised by 2.5 cm (`pen_writing_raised`);
4. `report`: `report/report.md`, its figures and their CSVs (`wrench_act.study.report`).

A finished cell leaves `cells/<task>__<policy>[__<hz>hz].json` (its rollouts, the scale and the commit); a rerun
skips every cell whose file exists, so a run stopped anywhere goes on where it stopped. Scales are data
(`configs/study_scales.json`): `smoke` for tests, `cpu` (the recipes), `paper` (150,000 steps at batch 32, GPU).

`--executor local` runs the cells as jobs side by side on this machine and `--executor slurm` as SLURM jobs, both
through submitit, in waves (the cells that generate each dataset, the cells that share it, the ablations);
`--train_processes` trains each cell on several GPUs through `accelerate launch`. The report is the same.
"""

import json
import time
from dataclasses import dataclass
from pathlib import Path

from wrench_act.package_files import packaged_config
from wrench_act.scripts.cli_args import flag, non_negative, one_of, parse_config, positive, run
from wrench_act.sim.tasks import TRAINING_TASKS
from wrench_act.study.cells import POLICIES, CellResult, EpisodeOutcome, find, read_cell, read_cells
from wrench_act.study.report import StudyLayout, write_report

SCALES_FILE = "study_scales.json"
STAGES = ("cells", "frequency", "box", "report")
EXECUTORS = ("inline", "local", "slurm")


def scales() -> dict[str, dict]:
    return json.loads(packaged_config(SCALES_FILE).read_text())


@dataclass
class StudyConfig:
    """The flags of `wrench-act-study`."""

    # data/ (one dataset per task and interface), runs/ (one wrench-act-demo folder per cell), ablations/, cells/
    # (the finished cells' files) and report/.
    output_dir: Path = Path("outputs/study")
    # smoke, cpu or paper (configs/study_scales.json).
    scale: str = flag("cpu", check=one_of(sorted(scales())))
    tasks: list[str] = flag(default_factory=lambda: list(TRAINING_TASKS), check=one_of(TRAINING_TASKS))
    # BW, BP (bilateral demonstrations, wrench or pose actions), VW, VP (VR demonstrations).
    policies: list[str] = flag(default_factory=lambda: list(POLICIES), check=one_of(list(POLICIES)))
    # cells, frequency, box, report.
    stages: list[str] = flag(default_factory=lambda: list(STAGES), check=one_of(STAGES))
    # The frequency ablation's reduced rates (Hz), beside the nominal 50 Hz; the paper's by default.
    frequency_rates_hz: list[float] = flag(default_factory=lambda: list(StudyLayout().frequency_rates_hz))
    # Demonstrations generated side by side (about one per core).
    gen_jobs: int = flag(2, check=positive)
    # Evaluation scenes start here, never seen in training (the demo refuses overlapping seeds).
    eval_seed: int = 100_000
    # Evaluation episodes run side by side, one process each (LeRobot's async vector env).
    eval_batch_size: int = flag(1, check=positive)
    # Data-parallel training processes per cell (GPUs), through `accelerate launch`; the batch stays the scale's.
    train_processes: int = flag(1, check=positive)
    # Where the cells run: inline (in this process, one after another), local (jobs side by side on this machine,
    # submitit's LocalExecutor) or slurm (SLURM jobs through submitit). Jobs run in waves: the cells that make
    # each dataset, then the cells that share it, then the ablations of the trained policies.
    executor: str = flag("inline", check=one_of(EXECUTORS))
    # Jobs running at once (local: side by side; slurm: the job array's parallelism).
    max_parallel_jobs: int = flag(2, check=positive)
    # Per job (local and slurm): time limit (min), CPUs, GPUs and memory (GB); the SLURM partition (None: the
    # cluster's default).
    job_timeout_min: int = flag(720, check=positive)
    job_cpus: int = flag(8, check=positive)
    job_gpus: int = flag(1, check=non_negative)
    job_mem_gb: int = flag(64, check=positive)
    slurm_partition: str | None = None


def _demo_arguments(config: StudyConfig, task: str, policy: str) -> list[str]:
    style, action_space = POLICIES[policy]
    settings = dict(scales()[config.scale]["demo"])
    if "train_config" in settings:
        settings["train_config"] = packaged_config(settings["train_config"])
    return [
        f"--output_dir={config.output_dir / 'runs' / f'{task}_{policy}'}",
        f"--dataset_dir={config.output_dir / 'data' / f'{task}_{style}'}",
        f"--task={task}",
        f"--policy_style={style}",
        f"--action_space={action_space}",
        f"--gen_jobs={config.gen_jobs}",
        f"--eval_seed={config.eval_seed}",
        f"--eval_batch_size={config.eval_batch_size}",
        f"--train_processes={config.train_processes}",
        *(f"--{name}={value}" for name, value in settings.items()),
    ]


def _cell_meta(config: StudyConfig, extra: dict) -> dict:
    from wrench_act.provenance import provenance

    return {"scale": config.scale, "scale_settings": scales()[config.scale], **extra, **provenance()}


def _outcomes(episodes: list[dict]) -> list[EpisodeOutcome]:
    return [EpisodeOutcome(int(e["seed"]), bool(e["success"]), float(e["p99_force_n"])) for e in episodes]


def run_cell(config: StudyConfig, task: str, policy: str) -> CellResult:
    """Train and evaluate one policy on one task with `wrench-act-demo`; its result becomes the cell's file."""
    from wrench_act.scripts.demo import demo, parse_args

    args = parse_args(_demo_arguments(config, task, policy))
    demo(args)
    result = json.loads((args.output_dir / "result.json").read_text())
    meta = {"run": str(args.output_dir), "wall_min": result["wall_total_min"], "recipe": result["recipe"]}
    return CellResult(task, policy, _outcomes(result["eval"]["episodes_detail"]), None, _cell_meta(config, meta))


def _trained_run(config: StudyConfig, task: str, policy: str) -> tuple[Path, dict]:
    run_dir = config.output_dir / "runs" / f"{task}_{policy}"
    result_file = run_dir / "result.json"
    if not result_file.exists():
        raise RuntimeError(f"the ablation needs the trained {policy} of {task}: run the `cells` stage for it first")
    return run_dir / "train" / "checkpoints" / "last" / "pretrained_model", json.loads(result_file.read_text())


@dataclass(frozen=True)
class PlannedCell:
    """One cell of the plan: `policy` trained on `task`, evaluated on `eval_task`.

    A `cells` cell trains and evaluates with the recipe (`episodes` and `inference_hz` None); an ablation cell
    evaluates an already trained policy on `episodes` scenes, re-inferring at `inference_hz` (Hz, simulated time)
    or with the recipe's chunk execution (None).
    """

    stage: str
    task: str
    policy: str
    eval_task: str
    episodes: int | None = None
    inference_hz: float | None = None

    @property
    def label(self) -> str:
        return f"{self.eval_task} {self.policy}" + (
            "" if self.inference_hz is None else f" at {self.inference_hz:g} Hz"
        )


def run_evaluation_cell(config: StudyConfig, cell: PlannedCell) -> CellResult:
    """Evaluate the cell's policy, trained on its task, on its eval task (another rate, another box height)."""
    from wrench_act.scripts.demo import evaluate_policy, resolve_device

    checkpoint, trained = _trained_run(config, cell.task, cell.policy)
    recipe = trained["recipe"]
    name = f"{cell.eval_task}_{cell.policy}" + ("" if cell.inference_hz is None else f"_{cell.inference_hz:g}hz")
    eval_dir = config.output_dir / "ablations" / name
    eval_dir.mkdir(parents=True, exist_ok=True)
    policy_arguments = (
        [f"--policy.n_action_steps={recipe['n_action_steps']}"]
        if cell.inference_hz is None
        else [f"--policy.inference_hz={cell.inference_hz}"]
    )
    t0 = time.perf_counter()
    log = evaluate_policy(
        checkpoint,
        device=resolve_device(scales()[config.scale]["demo"].get("device", "auto")),
        task=cell.eval_task,
        action_space=POLICIES[cell.policy][1],
        camera_size=(recipe["camera_height"], recipe["camera_width"]),
        episodes=cell.episodes,
        seed=config.eval_seed,
        eval_dir=eval_dir,
        log_path=eval_dir / "eval.log",
        policy_arguments=policy_arguments,
        batch_size=config.eval_batch_size,
    )
    meta = {
        "checkpoint": str(checkpoint),
        "trained_on": cell.task,
        "wall_min": round((time.perf_counter() - t0) / 60, 1),
    }
    return CellResult(cell.eval_task, cell.policy, _outcomes(log), cell.inference_hz, _cell_meta(config, meta))


def planned_cells(config: StudyConfig, layout: StudyLayout) -> list[PlannedCell]:
    """Every cell the asked-for stages make, in order."""
    scale = scales()[config.scale]
    plan: list[PlannedCell] = []
    if "cells" in config.stages:
        plan += [PlannedCell("cells", task, policy, task) for task in config.tasks for policy in config.policies]
    if "frequency" in config.stages and layout.frequency_task in config.tasks and "BW" in config.policies:
        task = layout.frequency_task
        rates = [(scale["nominal_frequency_episodes"], layout.nominal_hz)]
        rates += [(scale["frequency_episodes"], hz) for hz in layout.frequency_rates_hz]
        plan += [PlannedCell("frequency", task, "BW", task, episodes, hz) for episodes, hz in rates]
    if "box" in config.stages and layout.box_nominal_task in config.tasks:
        task, raised = layout.box_nominal_task, layout.box_raised_task
        plan += [PlannedCell("box", task, policy, raised, scale["box_episodes"]) for policy in config.policies]
    return plan


def run_planned_cell(config: StudyConfig, planned: PlannedCell) -> Path:
    """Run one cell of the plan and write its file; returns the file (a job's whole work, picklable)."""
    if planned.stage == "cells":
        cell = run_cell(config, planned.task, planned.policy)
    else:
        cell = run_evaluation_cell(config, planned)
    return cell.write(config.output_dir / "cells")


def waves(plan: list[PlannedCell]) -> list[list[PlannedCell]]:
    """The plan in waves whose cells can run side by side: first one cell per dataset (it generates the task's
    demonstrations of its interface), then the cells that reuse those datasets, then the ablations, which
    evaluate policies the cells trained."""
    first, second, ablations, datasets = [], [], [], set()
    for planned in plan:
        if planned.stage != "cells":
            ablations.append(planned)
            continue
        dataset = (planned.task, POLICIES[planned.policy][0])
        (second if dataset in datasets else first).append(planned)
        datasets.add(dataset)
    return [wave for wave in (first, second, ablations) if wave]


def _executor(config: StudyConfig):
    """The submitit executor of `--executor local|slurm`, its jobs' logs under `<output_dir>/jobs`."""
    try:
        import submitit
    except ModuleNotFoundError:
        raise ValueError(
            f"argument --executor: {config.executor} runs the cells through submitit; "
            "pip install 'lerobot_robot_wrench_act[cluster]'"
        ) from None
    executor = submitit.AutoExecutor(folder=config.output_dir / "jobs", cluster=config.executor)
    executor.update_parameters(
        name="wrench-act-study", timeout_min=config.job_timeout_min, cpus_per_task=config.job_cpus,
        gpus_per_node=config.job_gpus, mem_gb=config.job_mem_gb,
    )  # fmt: skip
    if config.executor == "slurm":
        executor.update_parameters(slurm_array_parallelism=config.max_parallel_jobs)
        if config.slurm_partition:
            executor.update_parameters(slurm_partition=config.slurm_partition)
    return executor


def _run_wave(config: StudyConfig, wave: list[PlannedCell], executor) -> None:
    """Run one wave's cells: inline one after another, or as jobs (at most `max_parallel_jobs` at a time on this
    machine); a failed job fails the study after the others of its wave have finished (their files are kept)."""
    if executor is None:
        for planned in wave:
            print(f"[study] {planned.stage}: {planned.label} ...", flush=True)
            _report_cell(planned, run_planned_cell(config, planned))
        return
    batch = len(wave) if config.executor == "slurm" else config.max_parallel_jobs
    failed = []
    for start in range(0, len(wave), batch):
        group = wave[start : start + batch]
        with executor.batch():
            jobs = [executor.submit(run_planned_cell, config, planned) for planned in group]
        for planned, job in zip(group, jobs, strict=True):
            print(f"[study] {planned.stage}: {planned.label}: job {job.job_id} ...", flush=True)
        for planned, job in zip(group, jobs, strict=True):
            try:
                _report_cell(planned, job.result())
            except Exception as e:  # submitit re-raises the job's error with its traceback
                failed.append(f"{planned.label} (job {job.job_id}, logs {job.paths.stdout}): {e}")
    if failed:
        raise RuntimeError("cells failed; rerun the command to retry them:\n" + "\n".join(failed))


def _report_cell(planned: PlannedCell, path: Path) -> None:
    cell = read_cell(path)
    print(
        f"[study] {planned.stage}: {planned.label}: {cell.successes}/{cell.trials}, {cell.meta['wall_min']} min",
        flush=True,
    )


def study(config: StudyConfig) -> None:
    layout = StudyLayout(tasks=list(config.tasks), frequency_rates_hz=list(config.frequency_rates_hz))
    cells_dir = config.output_dir / "cells"
    finished = read_cells(cells_dir)
    todo = []
    for planned in planned_cells(config, layout):
        if find(finished, planned.eval_task, planned.policy, planned.inference_hz) is not None:
            print(f"[study] {planned.stage}: {planned.label} is finished, skipped", flush=True)
        else:
            todo.append(planned)
    executor = None if config.executor == "inline" or not todo else _executor(config)
    for wave in waves(todo):
        _run_wave(config, wave, executor)
    if "report" in config.stages:
        path = write_report(cells_dir, config.output_dir / "report", layout)
        print(f"[study] report: {path}", flush=True)


def parse_args(argv: list[str] | None = None) -> StudyConfig:
    return parse_config(StudyConfig, argv, "wrench-act-study")


def main(argv: list[str] | None = None) -> None:
    config = parse_args(argv)
    run("wrench-act-study", lambda: study(config))


if __name__ == "__main__":
    main()
