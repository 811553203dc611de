"""Where one `lerobot-train` step of `wrench_act` spends its time on this machine, part by part.

Builds what `lerobot-train` builds, with LeRobot's own factories (`LeRobotDataset` with the policy's delta
timestamps, `make_policy`, `make_pre_post_processors`, a DataLoader over LeRobot's `EpisodeAwareSampler`), then
times each part of a step separately: fetching the batch (video decoding and collation in the DataLoader, the
uint8-to-float conversion lerobot-train does), the preprocessor (normalisation), the forward pass, the backward
pass and the optimiser (gradient clipping, AdamW). Medians over `--steps` steps after `--warmup` steps.

Run, for example:
    .venv/bin/python benchmarks/train_step_profile.py --root outputs/demo/dataset \\
        --config configs/train_wrench_act_cpu_smoke.json --batch-size 8 --num-workers 2 --torch-threads 2
Options: `--cameras top wrist` (the policy's image inputs; the others are not decoded), `--set dim_model=256
n_encoder_layers=2` (policy config fields), `--return-uint8`, `--json` to append the result as one line to a file
(with its commit, command line and machine), `--out` to write it as one result file.

Speed levers (issue 24 §4), each off by default so that the eager fp32 step stays the baseline:
`--amp bf16` (the forward under `torch.autocast("cpu", bfloat16)`, as lerobot-train does with
`--policy.use_amp=true`), `--channels-last` (the vision backbone's weights in NHWC), `--optimizer adamw_fused`
(one fused AdamW kernel instead of torch's per-parameter loop, its CPU default) and `--compile` (torch.compile of
the policy's model). `--seed` fixes the weights' initialisation and the sampler, and each step's loss is kept in
`losses`, so that two runs with different levers can be compared step for step.
"""

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import torch

import wrench_act.plugin  # noqa: F401  (registers the LeRobot types)
from wrench_act.features import CAMERA_NAMES
from wrench_act.provenance import provenance, write_result


def build_policy_config(config_path: Path, overrides: list[str], cameras: list[str]):
    """The wrench_act config from a lerobot-train JSON's policy fields, with overrides, seeing `cameras`."""
    from lerobot.configs import PreTrainedConfig

    fields = json.loads(config_path.read_text())["policy"]
    fields = {k: v for k, v in fields.items() if k not in ("type", "push_to_hub", "repo_id")}
    for item in overrides:
        key, _, value = item.partition("=")
        fields[key] = json.loads(value)
    fields["device"] = "cpu"
    cls = PreTrainedConfig.get_choice_class("wrench_act")
    cfg = cls(**fields)
    cfg.camera_names = cameras  # the policy sees these; its config hook stops the dataset decoding the others
    return cfg


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--root", type=Path, required=True, help="a local LeRobotDataset folder")
    p.add_argument("--repo-id", default="local/profile")
    p.add_argument("--config", type=Path, required=True, help="a lerobot-train JSON config (its policy fields)")
    p.add_argument("--batch-size", type=int, default=8)
    p.add_argument("--num-workers", type=int, default=2)
    p.add_argument("--torch-threads", type=int, default=2)
    p.add_argument(
        "--cameras",
        nargs="*",
        default=list(CAMERA_NAMES),
        choices=list(CAMERA_NAMES),
        help="the cameras the policy sees (none: state only, with --set use_oracle_state=true)",
    )
    p.add_argument("--return-uint8", action="store_true", help="LeRobot's dataset.return_uint8 (uint8 frames)")
    p.add_argument("--set", nargs="*", default=[], metavar="FIELD=JSON", help="policy config overrides")
    p.add_argument("--video-backend", default="pyav")
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--warmup", type=int, default=3)
    p.add_argument("--json", type=Path, default=None, help="append the result as a JSON line to this file")
    p.add_argument("--out", type=Path, default=None, help="write the result as one JSON result file")
    p.add_argument("--amp", choices=("none", "bf16"), default="none", help="autocast of the forward pass")
    p.add_argument("--channels-last", action="store_true", help="the vision backbone's weights in NHWC")
    p.add_argument(
        "--optimizer",
        choices=("adamw", "adamw_foreach", "adamw_fused"),
        default="adamw",
        help="torch's AdamW implementation: its CPU default (a loop over parameters), foreach, fused",
    )
    p.add_argument("--compile", action="store_true", help="torch.compile the policy's model (inductor)")
    p.add_argument("--seed", type=int, default=0, help="seed of the weights' initialisation and of the sampler")
    args = p.parse_args()
    torch.set_num_threads(args.torch_threads)
    torch.manual_seed(args.seed)

    from lerobot.datasets import EpisodeAwareSampler, LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.policies import make_policy, make_pre_post_processors

    cameras = args.cameras
    cfg = build_policy_config(args.config, args.set, cameras)
    meta = LeRobotDatasetMetadata(args.repo_id, root=args.root)
    delta_timestamps = resolve_delta_timestamps(cfg, meta)
    dataset = LeRobotDataset(
        args.repo_id,
        root=args.root,
        delta_timestamps=delta_timestamps,
        video_backend=args.video_backend,
        return_uint8=args.return_uint8,
    )
    policy = make_policy(cfg, ds_meta=dataset.meta)
    if args.channels_last and hasattr(policy.model, "backbone"):
        policy.model.backbone.to(memory_format=torch.channels_last)
    if args.compile:
        policy.model = torch.compile(policy.model)
    preprocessor, _ = make_pre_post_processors(cfg, dataset_stats=dataset.meta.stats)
    implementation = {"adamw": {"foreach": False}, "adamw_foreach": {"foreach": True}, "adamw_fused": {"fused": True}}
    optimizer = torch.optim.AdamW(
        policy.get_optim_params(),
        lr=cfg.optimizer_lr,
        weight_decay=cfg.optimizer_weight_decay,
        **implementation[args.optimizer],
    )
    sampler = EpisodeAwareSampler(
        dataset.meta.episodes["dataset_from_index"],
        dataset.meta.episodes["dataset_to_index"],
        shuffle=True,
        seed=args.seed,
    )
    loader = torch.utils.data.DataLoader(
        dataset,
        batch_size=args.batch_size,
        sampler=sampler,
        num_workers=args.num_workers,
        drop_last=True,
        persistent_workers=args.num_workers > 0,
    )
    parts: dict[str, list[float]] = {k: [] for k in ("data", "preprocess", "forward", "backward", "optimizer")}
    losses: list[float] = []
    autocast = torch.autocast("cpu", dtype=torch.bfloat16, enabled=args.amp == "bf16")
    policy.train()
    iterator = iter(loader)
    for step in range(args.warmup + args.steps):
        t0 = time.perf_counter()
        try:
            batch = next(iterator)
        except StopIteration:
            iterator = iter(loader)
            batch = next(iterator)
        for key in dataset.meta.camera_keys:
            if key in batch and batch[key].dtype == torch.uint8:
                batch[key] = batch[key].to(dtype=torch.float32) / 255.0
        t1 = time.perf_counter()
        batch = preprocessor(batch)
        t2 = time.perf_counter()
        with autocast:
            loss, _ = policy.forward(batch)
        t3 = time.perf_counter()
        loss.backward()
        t4 = time.perf_counter()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), 10.0)
        optimizer.step()
        optimizer.zero_grad()
        t5 = time.perf_counter()
        losses.append(round(float(loss.detach()), 5))
        if step >= args.warmup:
            for key, dt in zip(parts, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4), strict=True):
                parts[key].append(dt)
    medians = {k: statistics.median(v) for k, v in parts.items()}
    totals = [sum(step) for step in zip(*parts.values(), strict=True)]
    step_s = statistics.median(totals)
    result = {
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "cpus": torch.get_num_threads(),
        "image_hw": [meta.features[f"observation.images.{c}"]["shape"][:2] for c in cameras[:1]],
        "cameras": cameras,
        "inputs": sorted(cfg.input_features),
        "return_uint8": args.return_uint8,
        "batch_size": args.batch_size,
        "num_workers": args.num_workers,
        "torch_threads": args.torch_threads,
        "overrides": args.set,
        "amp": args.amp,
        "channels_last": args.channels_last,
        "optimizer": args.optimizer,
        "compile": args.compile,
        "seed": args.seed,
        "params_m": round(sum(p.numel() for p in policy.parameters()) / 1e6, 2),
        "median_s": {k: round(v, 4) for k, v in medians.items()},
        "step_s": round(step_s, 4),
        "samples_per_s": round(args.batch_size / step_s, 2),
        "losses": losses,
        # CPU dispatch held back (e.g. to AVX2, to stand for a CPU without bf16 instructions), where it was.
        "environment": {k: os.environ[k] for k in ("ONEDNN_MAX_CPU_ISA", "ATEN_CPU_CAPABILITY") if k in os.environ},
    }
    print(json.dumps({k: v for k, v in result.items() if k != "losses"}))
    if args.out is not None:
        write_result(args.out, result)
    result |= provenance()
    if args.json is not None:
        with args.json.open("a") as f:
            f.write(json.dumps(result) + "\n")


if __name__ == "__main__":
    main()
