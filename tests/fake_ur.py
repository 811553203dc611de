"""Run `wrench-act-fake-ur` for a test: a real process serving the real ur_rtde wheel on a loopback address."""

import ctypes
import os
import signal
import socket
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from tests.cli import BIN, serve

# The fake follower's payload on its default task, the peg (gripper and held peg, from the twin's model), entered
# as a lab enters its own: `backend=ur_rtde` requires it.
PEG_PAYLOAD = {"payload_mass_kg": 1.05, "payload_cog_m": (0.0, -0.0023, 0.0658)}
# The follower driver's settings here: that payload, and a plain sleep between 500 Hz cycles. ur_rtde's waitPeriod
# spins a whole core, and on a 2-core machine that also runs the fakes (each about 0.7 core) the spin starves them.
TEST_DRIVER = {"busy_wait_pacing": False, **PEG_PAYLOAD}
# A test whose timing spans several processes (two fakes, a fake and a policy, a driver process's exit) shares 2
# cores with them: a stall of a few hundred ms (a Net F/T sample 0.5 s late, seen on CI machines) faults a run whose
# path is right. Such a test gets two more tries; a wrong path fails all three.
REAL_TIME_ON_SHARED_CORES = pytest.mark.flaky(reruns=2)
READY_TIMEOUT_S = 60.0  # the fake imports MuJoCo and builds its scene first
DASHBOARD_PORT = 29999


def _die_with_parent() -> None:
    """In the child: SIGTERM when the test process dies, even if pytest is killed before its teardown runs."""
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


@contextmanager
def fake_ur(host: str, log_path: Path, *args: str) -> Iterator[subprocess.Popen]:
    """Serve a fake UR controller on `host` until the block ends, logging to `log_path`; its whole process group
    is stopped then. A file, not a pipe: nobody reads a pipe during the test, and a full one would block the fake."""
    env = {**os.environ, "MUJOCO_GL": "egl"}
    command = [BIN / "wrench-act-fake-ur", "--host", host, "--camera-height", "32", "--camera-width", "32", *args]
    with (
        log_path.open("w") as log,
        serve(command, stdout=log, stderr=subprocess.STDOUT, env=env, preexec_fn=_die_with_parent) as proc,
    ):
        deadline = time.monotonic() + READY_TIMEOUT_S
        while " ready " not in log_path.read_text():
            if proc.poll() is not None:
                raise RuntimeError(f"wrench-act-fake-ur exited with {proc.returncode}: {log_path.read_text()[-2000:]}")
            if time.monotonic() > deadline:
                raise TimeoutError(f"wrench-act-fake-ur on {host} not ready after {READY_TIMEOUT_S} s")
            time.sleep(0.1)
        yield proc


def follower_on_a_fresh_scene(make_follower, host: str, driver, **fields):
    """A `UR5eFollower` on the real-arm path (`driver`: its `UrRtdeSettings`), connected to the fake at `host` with
    its stops cleared and scene 0 set up, the fake's cameras at 32 x 32; `fields` go to the robot's config."""
    from wrench_act.cameras import fake_ur_cameras

    assert dashboard(host, "fake clear_stops").startswith("fake:")
    assert dashboard(host, "fake reset 0").startswith("fake: scene reset")
    return make_follower(
        backend="ur_rtde", robot_ip=host, ur_rtde=driver, camera_configs=fake_ur_cameras(host, 32, 32), **fields
    )


def dashboard(host: str, command: str, timeout_s: float = 2.5) -> str:
    """Send one dashboard command to the controller on `host`; its one-line reply."""
    with socket.create_connection((host, DASHBOARD_PORT), timeout=timeout_s) as sock:
        stream = sock.makefile("rw", newline="\n")
        stream.readline()  # banner
        stream.write(command + "\n")
        stream.flush()
        return stream.readline().strip()


@contextmanager
def rtde_session(host: str, script: str) -> Iterator[str]:
    """Run `script` (Python, with `receive` and `control`: ur_rtde interfaces to `host`) in a child process and
    hold its control script until the block ends; yields what the script printed. ur_rtde's own threads have
    crashed the process that hosts them after a disconnect (docs/real_pair.md), so never in the test process."""
    code = (
        "import sys, rtde_control, rtde_receive\n"
        f"receive = rtde_receive.RTDEReceiveInterface({host!r})\n"
        f"control = rtde_control.RTDEControlInterface({host!r})\n"
        f"{script}\n"
        "print('done', flush=True)\n"
        "sys.stdin.read()\n"
        "control.stopScript()\n"
    )
    proc = subprocess.Popen([str(BIN / "python"), "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        lines = []
        for line in proc.stdout:
            if line.strip() == "done":
                break
            lines.append(line)
        else:
            raise RuntimeError(f"the ur_rtde session on {host} ended early: {''.join(lines)}")
        yield "".join(lines)
    finally:
        proc.stdin.close()
        proc.wait(timeout=20)
