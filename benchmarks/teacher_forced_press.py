"""Does a trained wrench policy predict its demonstrations' press? Teacher-forced, on the training data.

For each checkpoint, the policy sees recorded observations of demonstration episodes (the frames it was trained
on) and predicts a chunk; its first action is set against the recorded action, on every frame and on the press
frames alone (the recorded `wrench.fz` below `--press_below_n`, N, base frame: a push down). A policy that does
not predict the push on the very frames it learnt from is underfitting that short event, whatever it does in a
rollout.

    python benchmarks/teacher_forced_press.py --dataset /work/runs/fuse/dataset --episodes 0 50 100 150 \
      --checkpoints /work/runs/fuse/train/checkpoints/001600/pretrained_model ... \
      --json results/teacher_forced_press/fuse_clipping.json
"""

import argparse
from pathlib import Path

import numpy as np
import torch

FZ, GRIPPER = 2, 6  # indices of wrench.fz and gripper.pos in the 7-D wrench action


def predicted_first_actions(checkpoint: Path, dataset, frames: list[int]) -> np.ndarray:
    """The policy's first predicted action (unnormalised, (len(frames), 7)) for each recorded frame."""
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors

    import wrench_act.plugin  # noqa: F401  (registers the wrench_act policy type)

    cfg = PreTrainedConfig.from_pretrained(checkpoint)
    cfg.pretrained_path = checkpoint
    policy = get_policy_class(cfg.type).from_pretrained(checkpoint, config=cfg).eval()
    pre, post = make_pre_post_processors(policy_cfg=cfg, pretrained_path=checkpoint)
    inputs = ["observation.state", *(f"observation.images.{c}" for c in cfg.camera_names)]
    actions = []
    for index in frames:
        item = dataset[index]
        batch = {key: item[key].unsqueeze(0) for key in inputs} | {"task": [item["task"]]}
        with torch.inference_mode():
            actions.append(post(policy.predict_action_chunk(pre(batch)))[0, 0].numpy())
    return np.stack(actions)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--dataset", type=Path, required=True, help="the demonstrations the checkpoints trained on")
    p.add_argument("--episodes", type=int, nargs="+", required=True)
    p.add_argument("--checkpoints", type=Path, nargs="+", required=True)
    p.add_argument("--press_below_n", type=float, default=-20.0)
    p.add_argument("--frame_stride", type=int, default=4, help="every k-th frame, besides every press frame")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args()
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset("local/teacher_forced", root=args.dataset, video_backend="pyav")
    actions = np.stack(dataset.hf_dataset.with_format("numpy")["action"]).astype(float)
    frames, press = [], []
    for ep in args.episodes:
        lo = int(dataset.meta.episodes[ep]["dataset_from_index"])
        hi = int(dataset.meta.episodes[ep]["dataset_to_index"])
        is_press = actions[lo:hi, FZ] < args.press_below_n
        chosen = [i for i in range(lo, hi) if (i - lo) % args.frame_stride == 0 or is_press[i - lo]]
        frames += chosen
        press += [bool(is_press[i - lo]) for i in chosen]
    press = np.asarray(press)
    recorded = actions[frames]
    rows = []
    print(f"{len(frames)} frames of {len(args.episodes)} episodes, {int(press.sum())} press frames")
    print(f"{'checkpoint':60s} {'fz rms all':>10s} {'press: rec fz':>13s} {'pred fz':>8s} {'pred grip':>9s}")
    for checkpoint in args.checkpoints:
        predicted = predicted_first_actions(checkpoint, dataset, frames)
        row = {
            "checkpoint": str(checkpoint),
            "frames": len(frames),
            "press_frames": int(press.sum()),
            "fz_rms_error_all_n": round(float(np.sqrt(np.mean((predicted[:, FZ] - recorded[:, FZ]) ** 2))), 2),
            "press_recorded_fz_median_n": round(float(np.median(recorded[press, FZ])), 2),
            "press_predicted_fz_median_n": round(float(np.median(predicted[press, FZ])), 2),
            "press_predicted_gripper_median": round(float(np.median(predicted[press, GRIPPER])), 2),
        }
        rows.append(row)
        print(
            f"{str(checkpoint)[-60:]:60s} {row['fz_rms_error_all_n']:10.2f} {row['press_recorded_fz_median_n']:13.1f} "
            f"{row['press_predicted_fz_median_n']:8.1f} {row['press_predicted_gripper_median']:9.2f}"
        )
    if args.json is not None:
        from wrench_act.provenance import write_result

        write_result(args.json, {"dataset": str(args.dataset), "episodes": args.episodes, "checkpoints": rows})


if __name__ == "__main__":
    main()
