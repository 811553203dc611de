"""Pipeline speed: demonstration generator vs real time (both styles), lerobot-eval throughput, and the per-step
cost of wrench_act inference at 50 Hz.

Run: `.venv/bin/python benchmarks/bench_pipeline.py --checkpoint outputs/demo/train/checkpoints/last/pretrained_model`
(the main job's checkpoint; without one only the generator is measured). Medians where repeated.
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BIN = Path(sys.executable).parent


def generator_speed(style: str, episodes: int, height: int, width: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "ds"
        t0 = time.perf_counter()
        subprocess.run(
            [
                str(BIN / "wrench-act-generate"),
                "--repo-id=local/bench",
                f"--root={root}",
                f"--style={style}",
                f"--num-episodes={episodes}",
                f"--camera-height={height}",
                f"--camera-width={width}",
            ],
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        wall = time.perf_counter() - t0
        state = json.loads((root / "meta" / "wrench_act_generation.json").read_text())
    sim_s = sum(a["frames"] for a in state["attempts"]) / 50.0
    return {
        "episodes": episodes,
        "sim_s": sim_s,
        "wall_s": wall,
        "real_time_x": sim_s / wall,
        "s_per_100_episodes": 100 * wall / episodes,
    }


def eval_throughput(checkpoint: Path, episodes: int, n_action_steps: int, height: int, width: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "episodes.jsonl"
        t0 = time.perf_counter()
        subprocess.run(
            [
                str(BIN / "lerobot-eval"),
                f"--policy.path={checkpoint}",
                "--policy.device=cpu",
                f"--policy.n_action_steps={n_action_steps}",
                "--env.type=wrench_act_sim",
                f"--env.camera_height={height}",
                f"--env.camera_width={width}",
                f"--env.episode_log={log}",
                f"--eval.n_episodes={episodes}",
                "--eval.batch_size=1",
                f"--output_dir={Path(tmp) / 'eval'}",
            ],
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env={**os.environ, "HF_HUB_OFFLINE": "1"},
        )
        wall = time.perf_counter() - t0
        records = [json.loads(line) for line in log.read_text().splitlines()]
    steps = sum(r["steps"] for r in records)
    return {
        "episodes": episodes,
        "wall_s": wall,
        "episodes_per_min": 60 * episodes / wall,
        "steps": steps,
        "ms_per_control_step": 1000 * wall / steps,
        "successes": sum(r["success"] for r in records),
    }


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--checkpoint", type=Path, default=None)
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--eval-episodes", type=int, default=5)
    p.add_argument("--n-action-steps", type=int, default=10)
    a = p.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores")
    for style in ("bilateral", "vr"):
        g = generator_speed(style, a.episodes, 96, 128)
        print(
            f"generator {style:9s} 3 cameras 96x128: {g['real_time_x']:.2f}x real time, "
            f"{g['s_per_100_episodes'] / 60:.1f} min per 100 episodes ({g['sim_s']:.0f} s simulated)"
        )
    if a.checkpoint is not None:
        e = eval_throughput(a.checkpoint, a.eval_episodes, a.n_action_steps, 96, 128)
        print(
            f"lerobot-eval, {a.n_action_steps} actions per inference: {e['episodes_per_min']:.2f} episodes/min, "
            f"{e['ms_per_control_step']:.0f} ms per 20 ms control step (incl. start-up), "
            f"{e['successes']}/{e['episodes']} successes"
        )


if __name__ == "__main__":
    main()
