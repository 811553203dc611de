"""Force mode on the follower, through the public robot API, judged by physics rather than by the backend.

Every test runs on both backends: the twin in lockstep, and the real ur_rtde driver against `wrench-act-fake-ur`
(the unmodified ur_rtde wheel, a real 500 Hz driver thread, wall-clock time, each action held for 20 ms).

Conventions (see `wrench_act.arm.interface`): base frame at the TCP; the action is the wrench the tool applies to
the environment, so pressing down on the table is fz < 0 and the F/T reading then shows fz < 0 too. Each
`send_action` holds its wrench for one 20 ms period and advances the simulation by that much.

Scene facts used: at the home keyframe the TCP is near (0.45, 0, 0.15) m pointing down, the peg tip 0.04 m below
the TCP, the table top at z = 0, the 0.08 m wide hole block randomised within +-0.04 m of (0.45, 0), so y > 0.12 m
is free table.
"""

import time

import numpy as np
import pytest

from tests.fake_ur import TEST_DRIVER, dashboard, fake_ur
from wrench_act.arm.interface import ForceModeSettings
from wrench_act.cameras import fake_ur_cameras
from wrench_act.drivers.config_ur_rtde import UrRtdeSettings
from wrench_act.safety import ContactForceLimitError, SafetyLimits
from wrench_act.sim.config_twin import TwinPhysics
from wrench_act.spatial import matrix_to_rotvec, rotvec_to_matrix

PERIOD_S = 0.02
PEG_LENGTH_M = 0.04  # peg tip below the TCP
DEFAULT_SPEED_LIMIT_M_S = 0.1  # ForceModeSettings default on vx, vy, vz
ANGULAR_SPEED_LIMIT_RAD_S = 0.5
AT_REST_M_S = 0.002

WRENCH_KEYS = ("wrench.fx", "wrench.fy", "wrench.fz", "wrench.tx", "wrench.ty", "wrench.tz")


def action(wrench=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0), gripper: float = 1.0) -> dict[str, float]:
    act = {key: float(v) for key, v in zip(WRENCH_KEYS, wrench, strict=True)}
    act["gripper.pos"] = gripper
    return act


def position(obs) -> np.ndarray:
    return np.array([obs["ee.x"], obs["ee.y"], obs["ee.z"]])


def linear_velocity(obs) -> np.ndarray:
    return np.array([obs["ee_vel.x"], obs["ee_vel.y"], obs["ee_vel.z"]])


def angular_velocity(obs) -> np.ndarray:
    return np.array([obs["ee_vel.wx"], obs["ee_vel.wy"], obs["ee_vel.wz"]])


def force(obs) -> np.ndarray:
    return np.array([obs["ft.fx"], obs["ft.fy"], obs["ft.fz"]])


def rotation(obs) -> np.ndarray:
    return rotvec_to_matrix(np.array([obs["ee.wx"], obs["ee.wy"], obs["ee.wz"]]))


def hold(robot, wrench, seconds: float) -> list[dict]:
    """Command `wrench` for `seconds` of simulated time; the observation after every period."""
    observations = []
    for _ in range(round(seconds / PERIOD_S)):
        robot.send_action(action(wrench))
        observations.append(robot.get_observation())
    return observations


FAKE_HOST = "127.0.0.21"
# These tests are about physics: host-side dead-man limits loose enough that the scheduling stalls of a loaded
# 2-core VM (30-90 ms) never stop the arm mid-test. The fault tests pin the limits themselves.
PHYSICS_DRIVER = UrRtdeSettings(max_cycle_gap_s=0.5, max_stream_age_s=0.5, controller_watchdog_hz=2.0, **TEST_DRIVER)


@pytest.fixture(scope="module")
def fake_follower(tmp_path_factory: pytest.TempPathFactory):
    with fake_ur(FAKE_HOST, tmp_path_factory.mktemp("fake_ur") / "fake_ur.log"):
        yield FAKE_HOST


class _Paced:
    """Holds each action for one 20 ms period of wall-clock time, as lerobot-record's loop does."""

    def __init__(self, send):
        self._send, self._next_s = send, None

    def __call__(self, act):
        sent = self._send(act)
        now = time.monotonic()
        self._next_s = now + PERIOD_S if self._next_s is None or self._next_s < now - PERIOD_S else self._next_s
        time.sleep(max(0.0, self._next_s - time.monotonic()))
        self._next_s += PERIOD_S
        return sent


@pytest.fixture(params=["twin", "ur_rtde"])
def follower(request, make_follower):
    """A connected follower without cameras. Twin: the wall-clock scene reset is pushed out of reach, so that a
    slow test machine does not teleport the arm home mid-test. ur_rtde: the fake's scene is reset to `seed`."""

    def _make(seed: int = 0, **fields):
        if request.param == "twin":
            fields.setdefault("twin_physics", TwinPhysics(scene_reset_gap_s=3600.0))
            return make_follower(seed=seed, **fields)
        host = request.getfixturevalue("fake_follower")
        assert dashboard(host, f"fake reset {seed}").startswith("fake: scene reset")
        robot = make_follower(
            backend="ur_rtde",
            robot_ip=host,
            ur_rtde=PHYSICS_DRIVER,
            camera_configs=fake_ur_cameras(host, 32, 32),
            **fields,
        )
        robot.send_action = _Paced(robot.send_action)
        return robot

    return _make


def move_over_free_table(robot, push_n: float = 5.0) -> dict:
    """Push the TCP sideways in +y until it is past the hole block (y > 0.12 m), then let it come to rest."""
    obs = robot.get_observation()
    for _ in range(150):
        if obs["ee.y"] > 0.12:
            break
        robot.send_action(action((0.0, push_n, 0.0, 0.0, 0.0, 0.0)))
        obs = robot.get_observation()
    assert obs["ee.y"] > 0.12, f"could not move the TCP over the free table (y = {obs['ee.y']:.3f} m)"
    return hold(robot, (0.0,) * 6, 0.3)[-1]


@pytest.mark.parametrize("press_n", [5.0, 10.0, 20.0])
def test_press_on_table_reads_commanded_force(follower, press_n: float) -> None:
    robot = follower(seed=0)
    obs = move_over_free_table(robot)
    assert obs["ee.y"] > 0.12

    # Descend under the press force until contact, then let the contact settle for 1.5 s.
    wrench = (0.0, 0.0, -press_n, 0.0, 0.0, 0.0)
    for _ in range(200):  # 4 s: the tip is 0.11 m above the table and moves at most 0.1 m/s
        robot.send_action(action(wrench))
        obs = robot.get_observation()
        if obs["ft.fz"] < -0.5 * press_n:
            break
    else:
        pytest.fail(f"no contact after {200 * PERIOD_S} s of pressing down with {press_n} N (z = {obs['ee.z']:.3f})")
    hold(robot, wrench, 1.5)
    window = hold(robot, wrench, 0.5)

    fz = np.array([o["ft.fz"] for o in window])
    assert abs(fz.mean() - (-press_n)) <= 0.1 * press_n, f"mean ft.fz {fz.mean():.3f} N, commanded {-press_n} N"
    # The table takes the push straight down: no lateral force is commanded, none is measured.
    lateral = np.array([force(o)[:2] for o in window])
    assert np.abs(lateral.mean(axis=0)).max() < 1.0, f"lateral force {lateral.mean(axis=0)} N while pressing down"
    # The tool is at rest on the table: the peg tip is on the table top (z = 0), the TCP a peg length above it.
    speeds = [np.linalg.norm(linear_velocity(o)) for o in window]
    assert max(speeds) < AT_REST_M_S, f"TCP still moving at {max(speeds):.4f} m/s while pressing on the table"
    assert max(np.linalg.norm(angular_velocity(o)) for o in window) < 0.02
    assert window[-1]["ee.z"] == pytest.approx(PEG_LENGTH_M, abs=0.003), "the peg tip is not on the table top"


FREE_SPACE_CASES = [
    pytest.param((5.0, 0.0, 0.0), None, id="+x_5N-default_limit"),
    pytest.param((5.0, 0.0, 0.0), 0.03, id="+x_5N-limit_0.03"),
    pytest.param((0.0, 8.0, 0.0), None, id="+y_8N-default_limit"),
    pytest.param((-15.0, 0.0, 0.0), None, id="-x_15N-default_limit"),
    pytest.param((0.0, 0.0, 8.0), None, id="+z_8N-default_limit"),
]


@pytest.mark.parametrize(("force_n", "speed_limit"), FREE_SPACE_CASES)
def test_free_space_force_moves_tcp_along_force_no_faster_than_limit(follower, force_n, speed_limit) -> None:
    fields = {}
    if speed_limit is not None:
        fields["force_mode"] = ForceModeSettings(speed_limits=(speed_limit,) * 3 + (0.5,) * 3)
    limit = DEFAULT_SPEED_LIMIT_M_S if speed_limit is None else speed_limit
    robot = follower(seed=0, **fields)
    start = position(robot.get_observation())

    trace = hold(robot, (*force_n, 0.0, 0.0, 0.0), 1.0)

    displacement = position(trace[-1]) - start
    direction = np.asarray(force_n) / np.linalg.norm(force_n)
    cosine = float(displacement @ direction / np.linalg.norm(displacement))
    assert np.linalg.norm(displacement) > 0.02, f"the TCP barely moved: {displacement} m"
    assert cosine > 0.95, f"TCP moved {np.round(displacement, 4)} m under force {force_n} N (cosine {cosine:.3f})"
    speeds = np.array([np.linalg.norm(linear_velocity(o)) for o in trace])
    # The joint servos overshoot the limited reference speed by up to 6 % while it ramps up (the twin peaks at
    # 1.057 x 0.03 m/s at 52 ms, between two lockstep samples); wall-clock sampling can land on that peak.
    assert speeds.max() <= 1.08 * limit, (
        f"TCP speed reached {speeds.max():.4f} m/s (at t = {(speeds.argmax() + 1) * PERIOD_S:.2f} s) "
        f"with force-mode speed limit {limit} m/s"
    )
    # A pure force must not turn the tool: past the start-up transient (0.2 s) it does not spin, and overall its
    # orientation barely changes.
    spin = max(np.linalg.norm(angular_velocity(o)) for o in trace[10:])
    assert spin < 0.05, f"the tool kept rotating at {spin:.3f} rad/s under a pure force {force_n} N"
    turned = np.linalg.norm(matrix_to_rotvec(rotation(trace[-1]) @ rotation(trace[0]).T))
    assert turned < 0.05, f"the tool turned by {np.degrees(turned):.1f} deg under a pure force {force_n} N"


@pytest.mark.parametrize(
    "moving_force_n",
    [
        pytest.param((5.0, 0.0, 0.0), id="after_+x_5N"),
        pytest.param((0.0, 8.0, 0.0), id="after_+y_8N"),
        pytest.param((-8.0, 0.0, 0.0), id="after_-x_8N"),
    ],
)
def test_zero_command_brings_tcp_to_rest(follower, moving_force_n) -> None:
    robot = follower(seed=0)
    moving = hold(robot, (*moving_force_n, 0.0, 0.0, 0.0), 0.8)[-1]
    v0 = linear_velocity(moving)
    assert np.linalg.norm(v0) > 0.05, "precondition: the TCP is moving at speed"

    stopping = hold(robot, (0.0,) * 6, 0.5)

    speeds = np.array([np.linalg.norm(linear_velocity(o)) for o in stopping])
    assert speeds[-1] < AT_REST_M_S, f"still moving at {speeds[-1]:.4f} m/s after 0.5 s of zero wrench"
    # Only damping acts: the TCP slows down, never speeds up, and never comes back against its former motion.
    assert speeds.max() <= 1.1 * np.linalg.norm(v0) + 1e-3, f"sped up to {speeds.max():.3f} m/s after a zero command"
    travel = float((position(stopping[-1]) - position(moving)) @ (v0 / np.linalg.norm(v0)))
    assert travel > -0.002, f"the TCP moved {travel * 1000:.1f} mm back against its motion under zero wrench"


def test_gravity_does_not_make_arm_sag(follower) -> None:
    robot = follower(seed=0)
    first = robot.get_observation()

    trace = [first, *hold(robot, (0.0,) * 6, 3.0)]

    drift = np.array([position(o) - position(first) for o in trace])
    assert np.abs(drift[:, 2]).max() < 0.001, f"TCP z moved {np.abs(drift[:, 2]).max() * 1000:.2f} mm under zero wrench"
    assert np.linalg.norm(drift, axis=1).max() < 0.001, "TCP drifted under zero wrench in free space"
    # Payload (gripper and peg) compensated: in free space the tool pushes on nothing.
    forces = np.array([np.linalg.norm(force(o)) for o in trace])
    assert forces.max() < 0.5, f"|ft force| {forces.max():.2f} N at rest in free space (sample {forces.argmax()})"


def test_ft_reads_zero_while_moving_at_constant_speed_in_free_space(follower) -> None:
    """Constant TCP velocity with a constant tool orientation: the payload does not accelerate and touches
    nothing, so its compensated F/T reading is zero, as at rest."""
    robot = follower(seed=0)
    trace = hold(robot, (5.0, 0.0, 0.0, 0.0, 0.0, 0.0), 1.2)
    cruise = trace[30:]  # after 0.6 s the speed is constant
    speeds = np.array([np.linalg.norm(linear_velocity(o)) for o in cruise])
    assert speeds.min() > 0.03 and np.ptp(speeds) < 0.005, "precondition: cruising at a constant speed"

    forces = np.array([force(o) for o in cruise])
    assert np.linalg.norm(forces, axis=1).max() < 0.5, (
        f"F/T reads {np.round(forces.mean(axis=0), 2)} N on a tool cruising at {speeds.mean():.3f} m/s in free space"
    )


@pytest.mark.parametrize(
    ("axis", "sign"),
    [pytest.param(2, 1.0, id="+tz"), pytest.param(2, -1.0, id="-tz"), pytest.param(0, 1.0, id="+tx")],
)
def test_torque_command_rotates_tool_about_that_axis(follower, axis: int, sign: float) -> None:
    robot = follower(seed=0)
    first = robot.get_observation()
    torque = np.zeros(3)
    torque[axis] = 0.5 * sign
    wrench = (0.0, 0.0, 0.0, *torque)

    trace = hold(robot, wrench, 0.5)

    omega = np.array([angular_velocity(o) for o in trace[5:]])
    assert np.all(sign * omega[:, axis] > 0.0), f"angular velocity about axis {axis} has the wrong sign"
    assert sign * omega[:, axis].mean() > 0.05, "the tool barely turns under 0.5 Nm"
    assert np.linalg.norm(omega, axis=1).max() <= 1.05 * ANGULAR_SPEED_LIMIT_RAD_S
    # The base-frame rotation between the first and last pose is about the commanded axis.
    turned = matrix_to_rotvec(rotation(trace[-1]) @ rotation(first).T)
    cosine = float(turned @ (torque / np.linalg.norm(torque)) / np.linalg.norm(turned))
    assert cosine > 0.95, f"tool turned by {np.round(turned, 4)} rad under torque {torque} Nm"
    # Force mode turns the tool about the TCP: the TCP itself stays put.
    assert np.linalg.norm(position(trace[-1]) - position(first)) < 0.003


def test_a_torque_that_would_tilt_the_tool_past_the_cone_is_stopped_at_its_edge(follower) -> None:
    """A steady 1 Nm about +x would turn the tool over; the safety layer's cone holds its axis within
    `max_tilt_rad` (here 0.3 rad) of pointing down, give or take the wall's compliance."""
    limits = SafetyLimits(max_tilt_rad=0.3)
    robot = follower(seed=0, safety=limits)
    trace = hold(robot, (0.0, 0.0, 0.0, 1.0, 0.0, 0.0), 3.0)
    tilts = [float(np.arccos(np.clip(-rotation(o)[2, 2], -1.0, 1.0))) for o in trace]
    assert max(tilts) > 0.25, f"the torque did not tilt the tool towards the cone ({max(tilts):.3f} rad)"
    assert max(tilts) < 0.3 + 0.1, f"the tool tilted to {max(tilts):.3f} rad past the 0.3 rad cone"


def test_pressing_past_the_measured_contact_force_limit_stops_force_mode(follower) -> None:
    """Pressing the table with 15 N against a 10 N contact-force limit: once the measured force has stayed over
    it for 10 ms, force mode stops with an error that names the limit, the arm comes to rest, and every later
    command is refused with that error."""
    robot = follower(seed=0, safety=SafetyLimits(max_contact_force_n=10.0))
    move_over_free_table(robot)
    with pytest.raises(ContactForceLimitError, match="above 10 N") as stop:
        for _ in range(300):  # 6 s: down 0.11 m at 0.1 m/s, then the press
            robot.send_action(action((0.0, 0.0, -15.0, 0.0, 0.0, 0.0)))
    with pytest.raises(ContactForceLimitError):
        robot.send_action(action())
    assert "force mode stopped" in str(stop.value)


def test_a_sideways_push_at_the_tool_tip_reads_no_torque_about_the_tcp(follower) -> None:
    """The peg tip pressed on the table (10 N) and pushed sideways (3 N), friction holding it: the contact is at
    the TCP, and force mode regulates the torque about the TCP to the commanded zero, so the F/T observation shows
    the 3 N with no torque. Read about the flange, as an e-Series reports `actual_TCP_force`, the same force
    would carry 0.165 m x 3 N = 0.5 Nm: the real driver must move it to the TCP."""
    robot = follower(seed=0)
    move_over_free_table(robot)
    for _ in range(200):
        robot.send_action(action((0.0, 0.0, -10.0, 0.0, 0.0, 0.0)))
        if robot.get_observation()["ft.fz"] < -5.0:
            break
    hold(robot, (3.0, 0.0, -10.0, 0.0, 0.0, 0.0), 1.5)
    window = hold(robot, (3.0, 0.0, -10.0, 0.0, 0.0, 0.0), 0.5)
    fx = np.mean([o["ft.fx"] for o in window])
    torque = np.mean([[o["ft.tx"], o["ft.ty"]] for o in window], axis=0)
    assert fx == pytest.approx(3.0, abs=0.5), f"ft.fx {fx:.2f} N under a 3 N sideways push on the table"
    assert np.abs(torque).max() < 0.1, f"torque {torque} Nm about the TCP for a push at the tip"
