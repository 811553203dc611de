"""Does `wrench-act-fake-ur` keep real time with the follower driver streaming to it? Controller seconds (its
cycle count x 2 ms) per wall-clock second, and the cycles it dropped, while the recorder's 50 Hz loop sends zero
wrenches through the ur_rtde driver. Cases: the driver paced by ur_rtde's busy-waiting `waitPeriod` or by a
plain sleep, each on a quiet machine and beside one CPU-bound process (a busy CI machine).

    MUJOCO_GL=egl .venv/bin/python benchmarks/fake_ur_clock.py [--seconds 10] \
        [--out results/fake_ur_clock/follower.json]
"""

import argparse
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_driver_loop import fake  # noqa: E402

from wrench_act.drivers.config_ur_rtde import UrRtdeSettings  # noqa: E402
from wrench_act.fake_ur.controller import FakeURSettings  # noqa: E402
from wrench_act.provenance import write_result  # noqa: E402
from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig  # noqa: E402

HOST = "127.0.0.73"
PEG_PAYLOAD = {"payload_mass_kg": 1.05, "payload_cog_m": (0.0, -0.0023, 0.0658)}


def fake_status() -> dict[str, str]:
    with socket.create_connection((HOST, 29999), timeout=2.0) as sock:
        stream = sock.makefile("rw", newline="\n")
        stream.readline()
        stream.write("fake status\n")
        stream.flush()
        words = stream.readline().split()[1:]
    return dict(zip(words[::2], words[1::2], strict=False))


def run_case(seconds: float, busy_wait: bool, burner: bool) -> dict:
    settings = UrRtdeSettings(busy_wait_pacing=busy_wait, max_cycle_gap_s=0.5, max_stream_age_s=0.5, **PEG_PAYLOAD)
    robot = UR5eFollower(
        UR5eFollowerConfig(
            backend="ur_rtde", robot_ip=HOST, cameras={}, ur_rtde=settings, bring_up_without_cameras=True
        )
    )
    spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if burner else None
    robot.connect()
    try:
        zero = dict.fromkeys(robot.action_features, 0.0)
        before, start_s = fake_status(), time.monotonic()
        for _ in range(round(seconds / 0.02)):
            robot.send_action(zero)
            robot.get_observation()
            time.sleep(0.02)
        after, wall_s = fake_status(), time.monotonic() - start_s
    finally:
        robot.disconnect()
        if spinner is not None:
            spinner.kill()
    controller_s = (int(after["cycles"]) - int(before["cycles"])) * FakeURSettings().cycle_s
    return {
        "driver_pacing": "busy_wait" if busy_wait else "sleep",
        "cpu_bound_process_beside": burner,
        "wall_s": round(wall_s, 3),
        "controller_s": round(controller_s, 3),
        "controller_s_per_wall_s": round(controller_s / wall_s, 4),
        "dropped_cycles": int(after["overrun_cycles"]) - int(before["overrun_cycles"]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--out", type=Path, default=Path("results/fake_ur_clock/follower.json"))
    args = parser.parse_args()
    cases = []
    with tempfile.TemporaryDirectory() as tmp:
        with fake(HOST, Path(tmp) / "fake.log", "--camera_height", "32", "--camera_width", "32"):
            for busy_wait in (True, False):
                for burner in (False, True):
                    cases.append(run_case(args.seconds, busy_wait, burner))
                    print(cases[-1], flush=True)
    write_result(args.out, {"seconds_per_case": args.seconds, "cases": cases})


if __name__ == "__main__":
    main()
