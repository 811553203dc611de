"""Training speed levers (issue 24 §4), each measured the same way: `train_step_profile.py` in its own process per
lever, the levers interleaved over several rounds (this VM's speed drifts by tens of percent within minutes), the
median step over the rounds, and each lever's per-step training loss against the eager run's on the same seed,
with a second seed's eager run as the yardstick of noise.

Run on an otherwise idle machine, for example:
    .venv/bin/python benchmarks/train_speed_levers.py --root outputs/demo/dataset --repo-id local/peg \\
        --out results/train_step_profile/levers.json
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from wrench_act.provenance import write_result

ROOT = Path(__file__).resolve().parents[1]
PROFILE = ROOT / "benchmarks" / "train_step_profile.py"
EAGER = "eager fp32, torch's default AdamW"
NOISE = "eager fp32, another seed"
BATCH_SIZE = 8  # the CPU recipe's
# Each lever's train_step_profile.py flags, on top of the CPU recipe's shape (batch 8, wrist camera, 1 worker).
LEVERS: dict[str, list[str]] = {
    EAGER: ["--optimizer", "adamw"],
    NOISE: ["--optimizer", "adamw", "--seed", "1"],
    "fused AdamW": ["--optimizer", "adamw_fused"],
    "fused AdamW + bf16 autocast": ["--optimizer", "adamw_fused", "--amp", "bf16"],
    "fused AdamW + bf16 autocast + channels_last": ["--optimizer", "adamw_fused", "--amp", "bf16", "--channels-last"],
}


def mean_abs_difference(a: list[float], b: list[float]) -> float:
    return statistics.fmean(abs(x - y) for x, y in zip(a, b, strict=True))


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--root", type=Path, required=True, help="a local LeRobotDataset folder (96 x 128 wrist camera)")
    p.add_argument("--repo-id", default="local/profile")
    p.add_argument("--config", type=Path, default=ROOT / "configs" / "train_wrench_act_cpu.json")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--steps", type=int, default=200, help="steps per run, warm-up included")
    p.add_argument("--out", type=Path, default=ROOT / "results" / "train_step_profile" / "levers.json")
    args = p.parse_args()

    runs: dict[str, list[dict]] = {name: [] for name in LEVERS}
    with tempfile.TemporaryDirectory() as tmp:
        for round_index in range(args.rounds):
            for name, flags in LEVERS.items():
                line = Path(tmp) / "run.jsonl"
                line.unlink(missing_ok=True)
                command = [
                    sys.executable,
                    str(PROFILE),
                    "--root",
                    str(args.root),
                    "--repo-id",
                    args.repo_id,
                    "--config",
                    str(args.config),
                    "--batch-size",
                    str(BATCH_SIZE),
                    "--num-workers",
                    "1",
                    "--torch-threads",
                    "2",
                    "--cameras",
                    "wrist",
                    "--warmup",
                    "3",
                    "--steps",
                    str(args.steps - 3),
                    "--json",
                    str(line),
                    *flags,
                ]
                subprocess.run(command, check=True, capture_output=True, timeout=1800)
                runs[name].append(json.loads(line.read_text()))
                print(f"round {round_index + 1}: {name}: {runs[name][-1]['step_s']} s/step", flush=True)

    eager_losses = runs[EAGER][0]["losses"]
    noise = mean_abs_difference(runs[NOISE][0]["losses"], eager_losses)
    eager_step = statistics.median(r["step_s"] for r in runs[EAGER])
    levers = {}
    for name, lever_runs in runs.items():
        step_s = statistics.median(r["step_s"] for r in lever_runs)
        losses = lever_runs[0]["losses"]
        levers[name] = {
            "flags": LEVERS[name],
            "step_s_median": round(step_s, 4),
            "step_s_per_round": [r["step_s"] for r in lever_runs],
            "samples_per_s": round(BATCH_SIZE / step_s, 2),
            "speed_up_vs_eager": round(eager_step / step_s, 2),
            "part_s_median": {
                part: round(statistics.median(r["median_s"][part] for r in lever_runs), 4)
                for part in lever_runs[0]["median_s"]
            },
            "loss_mean_abs_difference_from_eager_same_seed": round(mean_abs_difference(losses, eager_losses), 4),
            "loss_mean_last_100_steps": round(statistics.fmean(losses[-100:]), 4),
            "losses_reproduce_over_rounds": all(r["losses"] == losses for r in lever_runs),
        }
    result = {
        "what": "one lerobot-train step of the CPU recipe's policy (small ACT, wrist camera 96 x 128, batch 8), "
        "part by part, per speed lever; losses of the first steps against the eager run's",
        "dataset": str(args.root),
        "config": str(args.config.name),
        "rounds": args.rounds,
        "steps_per_run": args.steps,
        "loss_noise_between_seeds_mean_abs": round(noise, 4),
        "levers": levers,
    }
    write_result(args.out, result)
    print(
        json.dumps(
            {
                k: (v["step_s_median"], v["speed_up_vs_eager"], v["loss_mean_abs_difference_from_eager_same_seed"])
                for k, v in levers.items()
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
