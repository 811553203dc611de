"""The shared backbone: one ResNet pretrained on every task's demonstrations, built once per machine (per spec)
and reused by every task's policies; each frame's loss counts only its own task's objects."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from wrench_act.policies.wrench_act.backbone_pretraining import (
    BackbonePretrainingConfig,
    LocalisationFrames,
    join_frames,
    pretrain_backbone,
)
from wrench_act.scripts.shared_backbone import SharedBackboneSpec, backbone_path, ensure_shared_backbone

H, W = 32, 48
SPEC = SharedBackboneSpec(
    tasks=("peg_insertion", "pen_writing"),
    styles=("bilateral",),
    episodes=2,
    camera_height=H,
    camera_width=W,
    pretraining=BackbonePretrainingConfig(steps=2, batch_size=4, frame_stride=10),
)


def _frames(n_episodes: int, names: list[str], fill: float) -> LocalisationFrames:
    per = 4
    images = torch.full((n_episodes * per, 3, H, W), 100, dtype=torch.uint8)
    targets = np.full((n_episodes * per, len(names)), fill, dtype=np.float32)
    return LocalisationFrames(images, targets, np.repeat(np.arange(n_episodes), per), names)


def test_joined_tasks_have_their_own_target_columns_and_a_task_s_styles_share_them() -> None:
    peg_bilateral = _frames(2, ["hole.x"], 1.0)
    peg_vr = _frames(2, ["hole.x"], 2.0)
    pen = _frames(3, ["paper.x", "line.x"], 3.0)

    joined = join_frames([("peg", peg_bilateral), ("pen", pen), ("peg", peg_vr)])

    assert joined.target_names == ["peg/hole.x", "pen/paper.x", "pen/line.x"]
    assert len(np.unique(joined.episodes)) == 7, "episode indices stay unique across datasets"
    peg_rows = np.r_[0:8, 20:28]
    np.testing.assert_array_equal(joined.targets[peg_rows, 0], [1.0] * 8 + [2.0] * 8)
    assert np.isnan(joined.targets[peg_rows, 1:]).all() and np.isnan(joined.targets[8:20, 0]).all()
    np.testing.assert_array_equal(joined.targets[8:20, 1:], 3.0)


def test_pretraining_on_joined_tasks_ignores_the_other_tasks_targets() -> None:
    joined = join_frames([("peg", _frames(3, ["hole.x"], 0.01)), ("pen", _frames(3, ["paper.x"], 0.02))])

    state, report = pretrain_backbone(joined, BackbonePretrainingConfig(steps=2, batch_size=4))

    assert all(torch.isfinite(v.float()).all() for v in state.values()), "NaN targets must not reach the loss"
    assert set(report["heldout_rms_error_mm"]) == {"peg/hole.x", "pen/paper.x"}
    assert all(np.isfinite(v) for v in report["heldout_rms_error_mm"].values())
    assert len(report["heldout_episodes"]) == 2, "each dataset holds out its own last episode"


@pytest.mark.slow
def test_shared_backbone_is_built_once_reused_when_present_and_rebuilt_identically_when_missing(
    tmp_path: Path,
) -> None:
    path, report, built = ensure_shared_backbone(SPEC, jobs=2, cache=tmp_path)
    assert built and path == backbone_path(SPEC, tmp_path) and path.exists()
    assert {name.split("/")[0] for name in report["heldout_rms_error_mm"]} == {"peg_insertion", "pen_writing"}
    assert not list(tmp_path.glob("*.building")), "the labelled demonstrations are deleted after the build"
    first = load_file(str(path))
    written_ns = path.stat().st_mtime_ns

    again, _, built_again = ensure_shared_backbone(SPEC, jobs=2, cache=tmp_path)
    assert again == path and not built_again and path.stat().st_mtime_ns == written_ns

    path.unlink()
    rebuilt, _, built_anew = ensure_shared_backbone(SPEC, jobs=2, cache=tmp_path)
    assert rebuilt == path and built_anew
    second = load_file(str(rebuilt))
    for name in first:
        assert torch.equal(first[name], second[name]), f"{name}: the same spec must give the same weights"

    assert backbone_path(dataclasses.replace(SPEC, episodes=3), tmp_path) != path, "another spec, another entry"
