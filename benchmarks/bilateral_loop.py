"""A hand in the bilateral loop: does the pair settle, or limit-cycle, when a hand grips the leader's handle?

Against two `wrench-act-fake-ur` processes (the leader with `--person idle`, nobody else touching the handle), the
real drivers teleoperate at the recorder's 50 Hz. At t = 0.5 s `fake grip 0.01 0 0` puts a hand on the handle and
holds it still 1 cm further along +x, coupled through a grip spring-damper (1,000, 2,000 and 4,000 N/m, 10 N s/m):
a push of stiffness x 1 cm at first, which must die out as the pair follows the hand. Two force paths:
- `stream`: the leader's 500 Hz driver loop streams its wrench to the follower's (`leader_stream`);
- `recorder`: the wrench reaches the follower only through `get_action -> send_action` at 50 Hz.
Reported per path and stiffness, over `--runs` runs: the follower's x after the step (mm), its peak-to-peak
over the last second, the peak-to-peak of the action fx (N) over the last second, the largest follower speed
(m/s), and how many runs still oscillate.

    MUJOCO_GL=egl .venv/bin/python benchmarks/bilateral_loop.py [--seconds 4] \
        [--out results/bilateral_loop/fake_pair.json]
"""

import argparse
import sys
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_driver_loop import fake  # noqa: E402

from wrench_act.drivers.config_ur_rtde import LeaderSettings  # noqa: E402
from wrench_act.provenance import write_result  # noqa: E402

FOLLOWER, LEADER = "127.0.0.73", "127.0.0.74"
STREAM_PORT = 30064
PERIOD_S = 0.02
GRIP_AT_S = 0.5
GRIP_OFFSET_M = 0.01
GRIP_DAMPING_NS_M = 10.0
# Loosened dead-man limits: three 500 Hz processes share a 2-core VM (as in tests/test_ur_rtde_leader.py).
LOOSE = {"max_cycle_gap_s": 0.5, "controller_watchdog_hz": 2.0}


def dashboard(host: str, command: str) -> str:
    from wrench_act.scripts.fake_ur import send

    return send(host, command)


def grip_step(path: str, stiffness_n_m: float, seconds: float, calibration_dir: Path, servo: dict) -> dict:
    """Teleoperate at 50 Hz, grip the handle at `GRIP_AT_S` (`stiffness_n_m`, `GRIP_DAMPING_NS_M`); the
    follower's response on force path `path`, the leader's servoL at `servo` (lookahead s, gain)."""
    from wrench_act.drivers.config_ur_rtde import LeaderStreamSettings, UrRtdeSettings
    from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
    from wrench_act.teleop.ur5e_bilateral_leader import UR5eBilateralLeader, UR5eBilateralLeaderConfig

    stream = LeaderStreamSettings(host="127.0.0.1", port=STREAM_PORT)
    leader = LeaderSettings(sensor_stale_after_s=0.3, leader_stream=stream, **servo, **LOOSE)
    follower = UrRtdeSettings(
        max_stream_age_s=0.5,
        payload_mass_kg=1.05,
        payload_cog_m=(0.0, -0.0023, 0.0658),
        leader_stream=stream if path == "stream" else None,
        **LOOSE,
    )
    for host in (FOLLOWER, LEADER):
        dashboard(host, "fake clear_stops")
    dashboard(LEADER, "fake grip off")
    dashboard(FOLLOWER, "fake reset 0")
    teleop = UR5eBilateralLeader(
        UR5eBilateralLeaderConfig(
            backend="ur_rtde", leader_ip=LEADER, follower_ip=FOLLOWER, calibration_dir=calibration_dir, leader=leader
        )
    )
    teleop.connect()
    robot = UR5eFollower(
        UR5eFollowerConfig(
            backend="ur_rtde", robot_ip=FOLLOWER, ur_rtde=follower, bring_up_without_cameras=True, robotiq_port=None
        )
    )
    robot.connect()
    times, xs, fxs, speeds = [], [], [], []
    try:
        start = time.monotonic()
        gripped = False
        for k in range(round(seconds / PERIOD_S)):
            now = time.monotonic() - start
            if not gripped and now >= GRIP_AT_S:
                dashboard(LEADER, f"fake grip {GRIP_OFFSET_M} 0 0 {stiffness_n_m} {GRIP_DAMPING_NS_M}")
                gripped = True
            action = teleop.get_action()
            robot.send_action(action)
            state = robot.arm.read_state()
            times.append(now)
            xs.append(state.tcp_pose[0])
            fxs.append(action["wrench.fx"])
            speeds.append(float(np.linalg.norm(state.tcp_twist[:3])))
            time.sleep(max(0.0, start + (k + 1) * PERIOD_S - time.monotonic()))
    finally:
        dashboard(LEADER, "fake grip off")
        robot.disconnect()
        teleop.disconnect()
    t, x, fx = np.array(times), np.array(xs), np.array(fxs)
    before, last = t < GRIP_AT_S, t >= t[-1] - 1.0
    return {
        "path": path,
        "grip_stiffness_n_m": stiffness_n_m,
        "follower_moved_mm": float((x[last].mean() - x[before].mean()) * 1e3),
        "follower_x_peak_to_peak_last_s_mm": float(np.ptp(x[last]) * 1e3),
        "action_fx_peak_to_peak_last_s_n": float(np.ptp(fx[last])),
        "action_fx_max_n": float(fx.max()),
        "follower_speed_max_m_s": float(max(speeds)),
        "samples": {
            "t_s": t.round(3).tolist(),
            "x_mm": ((x - x[before].mean()) * 1e3).round(2).tolist(),
            "fx_n": fx.round(2).tolist(),
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--runs", type=int, default=3, help="runs of each case, the paths alternating")
    parser.add_argument("--stiffness", type=float, nargs="+", default=[1000.0, 2000.0, 4000.0], help="grip, N/m")
    parser.add_argument("--servo_lookahead_s", type=float, default=LeaderSettings.servo_lookahead_s)
    parser.add_argument("--servo_gain", type=float, default=LeaderSettings.servo_gain)
    parser.add_argument(
        "--servo_velocity_lead", action=argparse.BooleanOptionalAction, default=LeaderSettings.servo_velocity_lead
    )
    parser.add_argument("--out", type=Path, default=Path("results/bilateral_loop/fake_pair.json"))
    a = parser.parse_args()
    servo = {
        "servo_lookahead_s": a.servo_lookahead_s,
        "servo_gain": a.servo_gain,
        "servo_velocity_lead": a.servo_velocity_lead,
    }
    cases = [(path, k) for k in a.stiffness for _ in range(a.runs) for path in ("stream", "recorder")]
    with tempfile.TemporaryDirectory() as tmp, ExitStack() as stack:
        tmp = Path(tmp)
        stack.enter_context(fake(FOLLOWER, tmp / "follower.log", "--camera-height", "32", "--camera-width", "32"))
        stack.enter_context(
            fake(LEADER, tmp / "leader.log", "--role", "leader", "--follower_host", FOLLOWER, "--person", "idle")
        )
        runs = [grip_step(path, k, a.seconds, tmp / "calibration", servo) for path, k in cases]
    for run in runs:
        print({k: v for k, v in run.items() if k != "samples"})
    keys = (
        "follower_moved_mm",
        "follower_x_peak_to_peak_last_s_mm",
        "action_fx_peak_to_peak_last_s_n",
        "action_fx_max_n",
        "follower_speed_max_m_s",
    )
    summary = {}
    for path, k in dict.fromkeys(cases):
        mine = [r for r in runs if r["path"] == path and r["grip_stiffness_n_m"] == k]
        summary[f"{path}@{k:.0f}N_m"] = {
            **{key: float(np.median([r[key] for r in mine])) for key in keys},
            # A run oscillates when the follower still moves over 1 mm peak to peak a second before its end.
            "runs_oscillating": sum(r["follower_x_peak_to_peak_last_s_mm"] > 1.0 for r in mine),
            "runs": len(mine),
        }
    seen: set[tuple[str, float]] = set()
    for run in runs:  # the 50 Hz samples of each case's first run only, to plot; the others' metrics
        case = (run["path"], run["grip_stiffness_n_m"])
        if case in seen:
            del run["samples"]
        seen.add(case)
    write_result(
        a.out,
        {
            "grip": {"offset_m": GRIP_OFFSET_M, "damping_ns_m": GRIP_DAMPING_NS_M},
            "leader_servo": servo,
            "summary_medians": summary,
            "runs": runs,
        },
    )


if __name__ == "__main__":
    main()
