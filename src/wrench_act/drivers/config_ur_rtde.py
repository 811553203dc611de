"""Settings of the real UR5e drivers (data only): the follower's force-mode driver, the leader with its F/T
handle, and the process each driver runs in. Units are in the field names."""

from dataclasses import dataclass, field

from wrench_act.drivers.ur.constants import SERVO_GAIN_RANGE, SERVO_LOOKAHEAD_RANGE_S


@dataclass
class DriverProcessSettings:
    """Whether and how a real arm's driver runs in its own process; times in s."""

    # False runs the driver thread inside the calling process (for a debugger); a ur_rtde crash then ends it.
    enabled: bool = True
    # Bound on connect: RTDE handshake, ur_rtde's script upload (it waits up to 5 s), gripper activation.
    connect_timeout_s: float = 30.0
    # Bound on stop and disconnect (force mode ends, the arm comes to rest, the script stops); then it is killed.
    exit_timeout_s: float = 5.0
    # Bound on an ordinary call's reply; then the driver process counts as hung and is killed. Longer than a host
    # scheduling hiccup, so a healthy driver is not killed for one: the arm's safety does not rest on it (the
    # driver loop's own dead-man and the controller's watchdog end force mode within 0.1 s).
    reply_timeout_s: float = 0.4
    # Bound on a call that moves the arm through a sequence at approach speed: the leader's handle calibration
    # (five orientations, about 20 s at the defaults) and its alignment move to the follower's pose; also the
    # follower's F/T re-zeroing (blocking script commands).
    motion_timeout_s: float = 120.0

    def __post_init__(self) -> None:
        timeouts = (self.connect_timeout_s, self.exit_timeout_s, self.reply_timeout_s, self.motion_timeout_s)
        if min(timeouts) <= 0.0:
            raise ValueError("driver process timeouts must be positive")


@dataclass
class LeaderStreamSettings:
    """Where the follower's driver listens for the leader's wrench stream: an address of this PC (loopback unless
    the two drivers run on different machines) and a UDP port."""

    host: str = "127.0.0.1"
    port: int = 30060
    # The follower's `send_action` is an error once no wrench has arrived for this long (s): no leader streams to
    # this address, or it stopped. Shorter gaps (a stalled host) leave the command loop's watchdog to hold zero
    # wrench after its 0.1 s.
    silent_error_after_s: float = 1.0

    def __post_init__(self) -> None:
        if not 0 < self.port < 65536:
            raise ValueError(f"leader stream port must lie in 1..65535, got {self.port}")
        if self.silent_error_after_s <= 0.0:
            raise ValueError(f"silent_error_after_s must be positive, got {self.silent_error_after_s}")


@dataclass
class UrRtdeSettings:
    """How the driver talks to the controller; units in the names."""

    # Driver loop and RTDE stream frequency (Hz); e-Series runs 500 Hz.
    frequency_hz: float = 500.0
    # Controller-side watchdog (setWatchdog): the program stops, ending force mode, if the host sends nothing for
    # 1 / this (Hz). 10 Hz: a dead host leaves the last wrench on for at most 0.1 s, < 1 cm at the speed limits.
    controller_watchdog_hz: float = 10.0
    # Host-side dead-man: a driver cycle that starts this long after the previous one is a fault (s). With the
    # controller watchdog above, the arm never runs on a command older than 0.1 s. Sized for a PC without a
    # real-time kernel (docs/performance.md); on a PREEMPT_RT lab PC lower both (e.g. 0.02 s and 50 Hz).
    max_cycle_gap_s: float = 0.1
    # The controller's stream is stale when its timestamp has not advanced for this long (s).
    max_stream_age_s: float = 0.1
    # zeroFtSensor only if the tool is untouched: |F| (N) and |v| (m/s) below these, else connect fails (and a
    # re-zeroing between episodes is refused).
    zero_ft_max_force_n: float = 5.0
    zero_ft_max_speed_m_s: float = 0.005
    # Payload set on connect (kg, m in the flange frame). The follower robot refuses None (a wrong payload drifts in
    # force mode); a driver built directly with None keeps the controller's and logs it.
    payload_mass_kg: float | None = None
    payload_cog_m: tuple[float, float, float] | None = None
    # Gravity in the follower's base frame (m/s^2): a payload change from the controller's to the configured one
    # reads as the weight of the difference along it until the sensor is zeroed.
    gravity_base_m_s2: tuple[float, float, float] = (0.0, 0.0, -9.80665)
    # The payload check (`lerobot-calibrate --robot.type=ur5e_follower --robot.backend=ur_rtde`): before force mode
    # starts, tilt the tool about its TCP by this angle (rad) about the base x and y axes with moveL, settle, average
    # actual_TCP_force over the sample time (s), fit what the payload leaves unmodelled, and refuse the payload when
    # its mass (kg) or the torque its centre of gravity leaves unmodelled (Nm) is off by more than the limits, or the
    # fit's residual (N, Nm) says the tool was touched. The e-Series sensor's accuracy is a few newtons, so the
    # limits sit above it.
    payload_check_tilt_rad: float = 0.5
    payload_check_speed_m_s: float = 0.05
    payload_check_acceleration_m_s2: float = 0.25
    payload_check_settle_s: float = 0.5
    payload_check_sample_s: float = 0.2
    payload_check_max_mass_error_kg: float = 0.15
    payload_check_max_moment_error_nm: float = 0.15
    payload_check_max_residual_force_n: float = 1.0
    payload_check_max_residual_torque_nm: float = 0.1
    # TCP in the flange frame (m, rotation vector rad), checked on connect and set if it differs by more than
    # 1 mm / 0.01 rad; None keeps the controller's. The observation's pose and F/T are at this TCP.
    tcp_offset: tuple[float, float, float, float, float, float] | None = None
    # Registers 24..47 instead of 0..23 (when a fieldbus or another RTDE client uses the lower ones).
    upper_range_registers: bool = False
    # Pace the loop with ur_rtde's waitPeriod (sleep, then busy-wait the last part: precise, but it keeps a core
    # busy) or with a plain sleep (for machines with few cores, where the busy-wait starves the other threads).
    busy_wait_pacing: bool = True
    # Diagnostics: write the driver loop's cycle start times here as JSON when the arm disconnects, for
    # benchmarks/bench_driver_loop.py (period median, p99, max, missed cycles). None: nothing is recorded.
    timing_log_path: str | None = None
    # Time to wait for the arm to come to rest after forceModeStop before the script is stopped (s).
    stop_timeout_s: float = 2.0
    # The driver runs in its own process (see drivers/driver_process.py), so a ur_rtde crash is a lost link.
    process: DriverProcessSettings = field(default_factory=DriverProcessSettings)
    # Teleoperation with the bilateral leader: hold the wrench the leader's driver streams at 500 Hz
    # (drivers/leader_stream.py), so the force path never waits on the recorder; `send_action` then sets the gripper
    # only. None (a policy, or the pose action space): the target is the wrench `send_action` is given.
    leader_stream: LeaderStreamSettings | None = None

    def __post_init__(self) -> None:
        if not 1.0 <= self.frequency_hz <= 500.0:
            raise ValueError(f"frequency_hz must lie in [1, 500], got {self.frequency_hz}")
        if self.controller_watchdog_hz <= 0.0:
            raise ValueError(f"controller_watchdog_hz must be positive, got {self.controller_watchdog_hz}")
        if self.max_cycle_gap_s <= 1.0 / self.frequency_hz:
            raise ValueError(f"max_cycle_gap_s ({self.max_cycle_gap_s}) must exceed one period")
        if not 0.05 <= self.payload_check_tilt_rad <= 1.0:
            raise ValueError(f"payload_check_tilt_rad must lie in [0.05, 1.0] rad, got {self.payload_check_tilt_rad}")


@dataclass
class LeaderSettings:
    """The leader arm, its handle and how its wrench becomes the follower's action; units in the names."""

    # The handle's Net F/T (Axia80); None: the leader controller's address (as the fake serves it).
    sensor_ip: str | None = None
    sensor_port: int = 49152
    # Counts per N and per Nm; None: read on connect from the sensor's calibration (`netftcalapi.xml`, `calcpf` and
    # `calcpt`) on its web server at this port.
    counts_per_force: float | None = None
    counts_per_torque: float | None = None
    sensor_http_port: int = 80
    # Set on connect over the sensor's web server: its RDT output rate (Hz; the leader averages the samples of
    # each 2 ms cycle) and its low-pass filter code (`setuserfilter`, 0 = off, the cut-offs its manual lists for
    # the sensor's ADC rate). None leaves the sensor's own setting.
    sensor_rdt_rate_hz: int | None = 1000
    sensor_filter_code: int | None = None
    sensor_stale_after_s: float = 0.1  # as the arm drivers' dead-man: 5 control steps at 50 Hz
    # The leader's TCP in its flange frame (m, rotation vector rad), set on connect when the controller's differs:
    # the handle's lever arm below and the mirroring (leader TCP onto follower TCP) are at this point. The default
    # is the follower's tool tip, 0.165 m out along the tool axis. None keeps the controller's (logged).
    tcp_offset: tuple[float, float, float, float, float, float] | None = (0.0, 0.0, 0.165, 0.0, 0.0, 0.0)
    # Sensor frame in the leader TCP frame: origin (m) and rotation vector (rad). The defaults are the twin's
    # geometry: the sensor on the flange, the TCP 0.165 m further along the tool axis, axes aligned.
    sensor_position_in_tcp_m: tuple[float, float, float] = (0.0, 0.0, -0.165)
    sensor_rotvec_in_tcp: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # Rotation from the leader's base frame to the follower's (rad); zero when both arms are mounted alike.
    leader_to_follower_rotvec: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # Below these the hand is taken as resting on the handle (N, Nm); above, the excess passes.
    force_deadband_n: float = 0.3
    torque_deadband_nm: float = 0.02
    force_scale: float = 1.0
    torque_scale: float = 1.0
    # servoL at 500 Hz: lookahead (s) and gain within SERVO_LOOKAHEAD_RANGE_S and SERVO_GAIN_RANGE (ur_rtde's
    # real-time guide: 0.1, 600).
    servo_lookahead_s: float = 0.1
    servo_gain: float = 300.0
    # Lead the servo target by the lookahead along the follower's TCP velocity, so that servoL tracks the
    # follower's velocity as well as its pose instead of trailing it by the lookahead (docs/bilateral_delays.md).
    servo_velocity_lead: bool = True
    # The slow moveL to the follower's pose before mirroring starts (m/s, m/s^2).
    approach_speed_m_s: float = 0.05
    approach_acceleration_m_s2: float = 0.5
    # Gripper command: a bit of actual_digital_input_bits (16 = tool digital input 0), held = close.
    gripper_input_bit: int = 16
    # The enabling device (dead-man): a bit of actual_digital_input_bits, a button on the handle or a foot pedal
    # (17 = tool digital input 1). Released, the action is zero wrench (the follower damps to rest and holds,
    # compliant) and the gripper command stays as it was. None: no enabling device (logged as a warning).
    enable_input_bit: int | None = 17
    # Gravity in the leader's base frame (m/s^2): the handle's weight is compensated along it.
    gravity_base_m_s2: tuple[float, float, float] = (0.0, 0.0, -9.80665)
    # The handle calibration (lerobot-calibrate): tilts of the TCP about the base x and y axes (rad), the wait at
    # each orientation before the sensor is read at rest (s), and the fit's largest accepted RMS residual (N, Nm).
    calibration_tilt_rad: float = 0.5
    calibration_settle_s: float = 0.5
    calibration_max_residual_force_n: float = 0.3
    calibration_max_residual_torque_nm: float = 0.03
    # Mirroring: the servo target follows the follower's pose at most this fast (m/s, rad/s). A follower pose
    # further than a jump (m, rad) from the target is re-aligned at the approach speed (rad/s: 4 x the m/s value,
    # as UR's moveL turns), with zero wrench as the action until the leader is back on it; one further than the
    # re-align limits (m, rad) is a fault.
    mirror_max_speed_m_s: float = 0.25
    mirror_max_speed_rad_s: float = 1.0
    mirror_max_jump_m: float = 0.005
    mirror_max_jump_rad: float = 0.05
    mirror_max_realign_m: float = 0.25
    mirror_max_realign_rad: float = 1.0
    # A cycle that starts late moves the servo target by the time that passed since the previous one, at most this
    # (s): the leader keeps up with a follower moving in real time, and no single servoL step exceeds
    # mirror_max_speed_m_s x this (2.5 mm at the defaults).
    mirror_max_step_s: float = 0.01
    frequency_hz: float = 500.0
    max_cycle_gap_s: float = 0.1
    # The leader controller's watchdog (setWatchdog): its program stops if servoL stops for 1 / this (Hz).
    controller_watchdog_hz: float = 10.0
    # The driver runs in its own process (see drivers/driver_process.py), so a ur_rtde crash is a lost link.
    process: DriverProcessSettings = field(default_factory=DriverProcessSettings)
    # Where each 500 Hz cycle's operator wrench goes: the follower driver listening there holds it as its target
    # (`--robot.ur_rtde.leader_stream`, the same address). None: the wrench reaches the follower only through the
    # recorder's `get_action -> send_action`, at the dataset rate.
    leader_stream: LeaderStreamSettings | None = field(default_factory=LeaderStreamSettings)

    def __post_init__(self) -> None:
        (lookahead_lo, lookahead_hi), (gain_lo, gain_hi) = SERVO_LOOKAHEAD_RANGE_S, SERVO_GAIN_RANGE
        if not lookahead_lo <= self.servo_lookahead_s <= lookahead_hi:
            raise ValueError(
                f"servo_lookahead_s must lie in [{lookahead_lo:g}, {lookahead_hi:g}] s, got {self.servo_lookahead_s}"
            )
        if not gain_lo <= self.servo_gain <= gain_hi:
            raise ValueError(f"servo_gain must lie in [{gain_lo:g}, {gain_hi:g}], got {self.servo_gain}")
        for name in ("counts_per_force", "counts_per_torque", "sensor_rdt_rate_hz"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"{name} must be positive (or None), got {value}")
        if self.sensor_filter_code is not None and not 0 <= self.sensor_filter_code <= 8:
            raise ValueError(f"sensor_filter_code must lie in 0..8 (0 = off), got {self.sensor_filter_code}")
        if min(self.force_deadband_n, self.torque_deadband_nm) < 0.0:
            raise ValueError("deadbands must be non-negative")
        for name in ("gripper_input_bit", "enable_input_bit"):
            bit = getattr(self, name)
            if bit is not None and not 0 <= bit < 64:
                raise ValueError(f"{name} must lie in 0..63, got {bit}")
        if self.enable_input_bit is not None and self.enable_input_bit == self.gripper_input_bit:
            raise ValueError("enable_input_bit and gripper_input_bit must be different inputs")
        if not 0.05 <= self.calibration_tilt_rad <= 1.0:
            raise ValueError(f"calibration_tilt_rad must lie in [0.05, 1.0] rad, got {self.calibration_tilt_rad}")
        mirror_limits = (self.mirror_max_speed_m_s, self.mirror_max_speed_rad_s, self.mirror_max_jump_m)
        if min(*mirror_limits, self.mirror_max_jump_rad, self.calibration_settle_s) <= 0.0:
            raise ValueError("mirror speed and jump limits and calibration_settle_s must be positive")
        if self.mirror_max_realign_m < self.mirror_max_jump_m or self.mirror_max_realign_rad < self.mirror_max_jump_rad:
            raise ValueError("the mirror's re-align limits must be at least its jump limits")
        if not 1.0 / self.frequency_hz <= self.mirror_max_step_s <= self.max_cycle_gap_s:
            raise ValueError(
                f"mirror_max_step_s ({self.mirror_max_step_s} s) must lie between one period and max_cycle_gap_s"
                f" ({self.max_cycle_gap_s} s): shorter, the target falls behind; longer, one late cycle leaps"
            )
