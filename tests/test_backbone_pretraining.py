"""Backbone pretraining on twin demonstrations: targets are object positions relative to the TCP, and the trunk
it writes is exactly what ACT's backbone starts from."""

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from tests.cli import generate_dataset, run_cli
from wrench_act.features import STATE_NAMES
from wrench_act.policies.wrench_act.backbone_pretraining import (
    BackbonePretrainingConfig,
    LocalisationFrames,
    pretrain_backbone,
    relative_object_positions,
    rms_by_distance_mm,
)

H, W = 32, 48


def test_targets_are_object_positions_relative_to_the_tcp_in_metres() -> None:
    state = np.zeros((2, len(STATE_NAMES)))
    state[:, [STATE_NAMES.index(n) for n in ("ee.x", "ee.y", "ee.z")]] = [[0.5, 0.1, 0.3], [0.4, 0.0, 0.2]]
    state[:, STATE_NAMES.index("ft.fz")] = 12.0  # other state values play no part
    objects = np.array([[0.52, 0.08, 0.05, 0.6, 0.1, 0.0], [0.52, 0.08, 0.05, 0.6, 0.1, 0.0]])

    rel = relative_object_positions(state, objects, list(STATE_NAMES))

    np.testing.assert_allclose(
        rel, [[0.02, -0.02, -0.25, 0.1, 0.0, -0.3], [0.12, 0.08, -0.15, 0.2, 0.1, -0.2]], atol=1e-6
    )


def _frames(episodes: int = 4, per_episode: int = 6) -> LocalisationFrames:
    generator = torch.Generator().manual_seed(0)
    images = torch.randint(0, 256, (episodes * per_episode, 3, H, W), dtype=torch.uint8, generator=generator)
    targets = np.random.default_rng(0).normal(scale=0.01, size=(len(images), 3)).astype(np.float32)
    return LocalisationFrames(images, targets, np.repeat(np.arange(episodes), per_episode), ["x", "y", "z"])


def test_pretraining_with_the_same_seed_gives_the_same_weights_whatever_the_callers_thread_count() -> None:
    frames = _frames()
    cfg = BackbonePretrainingConfig(steps=3, batch_size=4, seed=7, torch_threads=2)
    threads = torch.get_num_threads()
    first, _ = pretrain_backbone(frames, cfg)
    try:
        torch.set_num_threads(1)  # another caller's setting: a different order of float sums, unless pinned
        second, _ = pretrain_backbone(frames, cfg)
        assert torch.get_num_threads() == 1, "the caller's thread count is restored"
    finally:
        torch.set_num_threads(threads)
    other_seed, _ = pretrain_backbone(frames, BackbonePretrainingConfig(steps=3, batch_size=4, seed=8))

    assert first.keys() == second.keys()
    for name in first:
        assert torch.equal(first[name], second[name]), name
    assert not all(torch.equal(first[n], other_seed[n]) for n in first), "the seed must matter"


def test_the_report_splits_the_heldout_error_by_the_objects_distance_from_the_tcp() -> None:
    """A camera that places an object to 1 mm when the arm is over it and to 4 mm from afar: the bands say so,
    where one RMS over the whole episode would say 2.9 mm."""
    targets = np.array([[0.005, 0.0, -0.1]] * 4 + [[0.05, 0.0, -0.1]] * 4, dtype=np.float32)
    errors = np.array([[0.001, -0.001, 0.001]] * 4 + [[0.004, 0.004, -0.004]] * 4)
    bands = rms_by_distance_mm(errors, targets, ["seat_rel_tcp.x", "seat_rel_tcp.y", "seat_rel_tcp.z"])
    assert bands == {
        "seat_rel_tcp": {
            "0-10 mm": {"frames": 4, "rms_mm": [1.0, 1.0, 1.0]},
            "30-100 mm": {"frames": 4, "rms_mm": [4.0, 4.0, 4.0]},
        }
    }
    _, report = pretrain_backbone(_frames(), BackbonePretrainingConfig(steps=1, batch_size=4))
    by_distance = report["heldout_rms_error_by_distance"]["x"]
    assert sum(band["frames"] for band in by_distance.values()) == report["heldout_frames"]


def _generate(root: Path, *extra: str) -> None:
    generate_dataset(root, "local/bb", 2, 3, H, W, *extra)


@pytest.mark.slow
def test_pretrained_trunk_is_the_backbone_act_starts_from(tmp_path: Path) -> None:
    from wrench_act.policies.wrench_act.configuration_wrench_act import WrenchACTConfig, make_wrench_act_features
    from wrench_act.policies.wrench_act.modeling_wrench_act import WrenchACTPolicy

    _generate(tmp_path / "ds", "--object-labels")
    weights = tmp_path / "bb" / "wrist.safetensors"
    proc = run_cli(
        "wrench-act-pretrain-backbone",
        "--repo-id=local/bb",
        f"--root={tmp_path / 'ds'}",
        f"--output={weights}",
        "--steps=3",
        "--batch-size=4",
        "--frame-stride=8",
    )
    assert proc.returncode == 0, proc.stdout[-3000:]
    report = json.loads(weights.with_suffix(".json").read_text())
    assert report["heldout_episodes"] == [1] and set(report["heldout_rms_error_mm"]) == {
        "hole_top_rel_tcp.x",
        "hole_top_rel_tcp.y",
        "hole_top_rel_tcp.z",
    }

    trunk = load_file(str(weights))
    assert not any(k.startswith("fc.") for k in trunk)
    inputs, outputs = make_wrench_act_features(H, W, ["wrist"])
    cfg = WrenchACTConfig(
        device="cpu",
        camera_names=["wrist"],
        pretrained_backbone_weights_path=str(weights),
        input_features=inputs,
        output_features=outputs,
        dim_model=64,
        n_heads=8,
        dim_feedforward=128,
    )
    backbone = WrenchACTPolicy(cfg).model.backbone.state_dict()
    for name, value in trunk.items():
        if name.endswith("num_batches_tracked"):
            continue
        torch.testing.assert_close(backbone[name], value, msg=name)
    # The BatchNorm statistics learnt in pretraining are ACT's frozen ones, not the identity of a fresh start.
    assert not torch.allclose(backbone["bn1.running_var"], torch.ones_like(backbone["bn1.running_var"]))


@pytest.mark.slow
def test_dataset_without_object_labels_is_refused_in_one_line(tmp_path: Path) -> None:
    _generate(tmp_path / "ds")
    proc = run_cli(
        "wrench-act-pretrain-backbone",
        "--repo-id=local/bb",
        f"--root={tmp_path / 'ds'}",
        f"--output={tmp_path / 'bb.safetensors'}",
        "--steps=1",
    )
    assert proc.returncode == 2, proc.stdout[-3000:]
    assert "Traceback" not in proc.stdout and "--object_labels" in proc.stdout.splitlines()[-1]
    assert not (tmp_path / "bb.safetensors").exists()
