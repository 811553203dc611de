"""Run the real, installed LeRobot CLIs in a subprocess, offline and headless; serve helper processes."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

BIN = Path(sys.executable).parent


def run_cli(name: str, *args: str, timeout_s: float = 600.0, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run `BIN/name args...`; returns the completed process with stdout and stderr merged into `.stdout`."""
    env = {**os.environ, "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1", "HF_DATASETS_OFFLINE": "1"}
    return subprocess.run(
        [str(BIN / name), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=timeout_s,
        env=env,
        cwd=cwd,
    )


def train_briefly(repo_id: str, root: Path, output_dir: Path, *args: str) -> Path:
    """Two steps of stock `lerobot-train` on a local dataset, saved once; the checkpoint's `pretrained_model`."""
    proc = run_cli(
        "lerobot-train",
        *args,
        f"--dataset.repo_id={repo_id}",
        f"--dataset.root={root}",
        "--steps=2",
        "--batch_size=2",
        "--num_workers=0",
        "--save_freq=2",
        f"--output_dir={output_dir}",
    )
    assert proc.returncode == 0, proc.stdout[-3000:]
    return output_dir / "checkpoints" / "last" / "pretrained_model"


def generate_dataset(
    root: Path, repo_id: str, num_episodes: int, seed: int, height: int, width: int, *extra: str
) -> dict:
    """Record scripted peg demonstrations with `wrench-act-generate` into `root`; the dataset's features."""
    proc = run_cli(
        "wrench-act-generate",
        f"--repo-id={repo_id}",
        f"--root={root}",
        f"--num-episodes={num_episodes}",
        f"--seed={seed}",
        f"--camera-height={height}",
        f"--camera-width={width}",
        *extra,
    )
    assert proc.returncode == 0, proc.stdout[-3000:]
    return json.loads((root / "meta" / "info.json").read_text())["features"]


def interrupt_after(name: str, args: Sequence[str], log: Path, marker: str, delay_s: float = 1.0) -> int:
    """Run `BIN/name args...` with its output in `log`; send it SIGINT (Ctrl-C) `delay_s` after `marker` first
    appears there; its exit status."""
    env = {**os.environ, "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1", "HF_DATASETS_OFFLINE": "1"}
    with log.open("w") as out:
        proc = subprocess.Popen(
            [str(BIN / name), *args], stdout=out, stderr=subprocess.STDOUT, env=env, preexec_fn=default_sigint
        )
        try:
            deadline = time.monotonic() + 240
            while marker not in log.read_text():
                assert proc.poll() is None and time.monotonic() < deadline, log.read_text()[-3000:]
                time.sleep(0.1)
            time.sleep(delay_s)
            proc.send_signal(signal.SIGINT)
            return proc.wait(timeout=120)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def default_sigint() -> None:
    """In a child before exec: SIGINT back to its default, so that Python raises KeyboardInterrupt on Ctrl-C. A
    shell running a command in the background (as CI may run this suite) starts it with SIGINT ignored, and an
    ignored disposition is inherited through fork and exec."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@contextmanager
def serve(args: Sequence[str | Path], stop_timeout_s: float = 10.0, **popen_kwargs) -> Iterator[subprocess.Popen]:
    """Start a server `args` in its own session (process group); yield its `Popen`; then stop the whole group.

    Console scripts such as `rerun` are wrappers that start the real server as a child: stopping only the wrapper
    would leave that child running, so the group is stopped with `stop_process_group`, whatever the body raised.
    """
    proc = subprocess.Popen([str(a) for a in args], start_new_session=True, **popen_kwargs)
    try:
        yield proc
    finally:
        stop_process_group(proc, stop_timeout_s)


def stop_process_group(proc: subprocess.Popen, timeout_s: float = 10.0) -> None:
    """SIGTERM the process group led by `proc` (started with `start_new_session=True`), SIGKILL it after `timeout_s`.

    Waits for `proc` and for every other member of its group (a wrapper's child may still be flushing a file).
    """
    pgid = proc.pid  # a session leader's process group id is its pid
    _signal_group(pgid, signal.SIGTERM)
    deadline = time.monotonic() + timeout_s
    while (proc.poll() is None or _signal_group(pgid, 0)) and time.monotonic() < deadline:
        time.sleep(0.05)
    if _signal_group(pgid, signal.SIGKILL):
        print(f"stop_process_group: killed group {pgid} ({proc.args!r}) after {timeout_s} s", file=sys.stderr)
    proc.wait(timeout=timeout_s)


def _signal_group(pgid: int, sig: int) -> bool:
    """Send `sig` to the group `pgid`; False when the group has no members left (0 only tests for them)."""
    try:
        os.killpg(pgid, sig)
    except ProcessLookupError:
        return False
    return True


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port nothing listens on at `host` now (a loopback address)."""
    with socket.socket() as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def wait_until(predicate: Callable[[], bool], timeout_s: float, what: str, interval_s: float = 0.02) -> None:
    """Return as soon as `predicate()` holds; fail naming `what` if it does not within `timeout_s`."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(interval_s)


def port_accepts(host: str, port: int) -> bool:
    """Whether a TCP server listens on (host, port) now."""
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex((host, port)) == 0
