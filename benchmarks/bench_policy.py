"""Speed of the default `wrench_act` policy (stock ACT, ResNet-18, 3 cameras) on this machine.

Prints
  * the median wall time of one chunk inference (`predict_action_chunk`, batch 1, no grad) per image size, and
  * training steps/s at batch 8 (forward + backward + grad-clip + AdamW step, the work of one lerobot-train
    update without data loading), median over steps after warm-up.

Inputs are random tensors of the right shapes (already "normalized"), so this measures the network only.
    python benchmarks/bench_policy.py                       # defaults: 96x128 and 240x320, 20 runs, 10 steps
    python benchmarks/bench_policy.py --device cuda --runs 50
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import torch

import wrench_act.plugin  # noqa: F401  (registers the LeRobot types)
from wrench_act.policies.wrench_act import WrenchACTConfig, make_wrench_act_features
from wrench_act.policies.wrench_act.modeling_wrench_act import WrenchACTPolicy


def _sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def _policy(height: int, width: int, device: str) -> WrenchACTPolicy:
    inputs, outputs = make_wrench_act_features(height, width)
    cfg = WrenchACTConfig(device=device, input_features=inputs, output_features=outputs)
    return WrenchACTPolicy(cfg).to(device)


def _observation(policy: WrenchACTPolicy, batch_size: int, device: str) -> dict[str, torch.Tensor]:
    return {k: torch.randn(batch_size, *ft.shape, device=device) for k, ft in policy.config.input_features.items()}


def bench_inference(height: int, width: int, runs: int, warmup: int, device: str) -> list[float]:
    policy = _policy(height, width, device).eval()
    batch = _observation(policy, 1, device)
    times = []
    for i in range(warmup + runs):
        _sync(device)
        t0 = time.perf_counter()
        chunk = policy.predict_action_chunk(batch)
        _sync(device)
        if i >= warmup:
            times.append(time.perf_counter() - t0)
    assert chunk.shape == (1, policy.config.chunk_size, 7)
    return times


def bench_training(height: int, width: int, batch_size: int, steps: int, warmup: int, device: str) -> list[float]:
    policy = _policy(height, width, device).train()
    cfg = policy.config
    optimizer = torch.optim.AdamW(
        policy.get_optim_params(), lr=cfg.optimizer_lr, weight_decay=cfg.optimizer_weight_decay
    )
    batch = _observation(policy, batch_size, device)
    batch["action"] = torch.randn(batch_size, cfg.chunk_size, 7, device=device)
    batch["action_is_pad"] = torch.zeros(batch_size, cfg.chunk_size, dtype=torch.bool, device=device)
    times = []
    for i in range(warmup + steps):
        _sync(device)
        t0 = time.perf_counter()
        loss, _ = policy.forward(batch)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), 10.0)  # lerobot-train's default grad_clip_norm
        optimizer.step()
        optimizer.zero_grad()
        _sync(device)
        if i >= warmup:
            times.append(time.perf_counter() - t0)
    return times


def _size(text: str) -> tuple[int, int]:
    h, w = text.lower().split("x")
    return int(h), int(w)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", nargs="+", type=_size, default=[(96, 128), (240, 320)], help="HxW per camera")
    parser.add_argument("--runs", type=int, default=20, help="timed inference runs per size")
    parser.add_argument("--train-size", type=_size, default=(96, 128))
    parser.add_argument("--train-batch", type=int, default=8)
    parser.add_argument("--train-steps", type=int, default=10, help="timed training steps")
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=None, help="torch.set_num_threads (default: torch's)")
    args = parser.parse_args()

    if args.threads:
        torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    print(
        f"torch {torch.__version__}, device {args.device}, threads {torch.get_num_threads()}, "
        f"cpus {os.cpu_count()}, {platform.processor() or platform.machine()}, load avg {load}"
    )
    print(
        "policy: wrench_act defaults (ACT: resnet18, dim_model 512, 4 enc / 1 dec layers, VAE), 3 cameras, chunk 50 x 7"
    )
    for h, w in args.sizes:
        times = bench_inference(h, w, args.runs, args.warmup, args.device)
        print(
            f"inference predict_action_chunk 3 cams {h}x{w}: median {statistics.median(times) * 1e3:.1f} ms "
            f"(min {min(times) * 1e3:.1f}, max {max(times) * 1e3:.1f}, n={len(times)})"
        )
    h, w = args.train_size
    times = bench_training(h, w, args.train_batch, args.train_steps, max(1, args.warmup // 2 + 1), args.device)
    med = statistics.median(times)
    print(
        f"training batch {args.train_batch} 3 cams {h}x{w}: median {med:.3f} s/step = {1 / med:.2f} steps/s "
        f"(min {min(times):.3f}, max {max(times):.3f}, n={len(times)})"
    )
    if load is not None:
        print(f"load avg after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
