"""`wrench-act-generate-study`: the study's demonstration data in one command, every task in both styles.

For each of the paper's five tasks it generates a bilateral dataset (wrench actions) and a VR-style dataset (pose
actions) of the same size with `wrench-act-generate`, several datasets side by side, and writes what each cost:
episodes, attempts, simulated and wall-clock seconds, minutes per 100 episodes and bytes on disk
(`<root>/study_generation.json`, one entry per run). Each finished dataset is opened with stock `LeRobotDataset`
and its last frame decoded. Every dataset is resumable, so rerunning with a larger `--num_episodes` extends them
all, and that run's entry covers the episodes it added.

With `--convert` every dataset is also converted to the other action space through the impedance model
(`wrench-act-convert`), which gives the paper's four datasets per task: `<task>_bilateral` (wrench),
`<task>_bilateral_pose`, `<task>_vr` (pose) and `<task>_vr_wrench`.
"""

import json
import logging
import os
import platform
import shutil
import time
from concurrent.futures import as_completed
from dataclasses import dataclass
from pathlib import Path

from wrench_act.control.impedance import ImpedanceGains
from wrench_act.control.wrench_law import WrenchLawGains
from wrench_act.dataset_card import GENERATION_FILE, push_with_card
from wrench_act.scripts.cli_args import flag, non_negative, one_of, output_dir, parse_config, positive
from wrench_act.scripts.convert import convert_dataset
from wrench_act.scripts.generate import STYLES, VIDEO_CODECS, GenerateConfig, generate
from wrench_act.scripts.worker_pool import worker_pool
from wrench_act.sim.tasks import TASKS, TRAINING_TASKS

REPORT_FILE = "study_generation.json"


@dataclass
class StudyDataConfig:
    """The flags of `wrench-act-generate-study`."""

    # One sub-directory per dataset.
    root: Path = flag(Path("data/study"), check=output_dir(REPORT_FILE))
    # Repo id = prefix + <task>_<style>.
    repo_prefix: str = "local/wrench_act_"
    # Episodes per task and style (the paper: 200-300).
    num_episodes: int = flag(200, check=positive)
    tasks: list[str] = flag(default_factory=lambda: list(TRAINING_TASKS), check=one_of(TRAINING_TASKS))
    styles: list[str] = flag(default_factory=lambda: list(STYLES), check=one_of(STYLES))
    seed: int = flag(GenerateConfig.seed, check=non_negative)
    # Datasets generated side by side (about one per core).
    jobs: int = flag(2, check=positive)
    camera_height: int = flag(GenerateConfig.camera_height, check=positive)
    camera_width: int = flag(GenerateConfig.camera_width, check=positive)
    vcodec: str = flag(GenerateConfig.vcodec, check=one_of(VIDEO_CODECS))
    # Also convert every dataset to the other action space.
    convert: bool = False
    # Push each dataset, with its card, once it is complete (and each conversion once converted).
    push_to_hub: bool = False
    private: bool = False


def dataset_name(task: str, style: str) -> str:
    """Directory and repo-id suffix of one study dataset, e.g. `peg_insertion_bilateral`."""
    return f"{task}_{style}"


def _attempts(root: Path) -> list[dict]:
    progress = root / "meta" / GENERATION_FILE
    return json.loads(progress.read_text())["attempts"] if progress.exists() else []


def _episodes_kept(cfg: GenerateConfig, attempts: list[dict]) -> int:
    """How many of `attempts` became dataset episodes (the successes, or all with `keep_failures`)."""
    return sum(a["success"] or cfg.keep_failures for a in attempts)


def _bytes_on_disk(root: Path) -> int:
    return sum(f.stat().st_size for f in root.rglob("*") if f.is_file())


def _verified(cfg: GenerateConfig):
    """The finished dataset opened by stock `LeRobotDataset`, with its last frame decoded from every video."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset(cfg.repo_id, root=cfg.root)
    if dataset.num_episodes < cfg.num_episodes:
        raise RuntimeError(f"{cfg.root} holds {dataset.num_episodes} episodes, {cfg.num_episodes} were asked for")
    _ = dataset[dataset.num_frames - 1]
    return dataset


def generate_one(cfg: GenerateConfig) -> dict:
    """Generate (or extend) one dataset and measure what this call added."""
    logging.basicConfig(level=logging.WARNING)
    before = _attempts(cfg.root)
    t0 = time.perf_counter()
    generate(cfg)
    wall_s = time.perf_counter() - t0
    added = _attempts(cfg.root)[len(before) :]
    episodes_added = _episodes_kept(cfg, added)
    sim_s = sum(a["frames"] for a in added) / cfg.fps
    dataset = _verified(cfg)
    return {
        "task": cfg.task,
        "style": cfg.style,
        "repo_id": cfg.repo_id,
        "root": str(cfg.root),
        "episodes_total": dataset.num_episodes,
        "frames_total": dataset.num_frames,
        "episodes_added": episodes_added,
        "attempts_added": len(added),
        "operator_success_rate": episodes_added / len(added) if added else None,
        "sim_s": sim_s,
        "wall_s": wall_s,
        "real_time_x": sim_s / wall_s if wall_s > 0 else None,
        "wall_min_per_100_episodes": 100 * wall_s / 60 / episodes_added if episodes_added else None,
        "bytes_on_disk": _bytes_on_disk(cfg.root),
    }


def converted_name(task: str, style: str) -> str:
    """The study dataset of `style` converted to the other action space, e.g. `peg_insertion_vr_wrench`."""
    return f"{task}_{style}_{'pose' if style == 'bilateral' else 'wrench'}"


def convert_one(record: dict, study_root: Path, repo_prefix: str, push: bool = False, private: bool = False) -> dict:
    """Convert one generated dataset to the other action space with the default impedance and law gains,
    unless a conversion of all its episodes exists; `push`: then push it to the hub with its card."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    name = converted_name(record["task"], record["style"])
    dst_repo_id, dst_root = f"{repo_prefix}{name}", study_root / name
    t0 = time.perf_counter()
    if dst_root.exists() and LeRobotDataset(dst_repo_id, root=dst_root).num_episodes == record["episodes_total"]:
        converted = False
    else:
        if dst_root.exists():  # converted before the source was extended
            shutil.rmtree(dst_root)
        convert_dataset(
            record["repo_id"], Path(record["root"]), dst_repo_id, dst_root, ImpedanceGains(), WrenchLawGains()
        )
        converted = True
    if push:
        dataset = LeRobotDataset(dst_repo_id, root=dst_root)
        push_with_card(dataset, private=private)
    return {
        "source_repo_id": record["repo_id"],
        "repo_id": dst_repo_id,
        "root": str(dst_root),
        "episodes_total": LeRobotDataset(dst_repo_id, root=dst_root).num_episodes,
        "converted": converted,
        "wall_s": time.perf_counter() - t0,
    }


def study_configs(args: StudyDataConfig) -> list[GenerateConfig]:
    """One config per task and style, longest time limits first so that parallel workers finish together."""
    tasks = sorted(args.tasks, key=lambda t: -TASKS[t].time_limit_s)
    return [
        GenerateConfig(
            repo_id=f"{args.repo_prefix}{dataset_name(task, style)}",
            root=args.root / dataset_name(task, style),
            task=task,
            style=style,
            num_episodes=args.num_episodes,
            seed=args.seed,
            camera_height=args.camera_height,
            camera_width=args.camera_width,
            vcodec=args.vcodec,
            push_to_hub=args.push_to_hub,
            private=args.private,
            progress=False,
        )
        for task in tasks
        for style in args.styles
    ]


def generate_study(args: StudyDataConfig) -> dict:
    """Generate every dataset, `args.jobs` at a time; returns and writes the report."""
    args.root.mkdir(parents=True, exist_ok=True)
    report_path = args.root / REPORT_FILE
    if not report_path.exists():  # marks the folder as this command's from the start: an interrupted run resumes
        report_path.write_text(json.dumps({"runs": []}))
    configs = study_configs(args)
    t0 = time.perf_counter()
    records = []
    try:
        with worker_pool(args.jobs) as submit:
            futures = {submit(generate_one, cfg): cfg for cfg in configs}
            for future in as_completed(futures):
                record = future.result()
                records.append(record)
                print(
                    f"[study] {record['task']} {record['style']}: {record['episodes_total']} episodes, "
                    f"+{record['episodes_added']} in {record['wall_s'] / 60:.1f} min",
                    flush=True,
                )
            conversions = []
            if args.convert:
                jobs = [
                    submit(convert_one, r, args.root, args.repo_prefix, args.push_to_hub, args.private) for r in records
                ]
                conversions = [job.result() for job in jobs]
    except KeyboardInterrupt:
        for cfg in configs:
            kept = _episodes_kept(cfg, _attempts(cfg.root))
            print(f"[study] interrupted: {cfg.root} keeps {kept} episodes; rerun the command to go on", flush=True)
        raise
    wall_s = time.perf_counter() - t0
    added = sum(r["episodes_added"] for r in records)
    report = {
        "machine": f"{platform.machine()} with {os.cpu_count()} CPUs",
        "jobs": args.jobs,
        "camera": [args.camera_height, args.camera_width],
        "vcodec": args.vcodec,
        "num_episodes_per_dataset": args.num_episodes,
        "wall_s": wall_s,
        "episodes_added": added,
        "machine_min_per_100_episodes": 100 * wall_s / 60 / added if added else None,
        "datasets": sorted(records, key=lambda r: (r["task"], r["style"])),
        "conversions": sorted(conversions, key=lambda r: r["repo_id"]),
    }
    # One entry per run: a rerun that only extends (or finds nothing to add) keeps the earlier runs' timings.
    runs = json.loads(report_path.read_text())["runs"]
    report_path.write_text(json.dumps({"runs": [*runs, report]}, indent=1))
    return report


def format_report(report: dict) -> str:
    """The report as a Markdown table."""
    lines = [
        f"{report['episodes_added']} episodes in {report['wall_s'] / 60:.1f} min on {report['machine']} "
        f"({report['jobs']} datasets at a time): "
        + (
            f"{report['machine_min_per_100_episodes']:.1f} machine-minutes per 100 episodes"
            if report["machine_min_per_100_episodes"]
            else "nothing to add"
        ),
        "",
        "| task | style | episodes | operator success | sim s / episode | min / 100 episodes | real time x | MB |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in report["datasets"]:
        added = r["episodes_added"]
        measured = (
            [
                f"{added}/{r['attempts_added']}",
                f"{r['sim_s'] / added:.1f}",
                f"{r['wall_min_per_100_episodes']:.1f}",
                f"{r['real_time_x']:.2f}",
            ]
            if added
            else ["-"] * 4
        )
        cells = [r["task"], r["style"], str(r["episodes_total"]), *measured, f"{r['bytes_on_disk'] / 1e6:.0f}"]
        lines.append("| " + " | ".join(cells) + " |")
    for c in report["conversions"]:
        done = f"converted in {c['wall_s']:.0f} s" if c["converted"] else "up to date"
        lines.append(f"- {c['source_repo_id']} -> {c['repo_id']}: {c['episodes_total']} episodes, {done}")
    return "\n".join(lines)


def parse_args(argv: list[str] | None = None) -> StudyDataConfig:
    return parse_config(StudyDataConfig, argv, "wrench-act-generate-study")


def main(argv: list[str] | None = None) -> None:
    from wrench_act.scripts.cli_args import run

    args = parse_args(argv)
    run("wrench-act-generate-study", lambda: print(format_report(generate_study(args))))


if __name__ == "__main__":
    main()
