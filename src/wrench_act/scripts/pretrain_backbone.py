"""`wrench-act-pretrain-backbone`: pretrain ACT's ResNet on a twin dataset to locate the task's objects.

Reads one camera's frames and the object positions of a local dataset recorded with `wrench-act-generate
--object-labels`, trains the ResNet to regress each object's position relative to the TCP, and writes the trunk
as a `.safetensors` file for `lerobot-train --policy.pretrained_backbone_weights_path=...`, with a JSON report
(held-out localisation error in mm) beside it. See `wrench_act.policies.wrench_act.backbone_pretraining`.
"""

import logging

from wrench_act.policies.wrench_act.backbone_pretraining import BackbonePretrainingConfig


def main(argv: list[str] | None = None) -> None:
    from wrench_act.features import CAMERA_NAMES
    from wrench_act.scripts.cli_args import (
        CliParser,
        InputError,
        dataset_dir,
        new_file,
        positive_float,
        positive_int,
        run,
    )

    d = BackbonePretrainingConfig()
    p = CliParser(prog="wrench-act-pretrain-backbone", description=__doc__.splitlines()[0])
    p.add_argument("--repo-id", required=True, help="the dataset's repo id")
    p.add_argument("--root", required=True, type=dataset_dir, help="a local dataset folder (never the hub)")
    p.add_argument("--output", required=True, type=new_file(".safetensors"), help="a new .safetensors file")
    p.add_argument("--camera", default=d.camera, choices=CAMERA_NAMES)
    p.add_argument("--steps", type=positive_int, default=d.steps)
    p.add_argument("--batch-size", type=positive_int, default=d.batch_size)
    p.add_argument("--frame-stride", type=positive_int, default=d.frame_stride)
    p.add_argument("--lr", type=positive_float, default=d.lr)
    p.add_argument("--seed", type=int, default=d.seed)
    p.add_argument(
        "--torch-threads", type=positive_int, default=d.torch_threads, help="part of the result (float sums)"
    )
    p.add_argument("--vision-backbone", default=d.vision_backbone, choices=("resnet18", "resnet34", "resnet50"))
    a = p.parse_args(argv)
    cfg = BackbonePretrainingConfig(
        camera=a.camera,
        frame_stride=a.frame_stride,
        steps=a.steps,
        batch_size=a.batch_size,
        lr=a.lr,
        seed=a.seed,
        vision_backbone=a.vision_backbone,
        torch_threads=a.torch_threads,
    )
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
