"""Pretrain ACT's ResNet backbone on twin demonstrations: learn to see where the task's objects are.

ACT starts its vision backbone from ImageNet weights; offline, on the twin, there are none to download, and a
randomly initialised ResNet-18 learns to locate a hole from ACT's action loss alone far too slowly on a CPU
budget. This recipe stands in for the ImageNet start: the same ResNet, trained to regress where each of the
task's objects lies relative to the tool centre point, from one camera's frames of a demonstration dataset.

Targets come from the dataset's `twin.object_positions` (recorded with `wrench-act-generate --object_labels`,
outside the observation namespace): each object position [m] minus the TCP position `ee.x, ee.y, ee.z` [m], in
the base frame, per frame. They are used for pretraining only: the policy built on these weights still takes
only the robot's state and camera images as inputs. Images are normalised with ImageNet's mean and std, as ACT
sees them with `dataset.use_imagenet_stats=true`, and the saved state dict (without the regression head) loads
into ACT through `--policy.pretrained_backbone_weights_path`.
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torchvision
from torch import nn

from wrench_act.features import OBJECT_LABELS_FEATURE

logger = logging.getLogger(__name__)

IMAGE_KEY_PREFIX = "observation.images."
TCP_POSITION_NAMES = ("ee.x", "ee.y", "ee.z")
# Bands of an object's horizontal distance from the TCP [m] in which the held-out error is also reported.
DISTANCE_BANDS_M = (0.0, 0.01, 0.03, 0.1, np.inf)


@dataclass
class BackbonePretrainingConfig:
    """What to learn from and how long.

    Args:
        camera: The camera whose frames train the backbone (ACT shares one backbone over its cameras).
        frame_stride: Use every `frame_stride`-th frame of each episode (consecutive 50 Hz frames are nearly
            the same image).
        holdout_fraction: The last fraction of episodes (at least one, when there are two or more) is held out
            to measure the localisation error; 0 trains on all.
        steps: Optimiser steps (AdamW, cosine decay to zero).
        batch_size: Images per step.
        lr: Peak learning rate.
        weight_decay: AdamW weight decay.
        seed: Seeds the shuffling and the network's initialisation.
        vision_backbone: A torchvision ResNet name; the policy's `vision_backbone` must be the same.
        torch_threads: CPU threads of the training step. Part of the result, not only of its speed: the thread
            count sets the order of floating-point sums, so the same frames, seed and thread count give the same
            weights bit for bit on one CPU, and another count gives other weights.
    """

    camera: str = "wrist"
    frame_stride: int = 2
    holdout_fraction: float = 0.1
    steps: int = 600
    batch_size: int = 32
    lr: float = 1e-3
    weight_decay: float = 1e-4
    seed: int = 0
    vision_backbone: str = "resnet18"
    torch_threads: int = 2


@contextmanager
def _deterministic_torch(threads: int) -> Iterator[None]:
    """Deterministic kernels and a fixed intra-op thread count for the block; torch's settings are restored."""
    threads_before = torch.get_num_threads()
    deterministic_before = torch.are_deterministic_algorithms_enabled()
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True)
    try:
        yield
    finally:
        torch.set_num_threads(threads_before)
        torch.use_deterministic_algorithms(deterministic_before)


@dataclass
class LocalisationFrames:
    """Frames of one camera and their targets, object positions relative to the TCP [m], base frame.

    Frames of several datasets (tasks) are joined by `join_frames`: a target that does not belong to a frame's
    dataset (another task's object) is NaN there and plays no part in the loss or the errors.
    """

    images: torch.Tensor  # (N, 3, H, W) uint8
    targets: np.ndarray  # (N, 3 * objects) float32 [m], NaN where not a target of the frame's dataset
    episodes: np.ndarray  # (N,) episode index of each frame, unique across joined datasets
    target_names: list[str]
    datasets: np.ndarray | None = None  # (N,) which joined dataset each frame came from; None: one dataset

    def dataset_ids(self) -> np.ndarray:
        return np.zeros(len(self.episodes), dtype=np.int64) if self.datasets is None else self.datasets


def join_frames(parts: list[tuple[str, LocalisationFrames]]) -> LocalisationFrames:
    """The frames of several datasets as one set. Parts of the same name (a task's bilateral and VR
    demonstrations) share their target columns, named `<name>/<target>`; other parts' targets are NaN there.
    Episode indices are made unique, and each part is its own dataset for the held-out split."""
    columns: dict[str, tuple[int, list[str]]] = {}
    for name, frames in parts:
        if name not in columns:
            columns[name] = (sum(len(c[1]) for c in columns.values()), frames.target_names)
        elif columns[name][1] != frames.target_names:
            raise ValueError(f"parts named {name!r} have different targets: {columns[name][1]}, {frames.target_names}")
    width = sum(len(names) for _, names in columns.values())
    targets, episodes, datasets = [], [], []
    episode_offset = 0
    for k, (name, frames) in enumerate(parts):
        first = columns[name][0]
        block = np.full((len(frames.targets), width), np.nan, dtype=np.float32)
        block[:, first : first + frames.targets.shape[1]] = frames.targets
        targets.append(block)
        episodes.append(frames.episodes + episode_offset)
        datasets.append(np.full(len(frames.episodes), k, dtype=np.int64))
        episode_offset += int(frames.episodes.max()) + 1 if len(frames.episodes) else 0
    return LocalisationFrames(
        torch.cat([f.images for _, f in parts]),
        np.concatenate(targets),
        np.concatenate(episodes),
        [f"{name}/{target}" for name, (_, names) in columns.items() for target in names],
        np.concatenate(datasets),
    )


def relative_object_positions(state: np.ndarray, env_state: np.ndarray, state_names: list[str]) -> np.ndarray:
    """Each 3-D object position of `env_state` minus the TCP position from `state` [m], base frame."""
    tcp = state[:, [state_names.index(name) for name in TCP_POSITION_NAMES]]
    objects = env_state.reshape(len(env_state), -1, 3)
    return (objects - tcp[:, None, :]).reshape(len(env_state), -1).astype(np.float32)


def load_localisation_frames(dataset, camera: str, frame_stride: int) -> LocalisationFrames:
    """Decode every `frame_stride`-th frame of `camera` from a `LeRobotDataset` with an oracle state.

    All of them are held in memory as uint8, 3 x H x W bytes each: 200 peg demonstrations at stride 2 make
    about 21k frames, 0.8 GB at 96 x 128 and 4.8 GB at 240 x 320. Raise `frame_stride` for larger images.
    """
    from lerobot.datasets.video_utils import decode_video_frames

    features = dataset.meta.features
    image_key = IMAGE_KEY_PREFIX + camera
    if OBJECT_LABELS_FEATURE not in features:
        raise ValueError(
            f"the dataset has no {OBJECT_LABELS_FEATURE!r} to learn object positions from; record them with "
            "`wrench-act-generate --object_labels`"
        )
    if image_key not in dataset.meta.video_keys:
        cameras = sorted(k.removeprefix(IMAGE_KEY_PREFIX) for k in dataset.meta.video_keys)
        raise ValueError(f"the dataset has no camera {camera!r} stored as video; it has {cameras}")
    state_names = list(features["observation.state"]["names"])
    env_names = list(features[OBJECT_LABELS_FEATURE]["names"])
    table = dataset.hf_dataset.with_format("numpy")
    episode_index = np.asarray(table["episode_index"]).reshape(-1)
    frame_index = np.asarray(table["frame_index"]).reshape(-1)
    timestamps = np.asarray(table["timestamp"], dtype=np.float64).reshape(-1)
    state = np.stack(table["observation.state"]).astype(np.float64)
    env_state = np.stack(table[OBJECT_LABELS_FEATURE]).astype(np.float64)

    keep = frame_index % frame_stride == 0
    images = []
    for ep in np.unique(episode_index[keep]):
        rows = np.flatnonzero(keep & (episode_index == ep))
        offset = float(dataset.meta.episodes[int(ep)][f"videos/{image_key}/from_timestamp"])
        video = dataset.root / dataset.meta.get_video_file_path(int(ep), image_key)
        ts = [offset + float(t) for t in timestamps[rows]]
        images.append(decode_video_frames(video, ts, dataset.tolerance_s, backend="pyav", return_uint8=True))
    targets = relative_object_positions(state[keep], env_state[keep], state_names)
    names = [
        f"{env_names[3 * i].rsplit('.', 1)[0]}_rel_tcp.{axis}" for i in range(len(env_names) // 3) for axis in "xyz"
    ]
    return LocalisationFrames(torch.cat(images), targets, episode_index[keep], names)


def _resnet(name: str, outputs: int) -> nn.Module:
    if not name.startswith("resnet"):
        raise ValueError(f"only torchvision ResNets are ACT backbones; got {name!r}")
    return getattr(torchvision.models, name)(weights=None, num_classes=outputs)


def _normalise(images_uint8: torch.Tensor) -> torch.Tensor:
    from lerobot.utils.constants import IMAGENET_STATS

    mean = torch.tensor(IMAGENET_STATS["mean"], dtype=torch.float32)
    std = torch.tensor(IMAGENET_STATS["std"], dtype=torch.float32)
    return (images_uint8.float() / 255.0 - mean) / std


@torch.no_grad()
def _errors_m(model: nn.Module, images: torch.Tensor, targets: np.ndarray, mean, std, batch: int) -> np.ndarray:
    """Prediction minus target for every frame and target [m]."""
    model.eval()
    preds = [model(_normalise(images[i : i + batch])).numpy() for i in range(0, len(images), batch)]
    model.train()
    return np.concatenate(preds) * std + mean - targets


def rms_by_distance_mm(errors_m: np.ndarray, targets: np.ndarray, names: list[str]) -> dict:
    """Per object: the RMS error per axis [mm] of the frames in each band of the object's horizontal distance
    from the TCP (`DISTANCE_BANDS_M`), and how many frames each band holds: how well the camera places an object
    when the arm is near it, which an RMS over whole episodes hides."""
    bands = {}
    for k in range(len(names) // 3):
        columns = slice(3 * k, 3 * k + 3)
        distance_m = np.linalg.norm(targets[:, 3 * k : 3 * k + 2], axis=1)
        per_band = {}
        for lo, hi in zip(DISTANCE_BANDS_M[:-1], DISTANCE_BANDS_M[1:], strict=True):
            rows = (distance_m >= lo) & (distance_m < hi)
            if rows.any():
                rms = np.sqrt(np.mean(errors_m[rows, columns] ** 2, axis=0))
                label = f"{1000 * lo:g}-{1000 * hi:g} mm" if np.isfinite(hi) else f">{1000 * lo:g} mm"
                per_band[label] = {"frames": int(rows.sum()), "rms_mm": [round(1000 * float(e), 2) for e in rms]}
        bands[names[3 * k].rsplit(".", 1)[0]] = per_band
    return bands


def _heldout_frames(frames: LocalisationFrames, fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """Which frames are held out (the last `fraction` of each joined dataset's episodes, at least one where a
    dataset has two or more), and those episodes."""
    is_val = np.zeros(len(frames.episodes), dtype=bool)
    held = []
    ids = frames.dataset_ids()
    for k in np.unique(ids):
        episodes = np.unique(frames.episodes[ids == k])
        n_val = int(round(len(episodes) * fraction))
        if fraction > 0 and len(episodes) > 1:
            n_val = max(n_val, 1)  # a few episodes still get a held-out error
        val_eps = episodes[len(episodes) - n_val :] if n_val else episodes[:0]
        is_val |= np.isin(frames.episodes, val_eps)
        held += [int(e) for e in val_eps]
    return is_val, np.asarray(held, dtype=np.int64)


def pretrain_backbone(frames: LocalisationFrames, cfg: BackbonePretrainingConfig) -> tuple[dict, dict]:
    """Train a ResNet to regress `frames.targets`; return its trunk's state dict (no `fc`) and a report with
    the held-out RMS error per target [mm] against always predicting the training mean. Deterministic: the
    same frames and config give the same weights (see `BackbonePretrainingConfig.torch_threads`)."""
    with _deterministic_torch(cfg.torch_threads):
        return _pretrain(frames, cfg)


def _pretrain(frames: LocalisationFrames, cfg: BackbonePretrainingConfig) -> tuple[dict, dict]:
    is_val, val_eps = _heldout_frames(frames, cfg.holdout_fraction)
    train_idx = np.flatnonzero(~is_val)
    if len(train_idx) < cfg.batch_size:
        raise ValueError(f"{len(train_idx)} training frames is fewer than one batch of {cfg.batch_size}")
    mean = np.nanmean(frames.targets[train_idx], axis=0)
    std = np.nanstd(frames.targets[train_idx], axis=0) + 1e-6
    targets_n = torch.from_numpy((frames.targets - mean) / std)
    applies = ~torch.isnan(targets_n)  # which targets belong to each frame's dataset
    targets_n = torch.nan_to_num(targets_n)

    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    model = _resnet(cfg.vision_backbone, frames.targets.shape[1])
    optimizer = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay, fused=True)
    schedule = torch.optim.lr_scheduler.LambdaLR(
        optimizer, lambda step: 0.5 * (1 + math.cos(math.pi * min(step, cfg.steps) / cfg.steps))
    )
    order = rng.permutation(train_idx)
    cursor = 0
    t0 = time.perf_counter()
    losses = []
    model.train()
    for step in range(cfg.steps):
        if cursor + cfg.batch_size > len(order):
            order, cursor = rng.permutation(train_idx), 0
        idx = order[cursor : cursor + cfg.batch_size]
        cursor += cfg.batch_size
        mask = applies[idx]
        loss = nn.functional.smooth_l1_loss(model(_normalise(frames.images[idx]))[mask], targets_n[idx][mask])
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        schedule.step()
        losses.append(loss.item())
        if (step + 1) % 50 == 0:
            elapsed_s = time.perf_counter() - t0
            logger.info("step %d/%d loss %.4f (%.1f s)", step + 1, cfg.steps, np.mean(losses[-50:]), elapsed_s)
    train_s = time.perf_counter() - t0

    report: dict = {
        "config": asdict(cfg),
        "target_names": frames.target_names,
        "train_frames": int(len(train_idx)),
        "heldout_frames": int(is_val.sum()),
        "heldout_episodes": [int(e) for e in val_eps],
        "train_wall_s": round(train_s, 1),
        "final_loss": float(np.mean(losses[-50:])),
    }
    if is_val.any():
        val = np.flatnonzero(is_val)
        errors = _errors_m(model, frames.images[val], frames.targets[val], mean, std, 64)
        rms = np.sqrt(np.nanmean(errors**2, axis=0))
        baseline = np.sqrt(np.nanmean((frames.targets[val] - mean) ** 2, axis=0))
        report["heldout_rms_error_mm"] = {n: round(1000 * float(e), 2) for n, e in zip(frames.target_names, rms)}
        report["heldout_rms_of_mean_predictor_mm"] = {
            n: round(1000 * float(e), 2) for n, e in zip(frames.target_names, baseline)
        }
        if frames.datasets is None:  # one task: every target belongs to every frame
            report["heldout_rms_error_by_distance"] = rms_by_distance_mm(
                errors, frames.targets[val], frames.target_names
            )
    state = {k: v.detach().clone() for k, v in model.state_dict().items() if not k.startswith("fc.")}
    return state, report


def save_backbone(state: dict, report: dict, path: Path) -> None:
    """Write the trunk as safetensors and the report beside it (`<name>.json`)."""
    from safetensors.torch import save_file

    path.parent.mkdir(parents=True, exist_ok=True)
    save_file({k: v.contiguous() for k, v in state.items()}, str(path))
    path.with_suffix(".json").write_text(json.dumps(report, indent=2) + "\n")
