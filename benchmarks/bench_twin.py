"""Twin speed: real-time factor without rendering and with three cameras, and whether lerobot-record holds 50 Hz.

Run: `.venv/bin/python benchmarks/bench_twin.py` (about 3 minutes; `--record-only` skips the real-time factors).
Prints medians over repeats and the machine.
"""

import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig  # noqa: E402
from wrench_act.teleop.ur5e_bilateral_leader import UR5eBilateralLeader, UR5eBilateralLeaderConfig  # noqa: E402

BIN = Path(sys.executable).parent


def real_time_factor(cameras: bool, height: int, width: int, sim_seconds: float = 4.0, repeats: int = 5) -> float:
    """Median simulated/wall time of the bilateral loop (scripted operator, follower twin, observation)."""
    factors = []
    for rep in range(repeats):
        twin_id = f"bench-{rep}-{cameras}"
        robot = UR5eFollower(UR5eFollowerConfig(seed=rep, camera_height=height, camera_width=width, twin_id=twin_id))
        teleop = UR5eBilateralLeader(UR5eBilateralLeaderConfig(seed=rep, twin_id=twin_id))
        teleop.connect()
        robot.connect()
        if not cameras:
            robot.cameras = {}
        robot.get_observation()  # warm-up: first render creates the GL context
        steps = round(sim_seconds * 50)
        t0 = time.perf_counter()
        for _ in range(steps):
            robot.get_observation()
            robot.send_action(teleop.get_action())
        factors.append(steps * 0.02 / (time.perf_counter() - t0))
        robot.disconnect()
        teleop.disconnect()
    return statistics.median(factors)


def record_rate(height: int, width: int, background: bool, episodes: int = 2, episode_s: int = 5) -> dict:
    """Run stock lerobot-record at 50 Hz and compare recorded frames with the wall-clock target; `background`:
    the twin's cameras render off the loop (`--robot.twin_physics.render_in_background`)."""
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "ds"
        env = {**os.environ, "HF_HUB_OFFLINE": "1"}
        cmd = [
            str(BIN / "lerobot-record"),
            "--robot.type=ur5e_follower",
            f"--robot.camera_height={height}",
            f"--robot.camera_width={width}",
            f"--robot.twin_physics.render_in_background={str(background).lower()}",
            "--teleop.type=ur5e_bilateral_leader",
            "--dataset.repo_id=local/bench_record",
            f"--dataset.root={root}",
            "--dataset.fps=50",
            f"--dataset.num_episodes={episodes}",
            f"--dataset.episode_time_s={episode_s}",
            "--dataset.reset_time_s=0",
            "--dataset.single_task=Insert the peg into the hole.",
            "--dataset.push_to_hub=false",
            "--dataset.no_stamp=true",
            "--play_sounds=false",
        ]
        proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if proc.returncode != 0:
            raise RuntimeError(proc.stdout[-2000:])
        info = json.loads((root / "meta" / "info.json").read_text())
        slow_warnings = proc.stdout.count("Record loop is running slower")
    target = episodes * episode_s * 50
    return {
        "frames": info["total_frames"],
        "target": target,
        "ratio": info["total_frames"] / target,
        "slow_loop_warnings": slow_warnings,
    }


def main() -> None:
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"python {platform.python_version()}"
    )
    if "--record-only" not in sys.argv[1:]:
        no_render = real_time_factor(cameras=False, height=240, width=320)
        print(f"real-time factor, no rendering:              {no_render:6.1f}x  (target >= 20x)")
        default_cams = real_time_factor(cameras=True, height=240, width=320)
        print(f"real-time factor, 3 cameras 240x320:         {default_cams:6.1f}x  (target >= 1x)")
        small_cams = real_time_factor(cameras=True, height=96, width=128)
        print(f"real-time factor, 3 cameras 96x128:          {small_cams:6.1f}x")
    for h, w in ((240, 320), (96, 128)):
        for background in (False, True):
            r = record_rate(h, w, background)
            where = "cameras off the loop" if background else "cameras in the loop "
            print(
                f"lerobot-record 50 Hz, 3 cameras {h}x{w}, {where}: {r['frames']}/{r['target']} frames "
                f"({100 * r['ratio']:.1f} % of the 50 Hz target), {r['slow_loop_warnings']} slow-loop warnings"
            )


if __name__ == "__main__":
    main()
