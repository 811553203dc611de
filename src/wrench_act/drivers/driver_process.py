"""An arm driver in its own process: same calls, same errors, and a crash there is not a crash of the recording.

ur_rtde 1.6.5's control interface has crashed with a segfault in its own receive thread (`RTDE::isDataAvailable`)
after a lost link. In-process, that takes `lerobot-record` down with the episode it was writing. Here the driver
(its 500 Hz loop, ur_rtde, the Net F/T reader, the Robotiq client) lives in a child process that this one talks to
over a pipe:
- the child dies (a segfault, a kill): the next call raises `ArmConnectionLostError` naming how it died; the
  controller's watchdog ends force mode, as for any host that goes silent;
- this process dies or closes the pipe: the child runs the arm's stop sequence (`disconnect`) and exits;
- this process stalls (the GIL held by cameras, image writers, the policy): the driver loop does not; the held
  target goes stale and the command loop's watchdog releases it to zero wrench plus damping;
- Ctrl-C reaches the whole process group: the child ignores SIGINT, the host's `disconnect` stops the arm.

Messages travel as pickled bytes (`_send`, `_receive`), never through `Connection.send`: that one pickles into a
view of a BytesIO, which a failed send leaves in the traceback of the lost-link error, and CPython 3.12.1's garbage
collector segfaults when it frees such a view in a cycle (python/cpython#111049).
"""

import logging
import os
import pickle
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from multiprocessing.connection import Connection, Pipe
from typing import Any

import numpy as np

from wrench_act.arm.interface import ArmState, HandleCalibration, PayloadCheck
from wrench_act.drivers.config_ur_rtde import DriverProcessSettings
from wrench_act.errors import ArmConnectionLostError, ArmNotConnectedError, SafetyFaultError, WrenchActError

logger = logging.getLogger(__name__)

_LOG_LEVEL_ENV = "WRENCH_ACT_DRIVER_LOG_LEVEL"
# The sequence number of the message a driver process sends, unasked, as it exits after a lost link.
LAST_WORDS = 0
# The calls a driver process answers: the `FollowerArm` and `LeaderArm` roles.
CALLS = frozenset(
    {
        "connect",
        "connect_checking_payload",
        "read_state",
        "read_follower_state",
        "command_wrench",
        "command_pose",
        "clear_target",
        "rezero_force_sensor",
        "servo_to_pose",
        "identify_handle",
        "start_mirroring",
        "stop",
        "disconnect",
    }
)


def _send(conn: Connection, message: Any) -> None:
    conn.send_bytes(pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL))


def _receive(conn: Connection) -> Any:
    return pickle.loads(conn.recv_bytes())


class DriverProcess:
    """An arm whose driver runs in a child process, built there by `factory(**kwargs)`; the two subclasses below
    expose one role each.

    `factory` and `kwargs` must pickle (a module-level function and config dataclasses). The settings bound an
    ordinary call's reply, connect, and stop/disconnect (which wait on the controller). `on_unexpected_exit` runs
    (from a watcher thread) as soon as the process ends other than through `disconnect`: the place to stop the
    controller's program by another route.
    """

    def __init__(
        self,
        name: str,
        factory: Callable[..., Any],
        kwargs: dict[str, Any],
        settings: DriverProcessSettings,
        on_unexpected_exit: Callable[[], None] | None = None,
    ) -> None:
        self.name = name
        self._recipe = pickle.dumps((factory, kwargs))
        self.reply_timeout_s = settings.reply_timeout_s
        self.connect_timeout_s = settings.connect_timeout_s
        self.stop_timeout_s = settings.exit_timeout_s
        self.motion_timeout_s = settings.motion_timeout_s
        self._proc: subprocess.Popen | None = None
        self._conn: Connection | None = None
        self._lock = threading.Lock()
        self._seq = 0
        self._connected = False
        self._dead: WrenchActError | None = None  # latched: the process died or was killed
        self._last_error: BaseException | None = None
        self._on_unexpected_exit = on_unexpected_exit
        self._closing = False  # set before a requested exit, so the watcher knows it was asked for

    @property
    def pid(self) -> int | None:
        """The driver process's id (None before connect)."""
        return self._proc.pid if self._proc is not None else None

    @property
    def is_connected(self) -> bool:
        return self._connected and self._dead is None

    # ------------------------------------------------------------------------------------------ lifecycle
    def connect(self) -> None:
        self._open("connect", self.connect_timeout_s)

    def _open(self, method: str, timeout_s: float) -> Any:
        """Start the driver process and call its `method` (a way to connect); on any failure the process ends."""
        if self._proc is not None:
            raise WrenchActError(f"{self.name}: already connected")
        self._start()
        try:
            reply = self._call(method, timeout_s=timeout_s)
        except BaseException:
            self._closing = True
            self._reap(quit_first=True)
            raise
        self._connected = True
        return reply

    def disconnect(self) -> None:
        """The arm's stop sequence in the driver process, then the process ends (killed if it does not)."""
        if self._proc is None:
            return
        self._closing = True
        try:
            if self._dead is None:
                self._call("disconnect", timeout_s=self.stop_timeout_s)
        except WrenchActError:
            pass  # it died on the way out, or was killed for not finishing: the dashboard stop ends force mode
        finally:
            self._reap(quit_first=False)

    def _start(self) -> None:
        host_end, child_end = Pipe(duplex=True)
        env = {
            **os.environ,
            _LOG_LEVEL_ENV: str(logging.getLogger().getEffectiveLevel()),
            # This process's import path, so the child runs the same copy of the package (checkout or wheel).
            "PYTHONPATH": os.pathsep.join(p for p in sys.path if p),
        }
        fd = child_end.fileno()
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "wrench_act.drivers.driver_process", str(fd)], pass_fds=(fd,), env=env
        )
        child_end.close()
        self._conn = host_end
        self._conn.send_bytes(self._recipe)
        self._dead, self._last_error, self._connected, self._closing = None, None, False, False
        threading.Thread(target=self._watch, args=(self._proc,), name=f"{self.name} watcher", daemon=True).start()

    def _watch(self, proc: subprocess.Popen) -> None:
        rc = proc.wait()
        if self._closing:
            return
        logger.error("%s: the driver process ended unasked (status %s)", self.name, rc)
        if self._on_unexpected_exit is not None:
            self._on_unexpected_exit()

    def _reap(self, quit_first: bool) -> None:
        proc, conn = self._proc, self._conn
        self._proc, self._conn, self._connected = None, None, False
        if conn is not None:
            if quit_first:
                try:
                    _send(conn, None)
                except OSError:
                    pass
            conn.close()  # the child reads EOF: it stops the arm and exits
        if proc is None:
            return
        try:
            proc.wait(timeout=self.stop_timeout_s)
        except subprocess.TimeoutExpired:
            logger.error("%s: the driver process did not exit in %.1f s; killing it", self.name, self.stop_timeout_s)
            self._closing = False  # its stop sequence did not finish: the watcher stops the program another way
            proc.kill()
            proc.wait()

    # -------------------------------------------------------------------------------------------- calls
    def _call(self, method: str, *args: Any, timeout_s: float | None = None) -> Any:
        with self._lock:
            if self._dead is not None:
                raise self._dead
            if self._conn is None:
                raise ArmNotConnectedError(f"{self.name} is not connected; call connect() first")
            self._seq += 1
            seq = self._seq
            try:
                _send(self._conn, (seq, method, args))
            except OSError:
                self._died()
            deadline = time.monotonic() + (self.reply_timeout_s if timeout_s is None else timeout_s)
            while True:
                remaining_s = deadline - time.monotonic()
                if remaining_s <= 0.0 or not self._conn.poll(remaining_s):
                    self._stalled(method, self.reply_timeout_s if timeout_s is None else timeout_s)
                try:
                    reply_seq, ok, value = _receive(self._conn)
                except (EOFError, OSError):
                    self._died()
                if reply_seq == LAST_WORDS:
                    self._last_error = value
                elif reply_seq == seq:
                    break  # earlier sequence numbers: late answers to calls that timed out
        if not ok:
            self._last_error = value
            raise value
        return value

    def _stalled(self, method: str, timeout_s: float) -> None:
        """The driver broke its dead-man promise (stuck in a ur_rtde call, or starved): it is killed, which ends
        ur_rtde's reconnecting for good, and the watcher stops the controller's program from the dashboard."""
        self._dead = SafetyFaultError(
            f"{self.name}: the driver process did not answer {method} within {timeout_s * 1e3:.0f} ms; killed it, "
            "and the controller's program is stopped"
        )
        logger.error("%s", self._dead)
        assert self._proc is not None
        self._closing = False  # even inside disconnect: its stop sequence did not finish
        self._proc.kill()
        raise self._dead

    def _died(self) -> None:
        """The child is gone: latch a lost-link error that says how it ended, and raise it."""
        assert self._proc is not None
        try:
            rc = self._proc.wait(timeout=1.0)
        except subprocess.TimeoutExpired:
            rc = None
        if rc is None:
            how = "closed its pipe"
        elif rc < 0:
            how = f"was killed by {signal.Signals(-rc).name}"
        else:
            how = f"exited with status {rc}"
        if rc == 0 and isinstance(self._last_error, ArmConnectionLostError):
            self._dead = self._last_error  # the driver's own lost-link fault, sent as it exited
        else:
            after = f" after: {self._last_error}" if self._last_error is not None else ""
            self._dead = ArmConnectionLostError(
                f"{self.name}: the driver process {how}{after}; the controller's watchdog stops force mode"
            )
        logger.error("%s", self._dead)
        raise self._dead

    def read_state(self) -> ArmState:
        return self._call("read_state")

    def stop(self) -> None:
        if self._proc is not None and self._dead is None:
            self._call("stop", timeout_s=self.stop_timeout_s)


class FollowerDriverProcess(DriverProcess):
    """A `FollowerArm` whose driver runs in a child process."""

    def command_wrench(self, wrench: np.ndarray, gripper_pos: float) -> np.ndarray:
        return self._call("command_wrench", np.asarray(wrench), gripper_pos)

    def command_pose(self, tcp_pose: np.ndarray, gripper_pos: float) -> np.ndarray:
        return self._call("command_pose", np.asarray(tcp_pose), gripper_pos)

    def clear_target(self) -> None:
        self._call("clear_target")

    def rezero_force_sensor(self) -> None:
        self._call("rezero_force_sensor", timeout_s=self.motion_timeout_s)

    def connect_checking_payload(self) -> PayloadCheck:
        return self._open("connect_checking_payload", self.connect_timeout_s + self.motion_timeout_s)


class LeaderDriverProcess(DriverProcess):
    """A `LeaderArm` whose driver runs in a child process."""

    def read_follower_state(self) -> ArmState:
        return self._call("read_follower_state")

    def servo_to_pose(self, tcp_pose: np.ndarray) -> None:
        self._call("servo_to_pose", np.asarray(tcp_pose))

    # A real leader's handle has weight (the twin leader never runs in a driver process).
    requires_handle_calibration = True

    def identify_handle(self) -> HandleCalibration:
        return self._call("identify_handle", timeout_s=self.motion_timeout_s)

    def start_mirroring(self, handle: HandleCalibration | None) -> None:
        self._call("start_mirroring", handle, timeout_s=self.motion_timeout_s)


# ------------------------------------------------------------------------------------- the child's side
def _serve(conn: Connection, arm: Any) -> None:
    """Answer calls until `disconnect`, a quit (None) or EOF; on EOF or a broken pipe, stop the arm first.

    After a lost link the process sends the fault and exits at once: ur_rtde's control interface can be neither
    closed nor destroyed safely then, and left open it keeps reconnecting (re-uploading its script) in the
    background. Exiting closes its sockets; the controller's watchdog ends force mode.
    """
    send_lock = threading.Lock()

    def send(message: Any) -> None:
        with send_lock:
            _send(conn, message)

    def last_words(error: BaseException) -> None:
        with send_lock:
            try:
                _send(conn, (LAST_WORDS, False, error))
            except OSError:
                pass
            logger.error("driver process: exiting after the lost link")
            os._exit(0)

    if hasattr(arm, "on_link_lost"):
        arm.on_link_lost = last_words
    while True:
        try:
            message = _receive(conn)
        except (EOFError, OSError):
            _stop_quietly(arm, "the host process closed the pipe")
            return
        if message is None:
            _stop_quietly(arm, "the host asked to quit")
            return
        seq, method, args = message
        try:
            if method not in CALLS:
                raise WrenchActError(f"the driver process does not answer {method!r}")
            reply = (seq, True, getattr(arm, method)(*args))
        except Exception as exc:  # noqa: BLE001 - every error goes back to the caller, which raises it
            reply = (seq, False, exc)
        try:
            try:
                send(reply)
            except (pickle.PicklingError, TypeError, AttributeError):
                send((seq, False, WrenchActError(f"{type(reply[2]).__name__}: {reply[2]}")))
        except OSError:
            _stop_quietly(arm, "the host process closed the pipe")
            return
        if method == "disconnect":
            return


def _stop_quietly(arm: Any, why: str) -> None:
    logger.warning("driver process: %s; stopping the arm", why)
    try:
        arm.disconnect()
    except Exception as exc:  # noqa: BLE001 - nothing is left to report to
        logger.error("driver process: the stop sequence failed (%s); the controller's watchdog ends force mode", exc)


def main() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the host's to handle; it then disconnects the arm
    logging.basicConfig(
        level=int(os.environ.get(_LOG_LEVEL_ENV, logging.INFO)),
        format="%(asctime)s driver[%(process)d] %(levelname)s %(name)s: %(message)s",
    )
    conn = Connection(int(sys.argv[1]))
    factory, kwargs = pickle.loads(conn.recv_bytes())
    _serve(conn, factory(**kwargs))
    conn.close()
    # No destructors: after a lost link, destroying ur_rtde's control interface raced with its receive thread.
    os._exit(0)


if __name__ == "__main__":
    main()
