"""Speed of one chunk inference per engine, and (optionally) of a training step, on this machine.

Two architectures:
  * `main_job`: the main job's policy (`configs/train_wrench_act_cpu.json`: small ACT, ResNet-18, the wrist camera
    at 96 x 128, the state), the one the CPU rollout runs;
  * `three_camera`: `wrench_act`'s defaults (ACT: ResNet-18, dim_model 512, 4 encoder layers), three cameras.

Each engine (`wrench_act.policies.wrench_act.inference_engine`: eager, compile, onnxruntime; +channels_last,
+int8_linear, +bf16) is timed at each thread count: p50 / p99 / max of one `predict_action_chunk` equivalent
(batch 1, inference mode) on random normalized inputs, after a warm-up. `--check` compares each engine's chunk
with eager's on 100 observations (random weights and inputs, normalized units; `tests/test_inference_engine.py`
checks a trained checkpoint in newtons on recorded frames).

    python benchmarks/bench_policy.py --policy main_job --threads 1 2 --out results/bench_policy/main_job.json
    python benchmarks/bench_policy.py --policy three_camera --engines eager onnxruntime --train
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

import numpy as np
import torch

import wrench_act.plugin  # noqa: F401  (registers the LeRobot types)
from wrench_act.policies.wrench_act import WrenchACTConfig, make_wrench_act_features
from wrench_act.policies.wrench_act.inference_engine import InferenceEngine, make_chunk_function
from wrench_act.policies.wrench_act.modeling_wrench_act import WrenchACTPolicy
from wrench_act.provenance import write_result

CONFIGS = Path(__file__).resolve().parents[1] / "src" / "wrench_act" / "configs"
MAIN_JOB_FIELDS = ("chunk_size", "dim_model", "dim_feedforward", "n_encoder_layers", "n_vae_encoder_layers")
ENGINES = (
    "eager",
    "eager+channels_last",
    "compile",
    "compile+channels_last",
    "onnxruntime",
    "eager+int8_linear",
    "eager+bf16",
    "compile+bf16",
)


def policy_config(architecture: str, height: int, width: int) -> WrenchACTConfig:
    if architecture == "main_job":
        recipe = json.loads((CONFIGS / "train_wrench_act_cpu.json").read_text())["policy"]
        cameras = recipe["camera_names"]
        fields = {name: recipe[name] for name in MAIN_JOB_FIELDS}
    else:
        cameras, fields = ["top", "side", "wrist"], {}
    inputs, outputs = make_wrench_act_features(height, width, cameras)
    return WrenchACTConfig(device="cpu", input_features=inputs, output_features=outputs, camera_names=cameras, **fields)


def observations(cfg: WrenchACTConfig, n: int, seed: int) -> list[dict[str, torch.Tensor]]:
    generator = torch.Generator().manual_seed(seed)
    return [
        {key: torch.randn(1, *ft.shape, generator=generator) for key, ft in cfg.input_features.items()}
        for _ in range(n)
    ]


def time_engine(run, batches: list[dict[str, torch.Tensor]], warmup: int) -> list[float]:
    times = []
    for i, batch in enumerate([*batches[:warmup], *batches]):
        start = time.perf_counter()
        run(dict(batch))
        if i >= warmup:
            times.append(time.perf_counter() - start)
    return times


def bench_training(cfg: WrenchACTConfig, batch_size: int, steps: int, warmup: int) -> list[float]:
    policy = WrenchACTPolicy(cfg).train()
    optimizer = torch.optim.AdamW(
        policy.get_optim_params(), lr=cfg.optimizer_lr, weight_decay=cfg.optimizer_weight_decay
    )
    batch = {key: torch.randn(batch_size, *ft.shape) for key, ft in cfg.input_features.items()}
    batch["action"] = torch.randn(batch_size, cfg.chunk_size, 7)
    batch["action_is_pad"] = torch.zeros(batch_size, cfg.chunk_size, dtype=torch.bool)
    times = []
    for i in range(warmup + steps):
        start = time.perf_counter()
        loss, _ = policy.forward(batch)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), 10.0)  # lerobot-train's default grad_clip_norm
        optimizer.step()
        optimizer.zero_grad()
        if i >= warmup:
            times.append(time.perf_counter() - start)
    return times


def _ms(times: list[float]) -> dict[str, float]:
    values = np.asarray(times) * 1e3
    return {
        "p50_ms": round(float(np.percentile(values, 50)), 2),
        "p99_ms": round(float(np.percentile(values, 99)), 2),
        "max_ms": round(float(values.max()), 2),
        "n": len(times),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", choices=("main_job", "three_camera"), default="main_job")
    parser.add_argument("--size", default="96x128", help="HxW per camera")
    parser.add_argument("--engines", nargs="+", default=list(ENGINES), help="backend[+option...] each")
    parser.add_argument("--threads", nargs="+", type=int, default=[1, 2], help="torch / ONNX Runtime threads")
    parser.add_argument("--runs", type=int, default=300, help="timed inferences per engine and thread count")
    parser.add_argument("--warmup", type=int, default=20)
    parser.add_argument("--check", action="store_true", help="compare each engine's chunks with eager's")
    parser.add_argument("--train", action="store_true", help="also time training steps at --train-batch")
    parser.add_argument("--train-batch", type=int, default=8)
    parser.add_argument("--train-steps", type=int, default=10)
    parser.add_argument("--out", type=Path, default=None, help="write the result JSON here")
    args = parser.parse_args()

    height, width = (int(v) for v in args.size.lower().split("x"))
    torch.manual_seed(0)
    cfg = policy_config(args.policy, height, width)
    policy = WrenchACTPolicy(cfg).eval()
    batches = observations(cfg, args.runs, seed=1)
    reference = None
    if args.check:
        with torch.inference_mode():
            reference = [policy.predict_action_chunk(dict(b)) for b in batches[:100]]
    result: dict = {
        "policy": args.policy,
        "image_size": [height, width],
        "cameras": cfg.camera_names,
        "load_average_before": os.getloadavg(),
        "engines": {},
    }
    for threads in args.threads:
        for text in args.engines:
            torch.set_num_threads(threads)
            torch._dynamo.reset()
            engine = InferenceEngine.parse(text)
            start = time.perf_counter()
            run = make_chunk_function(policy, engine, threads)
            load_s = time.perf_counter() - start
            entry = {"threads": threads, "load_s": round(load_s, 1), **_ms(time_engine(run, batches, args.warmup))}
            if reference is not None:
                with torch.inference_mode():
                    errors = [(run(dict(b)) - r).abs().max().item() for b, r in zip(batches, reference, strict=False)]
                entry["max_abs_error_normalized"] = float(max(errors))
            result["engines"][f"{engine.name}@{threads}"] = entry
            print(f"{engine.name:28s} threads {threads}: {json.dumps(entry)}", flush=True)
    if args.train:
        torch.set_num_threads(max(args.threads))
        times = bench_training(cfg, args.train_batch, args.train_steps, warmup=2)
        result["training"] = {
            "batch": args.train_batch,
            "threads": max(args.threads),
            "median_s": statistics.median(times),
        }
        print("training", json.dumps(result["training"]))
    result["load_average_after"] = os.getloadavg()
    if args.out is not None:
        write_result(args.out, result)


if __name__ == "__main__":
    main()
