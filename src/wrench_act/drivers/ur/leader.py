"""The real leader UR5e over ur_rtde: it mirrors the follower with servoL at 500 Hz; its Axia80 handle gives the action.

Connect opens the links to both controllers, sets the leader's TCP (`tcp_offset`) and starts the handle's sensor;
nothing moves. The handle calibration
(`identify_handle`, run by lerobot-calibrate) tilts the leader through five orientations at rest and fits the
handle's mass, centre of mass and the sensor's bias (`control/handle_gravity.py`). `start_mirroring` moves the
leader slowly (`moveL`) to the follower's pose, re-estimates the sensor's bias there at rest, and starts a 500 Hz
thread that servoL's the leader toward the follower's TCP pose, read straight from the follower controller
(`follower_ip`), at bounded speed (`control/leader_mirror.py`). The thread stops servoing, with a latched fault,
when the follower stops (protective or emergency stop, program stopped, link lost) or its pose jumps: the leader
never chases a frozen arm nor slams toward a new pose.

ur_rtde's constructors and `disconnect()` hold the GIL (disconnect sleeps 500 ms), stalling every other Python
thread, the follower's 500 Hz driver included: connect the leader before the follower, and disconnect the follower
first, as lerobot-record and lerobot-teleoperate do.

Each 500 Hz cycle of that thread also computes the operator's wrench on the handle and streams it to the
follower's driver (`leader_stream`, `drivers/leader_stream.py`), which holds it as its force-mode target: the
force path never waits on the recorder. The action (`read_state().tcp_wrench`) is the mean of the wrenches
streamed since the previous read, which is what the follower was commanded over the recorder's period.

The operator's wrench is the handle's reading mapped into the follower's base frame at the TCP: sensor frame ->
leader TCP frame (handle geometry from the config) -> leader base frame (the leader's TCP rotation) -> follower
base frame (`leader_to_follower_rotvec`), torque moved from the sensor origin to the TCP, then a deadband and a
scale; the handle's own weight is subtracted first, at the sensor's current orientation. While the enabling input
(`enable_input_bit`) is released the wrench is zero and the gripper command is held. The Net F/T reports the load
the hand applies to the handle, which is the wrench the operator wants the follower tool to apply to its
environment. The gripper command is a leader input
bit (`gripper_input_bit`, default the tool digital input 0): held = close.
"""

import logging
import threading
import time

import numpy as np

from wrench_act.arm.interface import ArmState, HandleCalibration
from wrench_act.control.handle_gravity import (
    calibration_orientations,
    fit_handle,
    handle_weight_in_sensor,
    rebias_at_rest,
)
from wrench_act.control.leader_mirror import (
    MirrorJumpError,
    MirrorLimits,
    MirrorTarget,
    follower_pose_in_leader_base,
    follower_twist_in_leader_base,
    lead_by_lookahead,
)
from wrench_act.drivers.config_ur_rtde import LeaderSettings
from wrench_act.drivers.leader_stream import LeaderStreamSender
from wrench_act.drivers.netft import NetFTConfig, NetFTReader, configure_stream, fetch_calibration
from wrench_act.drivers.ur.constants import (
    ROBOT_MODE_RUNNING,
    RUNTIME_PLAYING,
    SAFETY_MODE_NORMAL,
    SERVO_ACCELERATION_UNUSED,
    SERVO_SPEED_UNUSED,
    SILENT_CYCLES_BEFORE_HOLD,
)
from wrench_act.drivers.ur.faults import ControllerFault, Fault, safety_stop
from wrench_act.drivers.ur.follower import tcp_wrench_from_actual_tcp_force
from wrench_act.drivers.ur.interfaces import (
    disconnect_interfaces,
    end_driver_loop,
    ensure_tcp_offset,
    import_rtde,
    stop_control_script,
)
from wrench_act.drivers.ur.pacing import CycleClock
from wrench_act.errors import ArmConnectionLostError, ArmNotConnectedError, SafetyFaultError, WrenchActError
from wrench_act.spatial import cross3, matrix_to_rotvec, rotvec_to_matrix, unwrap_rotvec

logger = logging.getLogger(__name__)

# servoStop's deceleration when mirroring ends (m/s^2; ur_rtde's default).
SERVO_STOP_DECELERATION_M_S2 = 10.0


class HandleCalibrationRefused(SafetyFaultError):
    """The handle calibration's fit is worse than its limits: the handle was touched, or the model does not hold."""


def _deadband(v: np.ndarray, width: float) -> np.ndarray:
    norm = float(np.linalg.norm(v))
    return v * ((norm - width) / norm) if norm > width else np.zeros(3)


def handle_wrench_to_follower(
    sensor_wrench: np.ndarray, leader_tcp_pose: np.ndarray, settings: LeaderSettings
) -> np.ndarray:
    """The operator's handle wrench (6,) (sensor frame, about the sensor origin; N, Nm) as the follower action:
    follower base frame at the TCP, deadband and scale applied."""
    r_tcp_sensor = rotvec_to_matrix(np.asarray(settings.sensor_rotvec_in_tcp))
    force_tcp = r_tcp_sensor @ sensor_wrench[:3]
    torque_tcp = r_tcp_sensor @ sensor_wrench[3:] + cross3(np.asarray(settings.sensor_position_in_tcp_m), force_tcp)
    r_base = rotvec_to_matrix(np.asarray(settings.leader_to_follower_rotvec)) @ rotvec_to_matrix(leader_tcp_pose[3:])
    force = _deadband(r_base @ force_tcp, settings.force_deadband_n) * settings.force_scale
    torque = _deadband(r_base @ torque_tcp, settings.torque_deadband_nm) * settings.torque_scale
    return np.concatenate([force, torque])


class UrRtdeLeaderArm:
    """The leader UR5e with its Axia80 handle, mirroring the follower."""

    # Its handle has weight: the handle calibration (`identify_handle`) must exist before it mirrors.
    requires_handle_calibration = True

    def __init__(self, leader_ip: str, follower_ip: str, settings: LeaderSettings) -> None:
        self.leader_ip, self.follower_ip, self.settings = leader_ip, follower_ip, settings
        self.sensor: NetFTReader | None = None  # built on connect, with the sensor's calibration
        self._tcp_offset = np.zeros(6)  # the leader controller's TCP in its flange frame (m, rad), read on connect
        self._control = self._receive = self._follower = None
        self._handle = None
        self._thread: threading.Thread | None = None
        self._running = threading.Event()
        self._fault: WrenchActError | None = None
        self._rotvec_ref: np.ndarray | None = None
        self._last_cycle_end_s = 0.0
        self._handle: HandleCalibration | None = None
        self._gravity = np.asarray(settings.gravity_base_m_s2, dtype=float)
        self._r_tcp_sensor = rotvec_to_matrix(np.asarray(settings.sensor_rotvec_in_tcp))
        self._r_follower_leader = rotvec_to_matrix(np.asarray(settings.leader_to_follower_rotvec))
        self._held_gripper = 0.0
        self._mirror: MirrorTarget | None = None
        self._stream: LeaderStreamSender | None = None
        # The operator's wrench of each cycle since the last read_state, summed (follower base frame; N, Nm).
        self._action_lock = threading.Lock()
        self._action_sum, self._action_cycles, self._last_action = np.zeros(6), 0, np.zeros(6)
        if settings.enable_input_bit is None:
            logger.warning("leader UR5e %s: no enabling device configured (enable_input_bit=None)", leader_ip)

    @property
    def is_connected(self) -> bool:
        return self._control is not None

    def connect(self) -> None:
        """Open the links to both controllers, check their modes and start the handle's sensor; nothing moves."""
        rtde_control, rtde_receive = import_rtde()
        s = self.settings
        try:
            self._follower = rtde_receive.RTDEReceiveInterface(self.follower_ip, s.frequency_hz)
            self._receive = rtde_receive.RTDEReceiveInterface(self.leader_ip, s.frequency_hz)
            for name, r in (("leader", self._receive), ("follower", self._follower)):
                if r.getRobotMode() != ROBOT_MODE_RUNNING or r.getSafetyMode() != SAFETY_MODE_NORMAL:
                    raise SafetyFaultError(
                        f"{name} UR5e: robot mode {r.getRobotMode()}, safety mode {r.getSafetyMode()}; "
                        "needs RUNNING (7) and NORMAL (1)"
                    )
            self._control = rtde_control.RTDEControlInterface(self.leader_ip, s.frequency_hz)
            ensure_tcp_offset(self._control, s.tcp_offset, f"leader UR5e {self.leader_ip}")
            self._tcp_offset = np.asarray(self._control.getTCPOffset(), dtype=float)
            self.sensor = self._open_sensor()
            self.sensor.start()
            if s.leader_stream is not None:
                self._stream = LeaderStreamSender(s.leader_stream)
        except WrenchActError:  # before RuntimeError: a SafetyFaultError is one too
            self._close()
            raise
        except RuntimeError as exc:  # ur_rtde's own: the link
            self._close()
            raise ArmConnectionLostError(f"leader {self.leader_ip} / follower {self.follower_ip}: {exc}") from exc
        self._fault = None

    def _open_sensor(self) -> NetFTReader:
        """The handle's Net F/T with its rate and filter set and its counts scale read from its calibration,
        unless the settings give them."""
        s = self.settings
        ip = s.sensor_ip or self.leader_ip
        configure_stream(ip, s.sensor_http_port, s.sensor_rdt_rate_hz, s.sensor_filter_code)
        per_force, per_torque = s.counts_per_force, s.counts_per_torque
        if per_force is None or per_torque is None:
            try:
                read_force, read_torque = fetch_calibration(ip, s.sensor_http_port)
            except ValueError as exc:  # a calibration page without the fields, or not a number
                raise SafetyFaultError(f"Net F/T {ip}: {exc}; set --teleop.leader.counts_per_force/torque") from exc
            per_force, per_torque = per_force or read_force, per_torque or read_torque
            logger.info("Net F/T %s: %g counts/N, %g counts/Nm", ip, per_force, per_torque)
        config = NetFTConfig(
            sensor_ip=ip,
            port=s.sensor_port,
            counts_per_force=per_force,
            counts_per_torque=per_torque,
            stale_after_s=s.sensor_stale_after_s,
        )
        return NetFTReader(config)

    def _r_base_sensor(self, tcp_pose: np.ndarray) -> np.ndarray:
        return rotvec_to_matrix(np.asarray(tcp_pose[3:], dtype=float)) @ self._r_tcp_sensor

    def _move_and_read_at_rest(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """moveL to `pose` at approach speed, wait to settle, and read the sensor at rest: (raw (6,), R_base_sensor)."""
        s = self.settings
        if not self._control.moveL(list(pose), s.approach_speed_m_s, s.approach_acceleration_m_s2):
            raise SafetyFaultError(f"leader UR5e {self.leader_ip}: moveL to {np.round(pose, 4).tolist()} was refused")
        time.sleep(s.calibration_settle_s)
        raw = self.sensor.mean_at_rest()  # refuses while the handle is being touched
        actual = np.asarray(self._receive.getActualTCPPose(), dtype=float)
        return raw, self._r_base_sensor(actual)

    def _guarded(self, what: str, action):
        """Run a sequence of controller calls; a lost link becomes `ArmConnectionLostError`, the arm is stopped."""
        self._require_link()
        try:
            return action()
        except WrenchActError:
            raise
        except RuntimeError as exc:
            raise ArmConnectionLostError(f"leader UR5e {self.leader_ip}: {what}: {exc}") from exc

    def identify_handle(self) -> HandleCalibration:
        """The handle calibration: tilt the TCP through five orientations about its own point at approach speed,
        read the sensor at rest in each, fit the handle's mass, centre of mass and the sensor's bias, and return
        to the start. Nobody may touch the handle meanwhile. Raises `HandleCalibrationRefused` on a poor fit."""
        if self._running.is_set():
            raise SafetyFaultError(f"leader UR5e {self.leader_ip}: calibrate before mirroring starts")
        s = self.settings

        def run() -> HandleCalibration:
            start = np.asarray(self._receive.getActualTCPPose(), dtype=float)
            raws, rotations = [], []
            for r_tcp in calibration_orientations(rotvec_to_matrix(start[3:]), s.calibration_tilt_rad):
                raw, r_sensor = self._move_and_read_at_rest(np.concatenate([start[:3], matrix_to_rotvec(r_tcp)]))
                raws.append(raw)
                rotations.append(r_sensor)
            if not self._control.moveL(list(start), s.approach_speed_m_s, s.approach_acceleration_m_s2):
                raise SafetyFaultError(f"leader UR5e {self.leader_ip}: moveL back to the start was refused")
            return fit_handle(np.stack(raws), np.stack(rotations), self._gravity)

        fit = self._guarded("handle calibration", run)
        logger.info(
            "leader UR5e %s: handle %.3f kg, centre of mass %s m, residual %.3f N / %.4f Nm over %d orientations",
            self.leader_ip,
            fit.mass_kg,
            np.round(fit.com_in_sensor_m, 4).tolist(),
            fit.residual_force_n,
            fit.residual_torque_nm,
            fit.poses,
        )
        if fit.residual_force_n > s.calibration_max_residual_force_n or (
            fit.residual_torque_nm > s.calibration_max_residual_torque_nm
        ):
            raise HandleCalibrationRefused(
                f"leader UR5e {self.leader_ip}: the handle calibration's residual is {fit.residual_force_n:.3f} N / "
                f"{fit.residual_torque_nm:.4f} Nm (limits {s.calibration_max_residual_force_n} N / "
                f"{s.calibration_max_residual_torque_nm} Nm): keep hands and cables off the handle and calibrate again"
            )
        return fit

    def start_mirroring(self, handle: HandleCalibration | None) -> None:
        """Move slowly to the follower's pose, re-estimate the sensor's bias there at rest (with the handle's weight
        compensated), arm the controller's watchdog and start the 500 Hz mirroring thread."""
        if handle is None:
            raise SafetyFaultError(
                f"leader UR5e {self.leader_ip}: the handle is not calibrated; run lerobot-calibrate "
                "--teleop.type=ur5e_bilateral_leader --teleop.backend=ur_rtde (hands off the handle)"
            )
        s = self.settings

        def run() -> None:
            target = follower_pose_in_leader_base(
                np.asarray(self._follower.getActualTCPPose(), dtype=float), self._r_follower_leader
            )
            raw, r_sensor = self._move_and_read_at_rest(target)
            self._handle = rebias_at_rest(handle, raw, r_sensor, self._gravity)
            self.sensor.set_bias(self._handle.bias())
            if not self._control.setWatchdog(s.controller_watchdog_hz):
                hz = s.controller_watchdog_hz
                raise SafetyFaultError(f"leader UR5e {self.leader_ip}: setWatchdog({hz} Hz) was refused")

        self._guarded("alignment with the follower", run)
        self._fault = None
        limits = MirrorLimits(
            s.mirror_max_speed_m_s,
            s.mirror_max_speed_rad_s,
            s.mirror_max_jump_m,
            s.mirror_max_jump_rad,
            s.approach_speed_m_s,
            4.0 * s.approach_speed_m_s,
            s.mirror_max_realign_m,
            s.mirror_max_realign_rad,
        )
        self._mirror = MirrorTarget(np.asarray(self._receive.getActualTCPPose(), dtype=float), limits)
        with self._action_lock:
            self._action_sum, self._action_cycles, self._last_action = np.zeros(6), 0, np.zeros(6)
        self._last_cycle_end_s = time.monotonic()
        self._running.set()
        self._thread = threading.Thread(target=self._run, name=f"ur_rtde-leader-{self.leader_ip}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        s, c, follower = self.settings, self._control, self._follower
        period_s = 1.0 / s.frequency_hz
        follower_was_playing = False  # the teleoperator connects first: the follower enters force mode later
        last_stamp, last_stamp_change_s = None, time.monotonic()
        mirror = self._mirror
        previous_start_s = time.monotonic()
        clock = CycleClock(period_s)
        while self._running.is_set():
            start_s = time.monotonic()
            # The target advances by the time that passed (the cycle clock never runs missed cycles back to back,
            # so this keeps the speed limits in wall-clock time), capped so that one late cycle is no leap.
            step_s, previous_start_s = min(start_s - previous_start_s, s.mirror_max_step_s), start_s
            problem: ControllerFault | None = None
            if not (follower.isConnected() and self._receive.isConnected() and c.isConnected()):
                problem = ControllerFault(Fault.LINK_LOST, "lost the RTDE connection to the leader or the follower")
            elif (stop := safety_stop(follower)) is not None:
                problem = ControllerFault(stop.fault, f"the follower stopped ({stop.detail or stop.fault.value})")
            elif (stop := safety_stop(self._receive)) is not None:
                problem = ControllerFault(stop.fault, f"the leader stopped ({stop.detail or stop.fault.value})")
            elif start_s - self._last_cycle_end_s > s.max_cycle_gap_s + period_s:
                overrun_ms = (start_s - self._last_cycle_end_s) * 1e3
                problem = ControllerFault(Fault.OVERRUN, f"host loop overran its deadline ({overrun_ms:.0f} ms)")
            follower_playing = follower.getRuntimeState() == RUNTIME_PLAYING
            if problem is None and follower_was_playing and not follower_playing:
                # The follower left force mode (its driver stopped): nothing to mirror any more. Latched, so that the
                # teleoperator's next action is an error rather than a push nobody executes.
                problem = ControllerFault(Fault.SCRIPT_STOPPED, "the follower's program stopped")
            follower_was_playing = follower_was_playing or follower_playing
            stamp = self._receive.getTimestamp()
            if stamp != last_stamp:
                last_stamp, last_stamp_change_s = stamp, start_s
            elif start_s - last_stamp_change_s > s.max_cycle_gap_s:
                problem = ControllerFault(Fault.STALE_STREAM, "the leader controller's stream is stale")
            silent = start_s - last_stamp_change_s > SILENT_CYCLES_BEFORE_HOLD * period_s
            if problem is None and not silent:  # never write to a controller that went silent (see the follower)
                goal = follower_pose_in_leader_base(
                    np.asarray(follower.getActualTCPPose(), dtype=float), self._r_follower_leader
                )
                try:
                    target = mirror.step(goal, step_s)
                except MirrorJumpError as exc:
                    problem = ControllerFault(Fault.MIRROR_JUMP, f"{exc}; reconnect to re-align with the slow moveL")
                else:
                    twist = np.asarray(follower.getActualTCPSpeed(), dtype=float)
                    if not np.all(np.isfinite(twist)):
                        problem = ControllerFault(Fault.READ_FAILED, f"the follower reported a TCP speed of {twist}")
                    elif s.servo_velocity_lead and mirror.aligned:
                        twist = follower_twist_in_leader_base(twist, self._r_follower_leader)
                        target = lead_by_lookahead(target, twist, s.servo_lookahead_s)
                if problem is None:
                    speed, acceleration = SERVO_SPEED_UNUSED, SERVO_ACCELERATION_UNUSED
                    if not c.servoL(list(target), speed, acceleration, period_s, s.servo_lookahead_s, s.servo_gain):
                        problem = ControllerFault(Fault.COMMAND_REFUSED, "the leader controller refused servoL")
            fault: WrenchActError | None = None
            if problem is not None:
                fault = problem.error(f"leader UR5e {self.leader_ip}", "mirroring stopped")
            elif not silent:
                try:
                    self._publish_operator_wrench()
                except WrenchActError as exc:  # the handle's sensor went stale or reported a fault
                    fault = exc
            if fault is not None:
                self._fault = fault
                logger.error("%s", fault)
                self._running.clear()
                self._publish(np.zeros(6), enabled=False)  # the follower holds zero wrench from its next cycle
                self._stop_controller()
                return
            self._last_cycle_end_s = time.monotonic()
            clock.wait()

    def _require_link(self) -> None:
        if self._control is None:
            raise ArmNotConnectedError(f"the leader UR5e at {self.leader_ip} is not connected")

    def _require(self) -> None:
        self._require_link()
        if self._fault is not None:
            raise self._fault
        if self._handle is None:
            raise SafetyFaultError(f"leader UR5e {self.leader_ip}: not mirroring (start_mirroring was not called)")

    def read_follower_state(self) -> ArmState:
        """The follower's state as the leader reads it from the follower controller."""
        self._require()
        r = self._follower
        pose = np.asarray(r.getActualTCPPose(), dtype=float)
        return ArmState(
            time_s=float(r.getTimestamp()),
            tcp_pose=pose,
            tcp_twist=np.asarray(r.getActualTCPSpeed(), dtype=float),
            # actual_TCP_force's torque is about the follower's flange; the mirroring's premise is that both arms
            # carry the same tool tip, so the leader's TCP offset moves it to the follower's TCP.
            tcp_wrench=tcp_wrench_from_actual_tcp_force(np.asarray(r.getActualTCPForce()), pose, self._tcp_offset),
            gripper_pos=0.0,
        )

    def servo_to_pose(self, tcp_pose: np.ndarray) -> None:
        """The driver thread mirrors the follower at 500 Hz by itself; this only surfaces its faults."""
        self._require()

    def _operator_wrench(self) -> tuple[np.ndarray, bool]:
        """This cycle's operator wrench as a follower target (see module doc), and whether it passes: zero while
        the enabling input is released or the leader re-aligns. Raises the sensor's error when it is stale."""
        s = self.settings
        sample = self.sensor.latest()  # the mean of the samples since the last cycle
        pose = np.asarray(self._receive.getActualTCPPose(), dtype=float)
        hand = sample.wrench_sensor - handle_weight_in_sensor(self._handle, self._r_base_sensor(pose), self._gravity)
        bits = int(self._receive.getActualDigitalInputBits())
        enabled = s.enable_input_bit is None or bool(bits >> s.enable_input_bit & 1)
        if enabled and self._mirror.aligned:
            self._held_gripper = 1.0 if bits >> s.gripper_input_bit & 1 else 0.0
            return handle_wrench_to_follower(hand, pose, s), True
        # Enabling device released, or re-aligning: the follower damps to rest; the gripper keeps its command.
        return np.zeros(6), False

    def _publish_operator_wrench(self) -> None:
        wrench, passes = self._operator_wrench()
        self._publish(wrench, passes)

    def _publish(self, wrench: np.ndarray, enabled: bool) -> None:
        """Stream `wrench` (6,) to the follower and add it to the period's mean."""
        if self._stream is not None:
            self._stream.send(wrench, enabled)
        with self._action_lock:
            self._action_sum += wrench
            self._action_cycles += 1
            self._last_action = wrench

    def read_state(self) -> ArmState:
        """Leader state; `tcp_wrench` is the mean operator wrench streamed since the last read (see module doc)."""
        self._require()
        with self._action_lock:
            cycles = self._action_cycles
            wrench = self._action_sum / cycles if cycles else self._last_action.copy()
            self._action_sum, self._action_cycles = np.zeros(6), 0
            gripper = self._held_gripper
        pose = np.asarray(self._receive.getActualTCPPose(), dtype=float)
        pose[3:] = unwrap_rotvec(pose[3:], self._rotvec_ref)
        self._rotvec_ref = pose[3:].copy()
        return ArmState(
            time_s=float(self._receive.getTimestamp()),
            tcp_pose=pose,
            tcp_twist=np.asarray(self._receive.getActualTCPSpeed(), dtype=float),
            tcp_wrench=wrench,
            gripper_pos=gripper,
        )

    def _stop_controller(self) -> None:
        """servoStop and stopScript if the link is up (with it gone ur_rtde would reconnect inside the call)."""
        c, r = self._control, self._receive
        if c is None or r is None:
            return
        stop_control_script(
            c,
            lambda: c.servoStop(SERVO_STOP_DECELERATION_M_S2),
            f"leader UR5e {self.leader_ip}",
            receive_connected=r.isConnected(),
        )

    def stop(self) -> None:
        """Stop mirroring: servoStop, stopScript."""
        was_running = end_driver_loop(self._running, self._thread)
        self._thread = None
        if was_running:
            self._publish(np.zeros(6), enabled=False)
            self._stop_controller()

    def disconnect(self) -> None:
        self.stop()
        self._close()

    def _close(self) -> None:
        if self.sensor is not None:
            self.sensor.stop()
        if self._stream is not None:
            self._stream.close()
            self._stream = None
        disconnect_interfaces(self._control, self._receive, self._follower)
        self._control = self._receive = self._follower = None
        self._handle = None
