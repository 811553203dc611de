"""One camera backbone for every task's policies, pretrained once per machine on all tasks' demonstrations.

`ensure_shared_backbone(spec)` returns the machine's backbone for `spec`, building it when it is missing: it
generates a few labelled demonstrations of every task in each style (`wrench-act-generate --object_labels`,
several side by side), pretrains one ResNet to locate every task's objects relative to the TCP
(`backbone_pretraining`, one output column per object coordinate of each task), writes the trunk into the cache
and deletes the demonstrations. The cache folder is named after a hash of the spec, so every policy that asks
for the same spec starts from the same weights, and a changed spec builds its own.

Cache: `$WRENCH_ACT_CACHE/backbones/`, default `$XDG_CACHE_HOME/wrench_act/backbones/` (`~/.cache/...`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

from wrench_act.policies.wrench_act.backbone_pretraining import BackbonePretrainingConfig

logger = logging.getLogger(__name__)

SPEC_FILE = "spec.json"
# Raised when the way a shared backbone is built changes, so that older cache entries are not reused.
BUILD_VERSION = 1


@dataclass(frozen=True)
class SharedBackboneSpec:
    """What the shared backbone is pretrained on.

    Args:
        tasks: Twin tasks whose demonstrations it sees.
        styles: Demonstration styles of each task ("bilateral", "vr"): the frames every policy of a task sees.
        episodes: Demonstrations per task and style.
        seed: First scene seed of each dataset; scenes seed .. seed + attempts - 1, never evaluation scenes.
        camera_height: Image height [pixels]; the policies' cameras must have the same.
        camera_width: Image width [pixels].
        pretraining: The pretraining recipe (camera, steps, batch, learning rate, seed, threads).
    """

    tasks: tuple[str, ...] = ("peg_insertion", "connector_insertion", "fuse_clipping", "fan_insertion", "pen_writing")
    styles: tuple[str, ...] = ("bilateral", "vr")
    episodes: int = 20
    seed: int = 50_000
    camera_height: int = 96
    camera_width: int = 128
    pretraining: BackbonePretrainingConfig = field(default_factory=BackbonePretrainingConfig)

    @classmethod
    def from_dict(cls, fields: dict) -> SharedBackboneSpec:
        fields = dict(fields)
        pretraining = BackbonePretrainingConfig(**fields.pop("pretraining", {}))
        for name in ("tasks", "styles"):
            if name in fields:
                fields[name] = tuple(fields[name])
        return cls(**fields, pretraining=pretraining)

    def key(self) -> str:
        """A short hash of the spec and of how it is built: the name of its cache folder."""
        text = json.dumps({"build_version": BUILD_VERSION, **dataclasses.asdict(self)}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def cache_dir() -> Path:
    """Where this machine keeps its shared backbones."""
    if os.environ.get("WRENCH_ACT_CACHE"):
        return Path(os.environ["WRENCH_ACT_CACHE"]) / "backbones"
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "wrench_act" / "backbones"


def backbone_path(spec: SharedBackboneSpec, cache: Path | None = None) -> Path:
    """The weights file of `spec`'s backbone (it may not exist yet); its report is the `.json` beside it."""
    return (cache or cache_dir()) / f"shared-{spec.key()}" / f"{spec.pretraining.camera}.safetensors"


def ensure_shared_backbone(
    spec: SharedBackboneSpec, jobs: int = 2, cache: Path | None = None
) -> tuple[Path, dict, bool]:
    """The path of `spec`'s backbone, its report, and whether this call built it (False: it was reused)."""
    path = backbone_path(spec, cache)
    folder = path.parent
    if path.exists() and (folder / SPEC_FILE).exists():
        if json.loads((folder / SPEC_FILE).read_text()) == _spec_record(spec):
            return path, json.loads(path.with_suffix(".json").read_text()), False
    report = _build(spec, folder, jobs)
    return path, report, True


def _spec_record(spec: SharedBackboneSpec) -> dict:
    return json.loads(json.dumps({"build_version": BUILD_VERSION, **dataclasses.asdict(spec)}))


def _build(spec: SharedBackboneSpec, folder: Path, jobs: int) -> dict:
    """Generate the labelled demonstrations (resumable), pretrain, and move the result into `folder`."""
    from wrench_act.policies.wrench_act.backbone_pretraining import pretrain_backbone, save_backbone
    from wrench_act.scripts.generate import GenerateConfig, generate
    from wrench_act.scripts.worker_pool import worker_pool

    work = folder.with_name(folder.name + ".building")
    configs = [
        GenerateConfig(
            repo_id=f"local/shared_backbone_{task}_{style}",
            root=work / f"{task}_{style}",
            task=task,
            style=style,
            num_episodes=spec.episodes,
            seed=spec.seed,
            camera_height=spec.camera_height,
            camera_width=spec.camera_width,
            object_labels=True,
            progress=False,
        )
        for task in spec.tasks
        for style in spec.styles
    ]
    t0 = time.perf_counter()
    logger.info("building the shared backbone %s: %d labelled datasets, %d at a time", folder, len(configs), jobs)
    with worker_pool(min(jobs, len(configs))) as submit:
        for future in [submit(generate, cfg) for cfg in configs]:
            future.result()
    generate_s = time.perf_counter() - t0

    frames = _load_frames(configs, spec.pretraining)
    state, report = pretrain_backbone(frames, spec.pretraining)
    report = {
        **report,
        "shared_backbone": _spec_record(spec),
        "generate_wall_s": round(generate_s, 1),
        "build_wall_s": round(time.perf_counter() - t0, 1),
    }
    staging = work / "result"
    save_backbone(state, report, staging / f"{spec.pretraining.camera}.safetensors")
    (staging / SPEC_FILE).write_text(json.dumps(_spec_record(spec), indent=1) + "\n")
    if folder.exists():
        shutil.rmtree(folder)  # a stale or half-written entry of the same spec
    staging.rename(folder)
    shutil.rmtree(work)
    return report


def _load_frames(configs: list, pretraining: BackbonePretrainingConfig):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from wrench_act.policies.wrench_act.backbone_pretraining import join_frames, load_localisation_frames

    parts = []
    for cfg in configs:
        dataset = LeRobotDataset(cfg.repo_id, root=cfg.root, video_backend="pyav")
        parts.append((cfg.task, load_localisation_frames(dataset, pretraining.camera, pretraining.frame_stride)))
    return join_frames(parts)
