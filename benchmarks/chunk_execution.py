"""How a trained checkpoint executes its action chunks, compared on the same unseen seeds (issue 10's chunk-execution
diagnosis and the paper's inference-frequency question).

Each mode is one stock `lerobot-eval` run of the same `pretrained_model` on the same `--episodes` seeds from
`--eval-seed` (scene seeds never used in training), at 50 Hz in simulated time:
- `chunk10`: 10 actions per inference (an inference every 200 ms); `chunk20`: 20 (every 400 ms);
- `chunk1`: 1 action per inference (every 20 ms, as the paper runs it);
- `ensemble`: 1 action per inference, averaged over every chunk that predicted it with ACT's temporal ensembling
  (weights exp(-coeff * i), i = 0 for the oldest prediction; coeff 0.01 as in ACT);
- `async60ms`: a query every step whose chunk arrives 60 ms (3 steps) later, each step executing the action
  predicted for its own time (the asynchronous rollout on a CPU that infers in 60 ms).
Because the seeds are shared, modes are compared seed by seed with the exact McNemar test against the first mode.
Writes `<out>.json` with each mode's success, 95 % Wilson interval, median p99 contact force (N), wall time (s)
and the solved seeds.

Run:
    .venv/bin/python benchmarks/chunk_execution.py --model outputs/demo/train/checkpoints/last/pretrained_model \\
        --episodes 20 --eval-seed 200000 --out results/chunk_execution/peg
"""

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from learning_curve import run_eval, summarize  # noqa: E402

from wrench_act.provenance import provenance, write_result  # noqa: E402
from wrench_act.stats import mcnemar_exact_test  # noqa: E402

ENSEMBLE_COEFF = 0.01
MODES: dict[str, list[str]] = {
    "chunk10": ["--policy.n_action_steps=10"],
    "chunk20": ["--policy.n_action_steps=20"],
    "chunk1": ["--policy.n_action_steps=1"],
    "ensemble": ["--policy.n_action_steps=1", f"--policy.temporal_ensemble_coeff={ENSEMBLE_COEFF}"],
    # The paper's 50 Hz re-inference with this CPU's latency (60 ms, 3 steps late), as the async rollout runs it.
    "async60ms": ["--policy.inference_hz=50", "--policy.inference_latency_s=0.06"],
}


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--model", type=Path, required=True, help="a lerobot-train pretrained_model folder")
    p.add_argument("--out", type=Path, required=True, help="writes <out>.json")
    p.add_argument("--modes", nargs="+", default=["chunk10", "chunk1", "ensemble"], choices=list(MODES))
    p.add_argument("--task", default="peg_insertion")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--eval-seed", type=int, default=200_000)
    p.add_argument("--camera-height", type=int, default=96)
    p.add_argument("--camera-width", type=int, default=128)
    args = p.parse_args()
    json_path = args.out.with_suffix(".json")
    json_path.parent.mkdir(parents=True, exist_ok=True)
    report = json.loads(json_path.read_text()) if json_path.exists() else {}
    if report and report.get("model") != str(args.model):
        raise SystemExit(f"chunk_execution: {json_path} holds another model's results; give another --out")
    report.update(
        model=str(args.model), task=args.task, eval_seeds=[args.eval_seed, args.eval_seed + args.episodes - 1]
    )
    report.setdefault("modes", {})
    started = provenance()  # the code that runs the modes, not the checkout's state when the last one ends
    for mode in args.modes:
        if mode in report["modes"]:
            continue
        work = args.out.parent / f".{args.out.name}_{mode}"
        work.mkdir(parents=True, exist_ok=True)
        episodes, wall_s = run_eval(args.model, args, work, MODES[mode])
        row = summarize(episodes, wall_s)
        row["lerobot_eval_args"] = MODES[mode]
        row["solved_seeds"] = sorted(e["seed"] for e in episodes if e["success"])
        row["commit"] = started["commit"]
        report["modes"][mode] = row
        print(
            f"{mode}: {row['successes']}/{row['episodes']} ({100 * row['ci_low']:.0f}-{100 * row['ci_high']:.0f} %), "
            f"median p99 {row['median_p99_force_n']} N, {row['eval_wall_s']:.0f} s",
            flush=True,
        )
        write_result(json_path, report, started)
    base_name = args.modes[0]
    base = set(report["modes"][base_name]["solved_seeds"])
    for mode, row in report["modes"].items():
        if mode == base_name:
            continue
        solved = set(row["solved_seeds"])
        row[f"mcnemar_p_vs_{base_name}"] = round(mcnemar_exact_test(len(solved - base), len(base - solved)), 4)
    write_result(json_path, report, started)
    print(json_path)


if __name__ == "__main__":
    main()
