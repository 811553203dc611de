"""`wrench-act-pretrain-backbone`: pretrain ACT's ResNet on a twin dataset to locate the task's objects.

Reads one camera's frames and the object positions of a local dataset recorded with `wrench-act-generate
--object_labels`, trains the ResNet to regress each object's position relative to the TCP, and writes the trunk
as a `.safetensors` file for `lerobot-train --policy.pretrained_backbone_weights_path=...`, with a JSON report
(held-out localisation error in mm) beside it. See `wrench_act.policies.wrench_act.backbone_pretraining`.
"""

import logging
from dataclasses import dataclass
from pathlib import Path

from wrench_act.features import CAMERA_NAMES
from wrench_act.policies.wrench_act.backbone_pretraining import BackbonePretrainingConfig
from wrench_act.scripts.cli_args import (
    InputError,
    check_fields,
    dataset_dir,
    flag,
    new_file,
    non_negative,
    one_of,
    parse_config,
    positive,
    run,
)


@dataclass(kw_only=True)
class PretrainBackboneCommand(BackbonePretrainingConfig):
    """The flags of `wrench-act-pretrain-backbone`: the dataset, the output file, and the pretraining's own."""

    # The dataset's repo id.
    repo_id: str
    # A local dataset folder (never the hub).
    root: Path = flag(check=dataset_dir)
    # A new .safetensors file.
    output: Path = flag(check=new_file(".safetensors"))

    def check(self) -> None:
        check_fields(
            self,
            {
                "camera": one_of(CAMERA_NAMES),
                "frame_stride": positive,
                "holdout_fraction": non_negative,
                "steps": positive,
                "batch_size": positive,
                "lr": positive,
                "torch_threads": positive,
                "vision_backbone": one_of(("resnet18", "resnet34", "resnet50")),
            },
        )

    def pretraining(self) -> BackbonePretrainingConfig:
        names = BackbonePretrainingConfig.__dataclass_fields__
        return BackbonePretrainingConfig(**{name: getattr(self, name) for name in names})


def main(argv: list[str] | None = None) -> None:
    a = parse_config(PretrainBackboneCommand, argv, "wrench-act-pretrain-backbone")
    cfg = a.pretraining()
    logging.basicConfig(level=logging.INFO)
    # Importing LeRobot may already have given the root logger a handler at WARNING: show our progress anyway.
    logging.getLogger("wrench_act").setLevel(logging.INFO)

    def body() -> None:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        from wrench_act.policies.wrench_act.backbone_pretraining import (
            load_localisation_frames,
            pretrain_backbone,
            save_backbone,
        )

        dataset = LeRobotDataset(a.repo_id, root=a.root, video_backend="pyav")
        try:
            frames = load_localisation_frames(dataset, cfg.camera, cfg.frame_stride)
            state, report = pretrain_backbone(frames, cfg)
        except ValueError as exc:
            raise InputError(f"{a.root}: {exc}") from None
        save_backbone(state, report, a.output)
        errors = report.get("heldout_rms_error_mm", {})
        print(f"backbone: {a.output} (held-out RMS error, mm: {errors})")

    run("wrench-act-pretrain-backbone", body)


if __name__ == "__main__":
    main()
