"""Success against training steps: every checkpoint of one `lerobot-train` run evaluated by stock `lerobot-eval` on
the same unseen seeds, written as a CSV and a matplotlib PNG (issue 10's learning-curve tool).

For each `<train_dir>/checkpoints/<step>/pretrained_model`, `lerobot-eval` runs `--episodes` episodes of
`wrench_act_sim` from `--eval-seed` on (scene seeds never used in training: the generator uses seed + attempt
from 0), at 50 Hz, and our env's episode log gives each episode's success and 99th-percentile contact force. The
CSV has one row per checkpoint: step, successes, episodes, success rate with its 95 % Wilson interval, median
p99 force (N), the evaluation's wall time (s). Already evaluated checkpoints (a row in the CSV) are skipped, so
the tool can follow a training run that is still going.

Run:
    .venv/bin/python benchmarks/learning_curve.py --train-dir outputs/exp/train --episodes 20 \\
        --camera-height 96 --camera-width 128 --out results/learning_curve_peg
Extra `lerobot-eval` arguments go after `--`, e.g. `-- --env.oracle_state=true --policy.n_action_steps=10`.
"""

import argparse
import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from wrench_act.stats import wilson_interval

BIN = Path(sys.executable).parent
FIELDS = ("step", "successes", "episodes", "success_rate", "ci_low", "ci_high", "median_p99_force_n", "eval_wall_s")


def checkpoints(train_dir: Path) -> list[tuple[int, Path]]:
    """(step, pretrained_model folder) of every numbered checkpoint, in step order."""
    if not (train_dir / "checkpoints").is_dir():
        raise SystemExit(f"learning_curve: {train_dir} has no checkpoints/ (is it a lerobot-train --output_dir?)")
    found = []
    for folder in (train_dir / "checkpoints").iterdir():
        model = folder / "pretrained_model"
        if folder.name.isdigit() and (model / "config.json").exists():
            found.append((int(folder.name), model))
    return sorted(found)


def run_eval(model: Path, args: argparse.Namespace, work: Path, extra_args: list[str]) -> tuple[list[dict], float]:
    """Stock `lerobot-eval` of `model` on `args.episodes` seeds from `args.eval_seed`: our env's episode log (one
    dict per episode, in seed order) and the evaluation's wall time (s)."""
    log = work / "episodes.jsonl"
    if log.exists():
        log.unlink()
    cmd = [
        str(BIN / "lerobot-eval"),
        f"--policy.path={model}",
        "--policy.device=cpu",
        "--env.type=wrench_act_sim",
        f"--env.task={args.task}",
        f"--env.camera_height={args.camera_height}",
        f"--env.camera_width={args.camera_width}",
        f"--env.episode_log={log}",
        f"--eval.n_episodes={args.episodes}",
        "--eval.batch_size=1",
        f"--seed={args.eval_seed}",
        f"--output_dir={work / 'eval'}",
        *extra_args,
    ]
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "HF_HUB_OFFLINE": "1"}
    t0 = time.perf_counter()
    with (work / "eval.log").open("w") as out:
        proc = subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT, env=env)
    if proc.returncode != 0:
        tail = "\n".join((work / "eval.log").read_text().splitlines()[-30:])
        raise RuntimeError(f"lerobot-eval failed on {model} (exit {proc.returncode}):\n{tail}")
    episodes = [json.loads(line) for line in log.read_text().splitlines() if line.strip()]
    return episodes, time.perf_counter() - t0


def summarize(episodes: list[dict], wall_s: float) -> dict:
    """Successes, rate with its 95 % Wilson interval, median per-episode p99 contact force (N), wall time (s)."""
    n, ok = len(episodes), sum(e["success"] for e in episodes)
    lo, hi = wilson_interval(ok, n)
    return {
        "successes": ok,
        "episodes": n,
        "success_rate": round(ok / n, 4),
        "ci_low": round(lo, 4),
        "ci_high": round(hi, 4),
        "median_p99_force_n": round(float(np.median([e["p99_force_n"] for e in episodes])), 2),
        "eval_wall_s": round(wall_s, 1),
    }


def evaluate(model: Path, args: argparse.Namespace, work: Path) -> dict:
    return summarize(*run_eval(model, args, work, args.eval_args))


def plot(rows: list[dict], png: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [r["step"] for r in rows]
    rate = [100 * r["success_rate"] for r in rows]
    low = [100 * r["ci_low"] for r in rows]
    high = [100 * r["ci_high"] for r in rows]
    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    ax.fill_between(steps, low, high, alpha=0.25, label="95 % Wilson interval")
    ax.plot(steps, rate, marker="o", label="success rate")
    ax.set_xlabel("training step")
    ax.set_ylabel(f"success over {rows[-1]['episodes']} unseen seeds (%)")
    ax.set_ylim(0, 100)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--train-dir", type=Path, required=True, help="a lerobot-train --output_dir")
    p.add_argument("--out", type=Path, required=True, help="writes <out>.csv and <out>.png")
    p.add_argument("--task", default="peg_insertion")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--eval-seed", type=int, default=100_000)
    p.add_argument("--camera-height", type=int, default=96)
    p.add_argument("--camera-width", type=int, default=128)
    p.add_argument("--title", default=None)
    p.add_argument("eval_args", nargs="*", help="extra lerobot-eval arguments (after --)")
    args = p.parse_args()
    if args.episodes < 20:
        print(f"note: {args.episodes} episodes per checkpoint; the issue asks for at least 20", file=sys.stderr)
    csv_path, png_path = args.out.with_suffix(".csv"), args.out.with_suffix(".png")
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    rows = list(csv.DictReader(csv_path.open())) if csv_path.exists() else []
    rows = [{k: (int(v) if k in ("step", "successes", "episodes") else float(v)) for k, v in r.items()} for r in rows]
    done = {r["step"] for r in rows}
    work = args.out.parent / f".{args.out.name}_work"
    work.mkdir(parents=True, exist_ok=True)
    for step, model in checkpoints(args.train_dir):
        if step in done:
            continue
        row = {"step": step, **evaluate(model, args, work)}
        rows.append(row)
        rows.sort(key=lambda r: r["step"])
        with csv_path.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=FIELDS)
            writer.writeheader()
            writer.writerows(rows)
        print(
            f"step {step}: {row['successes']}/{row['episodes']} "
            f"({100 * row['ci_low']:.0f}-{100 * row['ci_high']:.0f} %), p99 {row['median_p99_force_n']} N, "
            f"{row['eval_wall_s']:.0f} s",
            flush=True,
        )
    if rows:
        plot(rows, png_path, args.title or f"{args.task}: {args.train_dir.name}")
        print(f"{csv_path}\n{png_path}")


if __name__ == "__main__":
    main()
