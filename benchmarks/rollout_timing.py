"""Rollout loop timing per inference schedule: `wrench-act-rollout` on the twin (wall clock), three cameras recorded.

For each image size a `wrench_act` policy is trained for 2 steps on 2 scripted demonstrations (timing does not
depend on the weights): `--policy three_camera` is the smoke config's (ACT defaults, three cameras), `main_job` the
main job's (configs/train_wrench_act_cpu.json: small ACT, the wrist camera). Then `--runs` rollout episodes run
per schedule: sync at 50 Hz (one action per inference),
sync at 5 Hz (10 actions per inference, "chunked"), ACT temporal ensembling, and async. Reported per run: control
deadline misses (and how many of them the loop slept on time and was woken late or preempted), stale steps,
action age p50 / p99 and the re-inference rate.

    MUJOCO_GL=egl .venv/bin/python benchmarks/rollout_timing.py [--seconds 10] [--out results/rollout_timing/all.json]
        [--policy main_job] [--runs 3] [--size 96x128] [--schedule async] [-- more wrench-act-rollout arguments]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from wrench_act.provenance import write_result

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]
SIZES = ((96, 128), (240, 320))
SCHEDULES = {
    "sync_50hz": ["--inference.mode=sync", "--inference.inference_hz=50"],
    "chunked_10_per_inference": ["--inference.mode=sync", "--inference.inference_hz=5"],
    "ensemble": ["--inference.mode=ensemble"],
    "async": ["--inference.mode=async"],
}
ENV = {**os.environ, "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1", "HF_DATASETS_OFFLINE": "1"}


def run(cmd: list[str], log: Path) -> None:
    with log.open("w") as f:
        proc = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT, env=ENV, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"{cmd[0]} failed: {log.read_text()[-3000:]}")


TRAIN_CONFIGS = {"three_camera": "train_wrench_act_cpu_smoke.json", "main_job": "train_wrench_act_cpu.json"}


def policy_for(height: int, width: int, tmp: Path, policy: str) -> Path:
    data, train = tmp / f"data_{height}", tmp / f"train_{height}"
    run([str(BIN / "wrench-act-generate"), "--repo-id", "local/peg", "--root", str(data), "--num-episodes", "2",
         "--camera-height", str(height), "--camera-width", str(width)], tmp / f"generate_{height}.log")
    run([str(BIN / "lerobot-train"), f"--config_path={ROOT / 'configs' / TRAIN_CONFIGS[policy]}",
         "--dataset.repo_id=local/peg", f"--dataset.root={data}", "--steps=2", "--save_freq=2", "--batch_size=2",
         f"--output_dir={train}"], tmp / f"train_{height}.log")
    return train / "checkpoints" / "last" / "pretrained_model"


def rollout(policy: Path, height: int, width: int, schedule: list[str], seconds: float, tmp: Path) -> dict:
    timing = tmp / "timing.json"
    root = tmp / f"rollout_{height}_{len(list(tmp.iterdir()))}"
    run([str(BIN / "wrench-act-rollout"), "--robot.type=ur5e_follower", f"--robot.camera_height={height}",
         f"--robot.camera_width={width}", f"--policy.path={policy}", "--dataset.repo_id=local/rollout_bench",
         f"--dataset.root={root}", "--dataset.fps=50", "--dataset.num_episodes=1",
         f"--dataset.episode_time_s={seconds}", "--dataset.single_task=Insert the peg into the hole.",
         "--dataset.push_to_hub=false", f"--timing_log_path={timing}", *schedule], tmp / "rollout.log")
    return json.loads(timing.read_text())["episodes"][0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--size", action="append", choices=[f"{h}x{w}" for h, w in SIZES], help="only these sizes")
    parser.add_argument("--schedule", action="append", choices=list(SCHEDULES), help="only these schedules")
    parser.add_argument("--policy", choices=list(TRAIN_CONFIGS), default="three_camera")
    parser.add_argument("--runs", type=int, default=1, help="episodes per schedule (each a separate rollout)")
    parser.add_argument("extra", nargs="*", help="more wrench-act-rollout arguments for every run (after --)")
    a = parser.parse_args()
    results: dict = {
        "machine": f"{os.cpu_count()} CPUs",
        "episode_s": a.seconds,
        "policy": a.policy,
        "extra_arguments": a.extra,
    }
    with tempfile.TemporaryDirectory() as tmp_dir:
        tmp = Path(tmp_dir)
        for height, width in SIZES:
            if a.size and f"{height}x{width}" not in a.size:
                continue
            policy = policy_for(height, width, tmp, a.policy)
            for name, schedule in SCHEDULES.items():
                if a.schedule and name not in a.schedule:
                    continue
                args = [*schedule, *a.extra]
                runs = [rollout(policy, height, width, args, a.seconds, tmp) for _ in range(a.runs)]
                results[f"{height}x{width}_{name}"] = runs[0] if a.runs == 1 else runs
                print(name, height, width, json.dumps(results[f"{height}x{width}_{name}"]), flush=True)
    text = json.dumps(results, indent=2)
    print(text)
    if a.out is not None:
        write_result(a.out, results)


if __name__ == "__main__":
    main()
