"""The real follower UR5e over ur_rtde: force mode at 500 Hz in a driver thread, behind the project's safety layer.

Each 2 ms cycle the driver reads the TCP pose, twist and F/T from `RTDEReceiveInterface`, runs the same
`WrenchCommandLoop.tick` / `PoseCommandLoop.tick` the twin runs (the one safety layer), and sends the result with
`RTDEControlInterface.forceMode`. The policy or teleoperator only sets the held target (`command_wrench`). With
`leader_stream` set (bilateral teleoperation) the target is instead the newest wrench the leader's driver streamed
(`drivers/leader_stream.py`), taken every cycle, and `command_wrench` sets the gripper only.

Connect: check robot mode, safety mode and the control script; set the payload; set force-mode damping and gain
scaling; zero the F/T sensor only if the tool is at rest and unloaded; arm the controller-side watchdog; start the
loop. Faults (link lost, stale stream, protective or emergency stop, script stopped, forceMode refused, the host
loop overrunning its deadline) end the loop: zero wrench, `forceModeStop`, `stopScript`, and the next call on the
arm raises an error naming the fault. Every exit path runs the same stop sequence.

Built through `backends.py`, the driver runs in its own process (`driver_process.py`): a crash of the ur_rtde wheel
there is a lost link here, and the host stops the controller's program from its dashboard.

Sign convention: the controller's `actual_TCP_force` is the force acting on the TCP from the environment (base
frame, payload-compensated); the project's `tcp_wrench` is what the tool applies to the environment, its
negative. Force mode's wrench is what the robot applies to its environment, the project's convention.
"""

import logging
import threading
import time
from collections.abc import Callable

import numpy as np

from wrench_act.arm.interface import ArmState, ForceModeSettings, PayloadCheck
from wrench_act.control.command_loop import CommandLoop
from wrench_act.control.handle_gravity import calibration_orientations
from wrench_act.control.payload_check import fit_payload_error, payload_check_problems
from wrench_act.drivers.config_ur_rtde import UrRtdeSettings
from wrench_act.drivers.leader_stream import LeaderStreamReceiver
from wrench_act.drivers.ur.constants import (
    ALL_COMPLIANT,
    BASE_FRAME,
    FRAME_TYPE_NOT_TRANSFORMED,
    ROBOT_MODE_RUNNING,
    SAFETY_MODE_NORMAL,
    SILENT_CYCLES_BEFORE_HOLD,
    ZERO_FT_SETTLE_S,
)
from wrench_act.drivers.ur.faults import ControllerFault, Fault, controller_fault, diagnose
from wrench_act.drivers.ur.interfaces import (
    disconnect_interfaces,
    end_driver_loop,
    ensure_tcp_offset,
    import_rtde,
    stop_control_script,
)
from wrench_act.drivers.ur.pacing import CycleClock
from wrench_act.errors import (
    ArmConnectionLostError,
    ArmNotConnectedError,
    InvalidWrenchError,
    PayloadMismatchError,
    SafetyFaultError,
    WrenchActError,
    ZeroingRefusedError,
)
from wrench_act.safety import ContactForceLimitError, check_wrench
from wrench_act.spatial import matrix_to_rotvec, rotvec_to_matrix, transport_wrench, unwrap_rotvec

logger = logging.getLogger(__name__)

# Shortest wait for the safety bits that name why the control script stopped (s).
FAULT_DIAGNOSIS_MIN_S = 0.1
# What becomes of force mode after a fault: the driver's own stop sequence, or (a lost link) the controller's watchdog.
DRIVER_ENDS, CONTROLLER_ENDS = "force mode stopped", "its watchdog ends force mode"
# Bound on a re-zeroing of the F/T sensor: forceModeStop and zeroFtSensor are blocking script commands (s).
REZERO_TIMEOUT_S = 2.0
# Bound on the host's wait for the driver's stop sequence (forceModeStop, stopScript) before a fault is raised (s).
STOP_SEQUENCE_TIMEOUT_S = 1.0


def tcp_wrench_from_actual_tcp_force(
    actual_tcp_force: np.ndarray, tcp_pose: np.ndarray, tcp_offset: np.ndarray
) -> np.ndarray:
    """The project's F/T observation (6,) (the wrench the tool applies to its environment; base frame, about the
    TCP; N, Nm) from an e-Series `actual_TCP_force` (6,): the environment's wrench on the tool, base-frame axes,
    torque about the tool flange (UR's drivers: "at the tool flange on e-series robots and at the tcp for CB3").
    `tcp_pose` (6,) is the TCP in the base frame, `tcp_offset` (6,) the TCP in the flange frame (m, rad)."""
    r_base_tcp = rotvec_to_matrix(np.asarray(tcp_pose[3:], dtype=float))
    offset = np.asarray(tcp_offset, dtype=float)
    r_base_flange = r_base_tcp @ rotvec_to_matrix(offset[3:]).T
    p_tcp = np.asarray(tcp_pose[:3], dtype=float)
    p_flange = p_tcp - r_base_flange @ offset[:3]
    return -transport_wrench(np.asarray(actual_tcp_force, dtype=float), p_flange, p_tcp)


class _Rezero:
    """A re-zeroing the driver thread completes between two cycles: `error` is why it was refused (None: done)."""

    def __init__(self) -> None:
        self.done = threading.Event()
        self.error: WrenchActError | None = None

    def finish(self, error: WrenchActError | None) -> None:
        self.error = error
        self.done.set()


class UrRtdeFollowerArm:
    """The follower UR5e in force mode; every cycle's wrench comes from the command loop's `tick`."""

    _abandoned: list = []  # control interfaces of lost links, never destroyed before the process exits

    def __init__(
        self,
        robot_ip: str,
        loop: CommandLoop,
        force_mode: ForceModeSettings,
        settings: UrRtdeSettings,
        action_space: str = "wrench",
        gripper=None,
    ) -> None:
        self.robot_ip = robot_ip
        self.loop = loop
        self.force_mode_settings = force_mode
        self.settings = settings
        self.action_space = action_space
        if settings.leader_stream is not None and action_space != "wrench":
            raise ValueError(
                "the leader stream carries wrenches: it needs the wrench action space, not " + action_space
            )
        self.gripper = gripper  # an object with command(pos 0..1), latest_position() and close(), or None
        self._limits = [float(v) for v in force_mode.speed_limits]
        # forceMode's arguments that never change, as the lists ur_rtde takes (built once, not every 2 ms).
        self._task_frame, self._selection = list(BASE_FRAME), list(ALL_COMPLIANT)
        self._control = None
        self._receive = None
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._running = threading.Event()
        self._fault: WrenchActError | None = None  # latched by the driver thread; its stop sequence may still run
        # Set once the fault's stop sequence is done: the host raises the fault only then, so an error that says
        # "force mode stopped" is true when it is seen.
        self._fault_stopped = threading.Event()
        self._state: ArmState | None = None
        self._rotvec_ref: np.ndarray | None = None
        self._tcp_offset = np.zeros(6)  # the controller's TCP in the flange frame (m, rad), read on connect
        self._gripper_command = 0.0
        self._rezero: _Rezero | None = None  # a pending `rezero_force_sensor`
        self._stream: LeaderStreamReceiver | None = None
        # Monotonic time the last streamed wrench arrived, or the stream opened (s): silence counts from there.
        self._stream_received_s = 0.0
        self._last_cycle_end_s = 0.0  # monotonic time the driver loop last completed a cycle (s)
        self._link_lost = False  # a lost link: nothing more may be sent on, or closed in, the control interface
        self._reconnected = False  # ur_rtde reconnected inside a blocked call
        # Called (from the driver thread) with the fault once a lost link is latched; the driver process exits then.
        self.on_link_lost: Callable[[WrenchActError], None] | None = None
        self.cycle_starts_s: list[float] = []  # monotonic start of each driver cycle, for the timing benchmark
        self.record_cycles = settings.timing_log_path is not None

    # --------------------------------------------------------------------------------------------- connect
    @property
    def is_connected(self) -> bool:
        return self._control is not None

    def connect(self) -> None:
        self._connect(check_payload=False)

    def connect_checking_payload(self) -> PayloadCheck:
        """Connect, checking the configured payload before force mode starts: the tool tilts about its TCP through
        five orientations at rest and returns (keep clear of it). Raises `PayloadMismatchError`, disconnected, when
        the payload is off by more than the settings' limits."""
        check = self._connect(check_payload=True)
        assert check is not None
        return check

    def _connect(self, check_payload: bool) -> PayloadCheck | None:
        check = None
        rtde_control, rtde_receive = import_rtde()
        s = self.settings
        flags = rtde_control.RTDEControlInterface.FLAG_UPLOAD_SCRIPT
        if s.upper_range_registers:
            flags |= rtde_control.RTDEControlInterface.FLAG_UPPER_RANGE_REGISTERS
        try:
            self._receive = rtde_receive.RTDEReceiveInterface(
                self.robot_ip, s.frequency_hz, [], False, s.upper_range_registers
            )
            self._check_robot_ready()
            self._check_unloaded_before_program_start()
            # Constructing the control interface stops any running program and starts ur_rtde's control script.
            self._control = rtde_control.RTDEControlInterface(self.robot_ip, s.frequency_hz, flags)
            self._configure()
            if check_payload:
                check = self._check_payload()
            if s.leader_stream is not None:
                self._stream = LeaderStreamReceiver(s.leader_stream)
                self._stream_received_s = time.monotonic()
            if self.gripper is not None:
                self.gripper.connect()
                self.gripper.activate()
        except WrenchActError:  # before RuntimeError: a SafetyFaultError (a refused zeroing, ...) is one too
            self._close_interfaces()
            raise
        except RuntimeError as exc:  # ur_rtde's own: the link
            self._close_interfaces()
            raise ArmConnectionLostError(f"UR5e at {self.robot_ip}: {exc}") from exc
        except OSError as exc:  # the leader stream's port
            self._close_interfaces()
            raise SafetyFaultError(f"UR5e {self.robot_ip}: {exc}") from exc
        self._fault = None
        self._fault_stopped.clear()
        self.loop.clear()
        self._state = self._read(time.monotonic())
        self._last_cycle_end_s = time.monotonic()
        # Armed last: from here the driver loop must feed it every cycle.
        if not self._control.setWatchdog(s.controller_watchdog_hz):
            self._close_interfaces()
            raise SafetyFaultError(f"UR5e {self.robot_ip}: setWatchdog was refused")
        self._running.set()
        self._thread = threading.Thread(target=self._run, name=f"ur_rtde-{self.robot_ip}", daemon=True)
        self._thread.start()
        logger.info("UR5e %s in force mode (driver loop %.0f Hz)", self.robot_ip, s.frequency_hz)
        return check

    def _check_robot_ready(self) -> None:
        r = self._receive
        mode, safety = r.getRobotMode(), r.getSafetyMode()
        if mode != ROBOT_MODE_RUNNING:
            raise SafetyFaultError(
                f"UR5e {self.robot_ip}: robot mode {mode}, not RUNNING (7); power on and release the brakes"
            )
        if safety != SAFETY_MODE_NORMAL or r.isProtectiveStopped() or r.isEmergencyStopped():
            raise SafetyFaultError(f"UR5e {self.robot_ip}: safety mode {safety}, not NORMAL; clear the stop first")

    def _check_unloaded_before_program_start(self) -> None:
        """The controller zeroes its F/T sensor when a program starts, which the control interface does next: read
        the tool's load now, while it is still measured against the last zero, and refuse a tool resting on
        something (or holding a load the payload does not include)."""
        r, s = self._receive, self.settings
        force_n = float(np.linalg.norm(np.asarray(r.getActualTCPForce())[:3]))
        if force_n > s.zero_ft_max_force_n:
            raise SafetyFaultError(
                f"UR5e {self.robot_ip}: the tool reads {force_n:.1f} N before its program starts and re-zeroes the "
                f"F/T sensor (limit {s.zero_ft_max_force_n} N): it rests on something, holds a load the payload "
                "does not include, or the sensor has drifted; move it clear (or zero the sensor from the pendant)"
            )

    def _configure(self) -> None:
        c, r, s = self._control, self._receive, self.settings
        if not c.isProgramRunning():
            raise SafetyFaultError(f"UR5e {self.robot_ip}: ur_rtde's control script is not running")
        # The program start zeroed the sensor under the controller's payload; setPayload changes what is
        # compensated, so until the zeroing below actual_TCP_force is off by the weight of the change: a heavier
        # payload reads as a lift of the tool.
        installed_kg = float(r.getPayload())
        if s.payload_mass_kg is not None:
            cog = list(s.payload_cog_m) if s.payload_cog_m is not None else []
            if not c.setPayload(s.payload_mass_kg, cog):
                raise SafetyFaultError(f"UR5e {self.robot_ip}: setPayload({s.payload_mass_kg} kg) was refused")
        else:
            logger.info("UR5e %s: keeping the controller's payload %.3f kg", self.robot_ip, r.getPayload())
        self._check_tcp_offset()
        fm = self.force_mode_settings
        if not (c.forceModeSetDamping(fm.damping) and c.forceModeSetGainScaling(fm.gain_scaling)):
            raise SafetyFaultError(f"UR5e {self.robot_ip}: force-mode damping / gain scaling refused")
        change_kg = (s.payload_mass_kg if s.payload_mass_kg is not None else installed_kg) - installed_kg
        load = np.asarray(r.getActualTCPForce())[:3] + change_kg * np.asarray(s.gravity_base_m_s2)
        speed = np.asarray(r.getActualTCPSpeed())[:3]
        if np.linalg.norm(load) > s.zero_ft_max_force_n or np.linalg.norm(speed) > s.zero_ft_max_speed_m_s:
            raise SafetyFaultError(
                f"UR5e {self.robot_ip}: will not zero the F/T sensor under load or in motion "
                f"(|F| = {np.linalg.norm(load):.1f} N beyond the weight of the payload change from {installed_kg} "
                f"kg, |v| = {np.linalg.norm(speed):.3f} m/s); let go of the tool"
            )
        if not c.zeroFtSensor():
            raise SafetyFaultError(f"UR5e {self.robot_ip}: zeroFtSensor was refused")
        time.sleep(ZERO_FT_SETTLE_S)

    def _check_payload(self) -> PayloadCheck:
        """Tilt the tool about its TCP through the check's orientations with moveL (position control: force mode
        has not started), read the load at rest in each, return to the start and fit the payload's error."""
        s = self.settings
        start = np.asarray(self._receive.getActualTCPPose(), dtype=float)
        readings, rotations = [], []
        for r_tcp in calibration_orientations(rotvec_to_matrix(start[3:]), s.payload_check_tilt_rad):
            self._move_for_payload_check(np.concatenate([start[:3], matrix_to_rotvec(r_tcp)]))
            reading, r_base_flange = self._load_at_rest_in_flange()
            readings.append(reading)
            rotations.append(r_base_flange)
        self._move_for_payload_check(start)
        configured_cog = s.payload_cog_m if s.payload_cog_m is not None else tuple(self._receive.getPayloadCog())
        configured_kg = s.payload_mass_kg if s.payload_mass_kg is not None else float(self._receive.getPayload())
        gravity = np.asarray(s.gravity_base_m_s2, dtype=float)
        check = fit_payload_error(np.stack(readings), np.stack(rotations), gravity, configured_kg, configured_cog)
        logger.info(
            "UR5e %s: payload check: the tool weighs %.3f kg (configured %.3f kg), centre of gravity %s m (configured "
            "%s m), residual %.2f N / %.3f Nm over %d orientations",
            self.robot_ip,
            check.measured_mass_kg,
            configured_kg,
            np.round(check.measured_cog_m, 4).tolist(),
            list(configured_cog),
            check.residual_force_n,
            check.residual_torque_nm,
            check.poses,
        )
        problems = payload_check_problems(
            check,
            s.payload_check_max_mass_error_kg,
            s.payload_check_max_moment_error_nm,
            s.payload_check_max_residual_force_n,
            s.payload_check_max_residual_torque_nm,
            float(np.linalg.norm(gravity)),
        )
        if problems:
            raise PayloadMismatchError(
                f"UR5e {self.robot_ip}: the payload check failed: " + "; ".join(problems) + ". Force mode was not "
                "started: correct the payload in the robot's ur_rtde settings (or on the pendant) and check again"
            )
        return check

    def _move_for_payload_check(self, pose: np.ndarray) -> None:
        s = self.settings
        if not self._control.moveL(list(pose), s.payload_check_speed_m_s, s.payload_check_acceleration_m_s2):
            raise SafetyFaultError(
                f"UR5e {self.robot_ip}: moveL to {np.round(pose, 4).tolist()} for the payload check was refused"
            )
        time.sleep(s.payload_check_settle_s)

    def _load_at_rest_in_flange(self) -> tuple[np.ndarray, np.ndarray]:
        """The mean actual_TCP_force over the sample time (6,) in the flange frame (N, Nm about the flange) and the
        flange's rotation (3, 3) (flange -> base); refused while the tool moves."""
        s, r = self.settings, self._receive
        samples = []
        deadline = time.monotonic() + s.payload_check_sample_s
        while True:
            speed = np.asarray(r.getActualTCPSpeed(), dtype=float)
            if np.linalg.norm(speed[:3]) > s.zero_ft_max_speed_m_s:
                raise PayloadMismatchError(
                    f"UR5e {self.robot_ip}: the tool moves at {np.linalg.norm(speed[:3]):.3f} m/s during the payload "
                    f"check (limit {s.zero_ft_max_speed_m_s} m/s): keep clear of it and check again"
                )
            samples.append(np.asarray(r.getActualTCPForce(), dtype=float))
            if time.monotonic() >= deadline:
                break
            time.sleep(1.0 / s.frequency_hz)
        pose = np.asarray(r.getActualTCPPose(), dtype=float)
        r_base_flange = rotvec_to_matrix(pose[3:]) @ rotvec_to_matrix(self._tcp_offset[3:]).T
        mean = np.mean(samples, axis=0)
        return np.concatenate([r_base_flange.T @ mean[:3], r_base_flange.T @ mean[3:]]), r_base_flange

    def _check_tcp_offset(self) -> None:
        """Make the controller's TCP the configured one: the pose and F/T the robot reports are at the TCP, so a
        policy trained at one tool tip must run at the same one."""
        ensure_tcp_offset(self._control, self.settings.tcp_offset, f"UR5e {self.robot_ip}")
        self._tcp_offset = np.asarray(self._control.getTCPOffset(), dtype=float)

    # ------------------------------------------------------------------------------------------ driver loop
    def _read(self, now_s: float) -> ArmState:
        r = self._receive
        pose = np.asarray(r.getActualTCPPose(), dtype=float)
        wrench = tcp_wrench_from_actual_tcp_force(np.asarray(r.getActualTCPForce()), pose, self._tcp_offset)
        pose[3:] = unwrap_rotvec(pose[3:], self._rotvec_ref)
        self._rotvec_ref = pose[3:].copy()
        return ArmState(
            time_s=float(r.getTimestamp()),
            tcp_pose=pose,
            tcp_twist=np.asarray(r.getActualTCPSpeed(), dtype=float),
            tcp_wrench=wrench,
            gripper_pos=self._gripper_position(),
            commanded_wrench=self.loop.last_command.copy(),
            watchdog_tripped=self.loop.last_report.watchdog_tripped,
        )

    def _gripper_position(self) -> float:
        return float(self.gripper.latest_position()) if self.gripper is not None else self._gripper_command

    def _link_intact(self) -> bool:
        """Both interfaces connected and the control script running (a slow call was the host's, not the link's;
        a reconnect that re-uploaded the script also looks intact, and the fault stops it just the same)."""
        c, r = self._control, self._receive
        return r.isConnected() and c.isConnected() and c.isProgramRunning()

    def _run(self) -> None:
        period_s = 1.0 / self.settings.frequency_hz
        c = self._control
        self._last_start_s = self._stamp_change_s = time.monotonic()
        self._last_stamp = None
        clock = CycleClock(period_s)
        while self._running.is_set():
            t_period = c.initPeriod()
            start_s = time.monotonic()
            fault = self._cycle(start_s, period_s)
            if fault is None and self._rezero is not None:
                fault = self._zero_sensor_between_cycles(self._rezero)
            if fault is not None:
                link_gone = fault.fault.link_lost and not self._reconnected
                self._fail(fault.error(f"UR5e {self.robot_ip}", CONTROLLER_ENDS if link_gone else DRIVER_ENDS))
                return
            self._last_cycle_end_s = time.monotonic()
            if self.settings.busy_wait_pacing:
                c.waitPeriod(t_period)
            else:
                clock.wait()

    def _cycle(self, start_s: float, period_s: float) -> ControllerFault | None:
        """One cycle: the deadline, the controller's state, the safety layer's wrench sent with forceMode; the
        fault that ends the loop, or None."""
        s, c = self.settings, self._control
        if self.record_cycles:
            self.cycle_starts_s.append(start_s)
        gap_s, self._last_start_s = start_s - self._last_start_s, start_s
        if gap_s > s.max_cycle_gap_s:
            return ControllerFault(
                Fault.OVERRUN,
                f"host loop overran its deadline ({gap_s * 1e3:.1f} ms between 500 Hz cycles, "
                f"limit {s.max_cycle_gap_s * 1e3:.0f} ms)",
            )
        fault = controller_fault(self._receive, c)
        if fault is None:
            try:
                state = self._read(start_s)
            except RuntimeError as exc:
                fault = ControllerFault(Fault.READ_FAILED, f"reading the controller failed: {exc}")
        if fault is None:
            if state.time_s != self._last_stamp:
                self._last_stamp, self._stamp_change_s = state.time_s, start_s
            elif start_s - self._stamp_change_s > s.max_stream_age_s:
                age_ms = (start_s - self._stamp_change_s) * 1e3
                fault = ControllerFault(Fault.STALE_STREAM, f"the controller's stream is stale ({age_ms:.0f} ms)")
        if fault is not None:
            return diagnose(fault, self._receive, self._diagnosis_wait_s)
        try:
            # Timed on the controller's clock between measurements: one sample read again across a stall is not
            # a force that lasted.
            self.loop.check_contact(state.tcp_wrench, state.time_s)
        except ContactForceLimitError as exc:
            return ControllerFault(Fault.CONTACT_FORCE, str(exc))
        with self._lock:
            if self._stream is not None and (streamed := self._stream.newest()) is not None:
                self.loop.set_target(streamed.target, start_s)
                self._stream_received_s = start_s
            pos, rot = state.tcp_pose[:3], rotvec_to_matrix(state.tcp_pose[3:])
            wrench = self.loop.tick(start_s, pos, rot, state.tcp_twist)
            state.commanded_wrench = wrench.copy()
            state.watchdog_tripped = self.loop.last_report.watchdog_tripped
            self._state = state
        if start_s - self._stamp_change_s > SILENT_CYCLES_BEFORE_HOLD * period_s:
            # Maybe the link is gone: send nothing and let the controller hold the last command; the stale-stream
            # fault follows if it stays silent.
            return None
        sent_s = time.monotonic()
        ok = c.forceMode(self._task_frame, self._selection, wrench.tolist(), FRAME_TYPE_NOT_TRANSFORMED, self._limits)
        blocked_s = time.monotonic() - sent_s
        if blocked_s > s.max_cycle_gap_s:
            if self._link_intact():
                return ControllerFault(
                    Fault.OVERRUN,
                    f"host loop overran its deadline (forceMode returned after {blocked_s * 1e3:.0f} ms, "
                    f"limit {s.max_cycle_gap_s * 1e3:.0f} ms)",
                )
            # ur_rtde reconnects inside a call whose write failed: the link dropped under this cycle. If that
            # reconnect succeeded, ur_rtde re-uploaded its script and re-applied this forceMode with no watchdog
            # armed: the stop sequence must run on the new connection.
            self._reconnected = c.isConnected()
            return ControllerFault(
                Fault.LINK_LOST,
                f"lost the RTDE connection (forceMode blocked {blocked_s * 1e3:.0f} ms while ur_rtde reconnected)",
            )
        if not ok:
            refused = ControllerFault(Fault.COMMAND_REFUSED, "the controller refused forceMode (script not running)")
            return diagnose(refused, self._receive, self._diagnosis_wait_s)
        return None

    def _zero_sensor_between_cycles(self, request: _Rezero) -> ControllerFault | None:
        """The pending re-zeroing (driver thread): refused at once while the tool moves or reads a load; otherwise
        forceModeStop, zeroFtSensor (both blocking script commands, never sent mid-cycle) and the settling pause,
        with force mode re-entered on zero wrench by the next cycle. A refused command is a fault."""
        s, c, state = self.settings, self._control, self._state
        force_n = float(np.linalg.norm(state.tcp_wrench[:3]))
        speed_m_s = float(np.linalg.norm(state.tcp_twist[:3]))
        if force_n > s.zero_ft_max_force_n or speed_m_s > s.zero_ft_max_speed_m_s:
            self._rezero = None
            request.finish(
                ZeroingRefusedError(
                    f"UR5e {self.robot_ip}: will not re-zero the F/T sensor under load or in motion (|F| = "
                    f"{force_n:.1f} N, limit {s.zero_ft_max_force_n} N; |v| = {speed_m_s:.3f} m/s, limit "
                    f"{s.zero_ft_max_speed_m_s} m/s); the old zero is kept, force mode holds zero wrench"
                )
            )
            return None
        if not c.forceModeStop():
            return ControllerFault(Fault.COMMAND_REFUSED, "the controller refused forceModeStop")
        time.sleep(ZERO_FT_SETTLE_S)  # the stop's deceleration reads on the sensor: zero only after it
        if not c.zeroFtSensor():
            return ControllerFault(Fault.COMMAND_REFUSED, "the controller refused zeroFtSensor")
        time.sleep(ZERO_FT_SETTLE_S)
        self._last_start_s = time.monotonic()  # the pause was asked for, not an overrun
        self._rezero = None
        request.finish(None)
        logger.info("UR5e %s: F/T sensor re-zeroed at rest (it read %.2f N)", self.robot_ip, force_n)
        return None

    @property
    def _diagnosis_wait_s(self) -> float:
        """How long a fault waits for the safety bits that may explain it: 5 stream periods, and at least
        `FAULT_DIAGNOSIS_MIN_S` (on a starved host the receive stream lags further)."""
        return max(5.0 / self.settings.frequency_hz, FAULT_DIAGNOSIS_MIN_S)

    def _fail(self, error: WrenchActError) -> None:
        """Latch the fault, then the stop sequence (from the driver thread). The host raises the fault once the
        sequence is done: by then force mode has ended, or (a lost link) is left to the controller's watchdog."""
        logger.error("%s", error)
        with self._lock:
            self._fault = error
            self.loop.clear()
            request, self._rezero = self._rezero, None
        self._running.clear()
        try:
            if isinstance(error, ArmConnectionLostError) and not self._reconnected:
                # Nothing more is sent on a lost link: ur_rtde 1.6.5 reconnects inside a failing call and its
                # control interface crashed (a race in RTDE::isDataAvailable with its own receive thread) when
                # disconnected or written to meanwhile. The controller's watchdog ends force mode.
                self._link_lost = True
                if self.on_link_lost is not None:
                    self.on_link_lost(error)
            else:
                self._stop_controller()
        finally:
            self._fault_stopped.set()
            if request is not None:
                request.finish(error)

    def _stop_controller(self) -> None:
        """forceModeStop (ends force mode, stopl) and stopScript while the control link is up. ur_rtde reconnects
        inside a call whose write failed and re-uploads its script, which then re-applies the last forceMode with
        no watchdog armed: after a lost link that reconnected, this stop is what ends force mode."""
        c = self._control
        if c is not None:
            stop_control_script(c, c.forceModeStop, f"UR5e {self.robot_ip}")

    # ----------------------------------------------------------------------------------------- interface
    def _require(self) -> None:
        if self._control is None:
            raise ArmNotConnectedError(f"the UR5e at {self.robot_ip} is not connected; call connect() first")
        if self._fault is not None:
            self._fault_stopped.wait(STOP_SEQUENCE_TIMEOUT_S)
            raise self._fault
        if not self._receive.isConnected():
            raise ArmConnectionLostError(
                f"UR5e {self.robot_ip}: lost the RTDE connection to the controller; its watchdog stops force mode"
            )
        stuck_s = time.monotonic() - self._last_cycle_end_s
        if stuck_s > self.settings.max_cycle_gap_s + 1.0 / self.settings.frequency_hz:
            # The driver thread is blocked (inside a ur_rtde call, or starved): its state is not current.
            raise SafetyFaultError(
                f"UR5e {self.robot_ip}: host loop overran its deadline (no 500 Hz cycle completed for "
                f"{stuck_s * 1e3:.0f} ms, limit {self.settings.max_cycle_gap_s * 1e3:.0f} ms); the controller "
                "watchdog stops force mode"
            )

    def read_state(self) -> ArmState:
        self._require()
        with self._lock:
            state = self._state
        assert state is not None
        return state

    def rezero_force_sensor(self) -> None:
        """Zero the controller's F/T sensor, which drifts with temperature, with the tool at rest and unloaded
        (between episodes): the target is dropped, the driver thread leaves force mode, zeroes and re-enters force
        mode on zero wrench. Refused (`ZeroingRefusedError`, the old zero kept, force mode on) while the tool moves
        or reads a load."""
        self._require()
        request = _Rezero()
        with self._lock:
            self.loop.clear()
            self._rezero = request
        if not request.done.wait(REZERO_TIMEOUT_S):
            with self._lock:
                if self._rezero is request:
                    self._rezero = None  # withdrawn: it must not run later, unasked
            raise SafetyFaultError(
                f"UR5e {self.robot_ip}: the driver loop did not re-zero the F/T sensor within {REZERO_TIMEOUT_S} s"
            )
        if request.error is not None:
            raise request.error

    def command_wrench(self, wrench: np.ndarray, gripper_pos: float) -> np.ndarray:
        return self._command("wrench", wrench, gripper_pos)

    def command_pose(self, tcp_pose: np.ndarray, gripper_pos: float) -> np.ndarray:
        return self._command("pose", tcp_pose, gripper_pos)

    def _command(self, space: str, target: np.ndarray, gripper_pos: float) -> np.ndarray:
        self._require()
        if self.action_space != space:
            self.loop.clear()
            raise ValueError(f"this follower runs the {self.action_space!r} action space, not {space!r}")
        if not np.isfinite(gripper_pos):
            self.loop.clear()
            raise InvalidWrenchError(f"non-finite gripper command {gripper_pos}; holding zero wrench")
        with self._lock:
            if self._stream is None:
                accepted = self.loop.set_target(target, time.monotonic())
            else:
                accepted = self._streamed_target(target)
        self._gripper_command = float(np.clip(gripper_pos, 0.0, 1.0))
        if self.gripper is not None:
            self.gripper.command(self._gripper_command)
        return accepted

    def _streamed_target(self, wrench: np.ndarray) -> np.ndarray:
        """With the leader stream, the recorder's wrench (the period's mean) is only checked: the target it would
        set is already held, 500 times a second. The held target is returned (zero once the stream is older than
        the watchdog's limit); a stream silent for `silent_error_after_s` is an error."""
        check_wrench(wrench)
        silent_s = time.monotonic() - self._stream_received_s
        if silent_s > self._stream.settings.silent_error_after_s:
            where = f"{self._stream.settings.host}:{self._stream.settings.port}"
            raise SafetyFaultError(
                f"UR5e {self.robot_ip}: no wrench on the leader stream ({where}) for {silent_s * 1e3:.0f} ms; the "
                "follower holds zero wrench. Is ur5e_bilateral_leader mirroring this follower with the same "
                "leader_stream address?"
            )
        return self.loop.target if silent_s <= self.loop.limits.watchdog_timeout_s else np.zeros(6)

    def clear_target(self) -> None:
        with self._lock:
            self.loop.clear()

    def stop(self) -> None:
        """Zero target, end the driver loop, then forceModeStop and stopScript."""
        if self._control is None:
            return
        with self._lock:
            self.loop.clear()
        was_running = end_driver_loop(self._running, self._thread)
        self._thread = None
        if was_running:
            self._stop_controller()

    def disconnect(self) -> None:
        if self._control is None:
            return
        try:
            self.stop()
        finally:
            if self.gripper is not None:
                self.gripper.close()
            self._close_interfaces()
            if self.settings.timing_log_path is not None:
                write_cycle_starts(self.cycle_starts_s, 1.0 / self.settings.frequency_hz, self.settings.timing_log_path)

    def _close_interfaces(self) -> None:
        if self._stream is not None:
            self._stream.close()
            self._stream = None
        interfaces = (self._receive,) if self._link_lost else (self._control, self._receive)
        if self._link_lost:
            logger.warning("UR5e %s: the control interface is left open after the lost link (see _fail)", self.robot_ip)
            self._abandoned.append(self._control)  # kept alive: its destructor would race like disconnect()
        disconnect_interfaces(*interfaces)
        self._control = self._receive = None
        self._link_lost = self._reconnected = False


def build_follower_arm(
    robot_ip: str,
    loop: CommandLoop,
    force_mode: ForceModeSettings,
    settings: UrRtdeSettings,
    action_space: str,
    robotiq_port: int | None,
) -> UrRtdeFollowerArm:
    """The follower driver with its Robotiq gripper on the controller's URCap port (None: no gripper)."""
    from wrench_act.drivers.robotiq import RobotiqConfig, RobotiqGripper

    gripper = None if robotiq_port is None else RobotiqGripper(RobotiqConfig(host=robot_ip, port=robotiq_port))
    return UrRtdeFollowerArm(robot_ip, loop, force_mode, settings, action_space=action_space, gripper=gripper)


def write_cycle_starts(starts_s: list[float], period_s: float, path: str) -> None:
    """The driver loop's cycle start times (monotonic s) and nominal period (s), as JSON, for
    `benchmarks/cycle_timing.py`."""
    import json

    with open(path, "w") as f:
        json.dump({"period_s": period_s, "cycle_starts_s": starts_s}, f)
