"""The MuJoCo world of the twin: the UR5e with gripper and F/T sensor in a task scene, stepped at 500 Hz.

`Ur5eTwin` owns the model and data and knows how to measure (TCP pose, twist, payload-compensated wrench),
how to run one force-mode cycle and how to render the cameras. It holds no policy or safety logic: the follower
arm backend decides what wrench each cycle commands.
"""

import atexit
import logging
import threading
import weakref
from collections.abc import Callable

import mujoco
import numpy as np

from wrench_act.features import CAMERA_NAMES
from wrench_act.sim.background_renderer import BackgroundRenderer
from wrench_act.sim.config_twin import TwinConfig
from wrench_act.sim.force_mode_controller import ForceModeController
from wrench_act.sim.tasks import Task, make_task
from wrench_act.spatial import cross3, matrix_to_rotvec, transport_wrench

logger = logging.getLogger(__name__)

ARM_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
ARM_ACTUATORS = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
CAMERAS = ("top", "side", "wrist")
# The goal points a person locates by eye and can lose from view: `goal()` adds where each is in the wrist camera's
# image, and where it is in the nominal scene (before the task's randomisation), what a person assumes while it is
# out of view.
VIEWED_GOALS = ("place",)
GRAVITY_M_S2 = np.array([0.0, 0.0, -9.81])


class Ur5eTwin:
    """One simulated follower UR5e in the scene of `config.task`."""

    # mj_objectVelocity returns (angular, linear); our twists are (linear, angular).
    _LIN_ANG = np.array([3, 4, 5, 0, 1, 2])

    def __init__(self, config: TwinConfig, task: Task | None = None) -> None:
        self.config = config
        self.task = task or make_task(config.task)
        self.model = self.task.build_model()
        self.model.opt.timestep = config.physics.inner_period_s
        self.data = mujoco.MjData(self.model)
        self._bind()
        self.force_mode = ForceModeController(
            config.force_mode, config.physics.admittance, config.physics.inner_period_s
        )
        self._renderer: mujoco.Renderer | None = None
        self._background: BackgroundRenderer | None = None
        self._rng = np.random.default_rng(config.seed)
        self.scene_seed: int | None = config.seed  # the seed the current scene was drawn from
        self.episode_index = -1
        self.time_s = 0.0

    def _bind(self) -> None:
        m = self.model
        self._joint_ids = np.array([m.joint(j).id for j in ARM_JOINTS])
        self._qpos_adr = m.jnt_qposadr[self._joint_ids]
        self._dof_adr = m.jnt_dofadr[self._joint_ids]
        self._act_ids = np.array([m.actuator(a).id for a in ARM_ACTUATORS])
        self._q_lo, self._q_hi = m.jnt_range[self._joint_ids, 0].copy(), m.jnt_range[self._joint_ids, 1].copy()
        for act, kp, kv in zip(self._act_ids, self.config.physics.servo_kp, self.config.physics.servo_kv, strict=True):
            m.actuator_gainprm[act, 0] = kp
            m.actuator_biasprm[act, :3] = (0.0, -kp, -kv)
        self._kv_over_kp = np.asarray(self.config.physics.servo_kv) / np.asarray(self.config.physics.servo_kp)
        for act in self._act_ids:
            m.actuator_ctrllimited[act] = 0  # the setpoint carries the feed-forward; joint limits bound q_ref
        self._tcp_id = m.site("tcp").id
        self._ft_site_id = m.site("ft_sensor").id
        self._gripper_body_id = m.body("gripper_base").id
        self._gripper_act_id = m.actuator("gripper").id
        self._gripper_range = m.actuator_ctrlrange[self._gripper_act_id].copy()
        self._finger_qpos_adr = m.jnt_qposadr[m.joint("left_finger_joint").id]
        self._finger_range = m.jnt_range[m.joint("left_finger_joint").id].copy()
        self._ft_force_adr = m.sensor_adr[m.sensor("ft_force").id]
        self._ft_torque_adr = m.sensor_adr[m.sensor("ft_torque").id]
        self._home_key_id = m.key("home").id
        self._jac = np.zeros((6, m.nv))  # rows: linear (3), angular (3)
        self._jac_q: np.ndarray | None = None
        self._jac_refresh_rad = self.config.physics.admittance.jacobian_refresh_rad
        dofs = self._dof_adr
        contiguous = np.array_equal(dofs, np.arange(dofs[0], dofs[0] + 6))
        self._arm_dofs = slice(int(dofs[0]), int(dofs[0]) + 6) if contiguous else dofs
        self._twist_buf = np.zeros(6)
        phys = self.config.physics
        self._ft_noise_scale = np.array([phys.ft_noise_force_n] * 3 + [phys.ft_noise_torque_nm] * 3)
        self.task.bind(m)
        nominal = mujoco.MjData(m)  # the model is not randomised yet: the scene as drawn in its file
        mujoco.mj_resetDataKeyframe(m, nominal, self._home_key_id)
        mujoco.mj_forward(m, nominal)
        self._nominal_goal = self.task.goal(m, nominal)

    # ----------------------------------------------------------------------------------------------- episodes
    def reset(self, seed: int | None = None) -> None:
        """Start a new episode: home pose, objects randomised by the task, force mode re-entered at rest."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self.scene_seed = seed  # None: the scene continued the previous episode's random stream
        self.episode_index += 1
        mujoco.mj_resetDataKeyframe(self.model, self.data, self._home_key_id)
        self.task.randomize(self.model, self.data, self._rng)
        mujoco.mj_forward(self.model, self.data)
        self.q_ref = self.data.qpos[self._qpos_adr].copy()
        self.data.ctrl[self._act_ids] = self.q_ref
        self._gripper_ctrl = float(self.data.ctrl[self._gripper_act_id])
        self._calibrate_payload()
        self.force_mode.reset()
        self._jac_q = None
        self.measured_wrench = np.zeros(6)
        # zero_ftsensor's offset (N, Nm), held in the sensor frame about its origin as the real sensor's is, so that
        # an error it absorbed (a wrong payload) turns with the tool. The twin's own sensor needs none.
        self._ft_bias_sensor = np.zeros(6)
        self._ft_drift_sensor = np.zeros(3)  # the sensor's own offset (N, sensor frame): temperature drift
        # Entering force mode at rest: let the servos, the weld and the F/T reading settle before time zero.
        zero = np.zeros(6)
        for _ in range(round(self.config.physics.settle_time_s / self.model.opt.timestep)):
            self.step(lambda *_: zero)
        self.force_mode.reset()
        self.time_s = 0.0

    def _calibrate_payload(self) -> None:
        """Payload mass (kg) and CoG in the sensor frame (m): gripper assembly plus the object held by the weld.

        This is what a user enters on the pendant; force mode drifts if it is wrong.
        """
        m, d = self.model, self.data
        bodies = [self._gripper_body_id] + [
            b for b in range(m.nbody) if self._in_subtree(b, self._gripper_body_id) and b != self._gripper_body_id
        ]
        bodies += list(self._welded_bodies())
        masses = np.array([m.body_mass[b] for b in bodies])
        coms = np.array([d.xipos[b] for b in bodies])
        self.payload_mass_kg = float(masses.sum())
        com_world = (masses[:, None] * coms).sum(axis=0) / self.payload_mass_kg
        r_site = d.site_xmat[self._ft_site_id].reshape(3, 3)
        self._payload_cog_sensor = r_site.T @ (com_world - d.site_xpos[self._ft_site_id])

    def lean_on_tool(self, force_base_n: np.ndarray) -> None:
        """A constant external force (3,) (N, base frame) on the gripper from now on (a hand leaning on it, a
        caught part); zeros removes it. The F/T sensor measures it like any load."""
        self.data.xfrc_applied[self._gripper_body_id, :3] = np.asarray(force_base_n, dtype=float)

    def drift_ft_sensor(self, force_sensor_n: np.ndarray) -> None:
        """The F/T sensor's reading drifts by this force (3,) (N, sensor frame) from now on, as the e-Series
        sensor does with temperature; zero_ft_sensor() absorbs it. Zeros removes it."""
        self._ft_drift_sensor = np.asarray(force_sensor_n, dtype=float).copy()

    def set_payload(self, mass_kg: float, cog_in_sensor_m: np.ndarray | None) -> None:
        """The payload the controller was told (a pendant entry, setPayload): what `tcp_wrench` compensates. The
        bodies' own masses stay what physics moves, so a wrong entry reads as a force that turns with the tool."""
        self.payload_mass_kg = float(mass_kg)
        if cog_in_sensor_m is not None:
            self._payload_cog_sensor = np.asarray(cog_in_sensor_m, dtype=float).copy()

    def _in_subtree(self, body: int, root: int) -> bool:
        while body != 0:
            if body == root:
                return True
            body = self.model.body_parentid[body]
        return False

    def _welded_bodies(self) -> set[int]:
        """Free bodies rigidly held by an active weld to the gripper (the operator-held grasp)."""
        m, held = self.model, set()
        for e in range(m.neq):
            if m.eq_type[e] == mujoco.mjtEq.mjEQ_WELD and self.data.eq_active[e]:
                b1, b2 = m.eq_obj1id[e], m.eq_obj2id[e]
                if b1 == self._gripper_body_id:
                    held.add(int(b2))
                elif b2 == self._gripper_body_id:
                    held.add(int(b1))
        return held

    # ------------------------------------------------------------------------------------------- measurement
    def tcp_pose_matrix(self) -> tuple[np.ndarray, np.ndarray]:
        """TCP position (3,) m and rotation (3, 3) in the base frame."""
        return self.data.site_xpos[self._tcp_id], self.data.site_xmat[self._tcp_id].reshape(3, 3)

    def ft_sensor_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """F/T sensor origin (3,) m and frame rotation (3, 3) in the base frame."""
        d = self.data
        return d.site_xpos[self._ft_site_id].copy(), d.site_xmat[self._ft_site_id].reshape(3, 3).copy()

    def disable_contacts(self) -> None:
        """No geom collides any more (a leader arm in free space, mirroring a follower that touches things)."""
        self.model.geom_contype[:] = 0
        self.model.geom_conaffinity[:] = 0

    def tcp_pose(self) -> np.ndarray:
        """TCP pose (6,): position (m) and canonical rotation vector (rad), base frame."""
        pos, rot = self.tcp_pose_matrix()
        return np.concatenate([pos, matrix_to_rotvec(rot)])

    def tcp_twist(self) -> np.ndarray:
        """TCP twist (6,): linear (m/s) and angular (rad/s) velocity of the TCP point, base frame."""
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._tcp_id, self._twist_buf, 0)
        return self._twist_buf[self._LIN_ANG]

    def tcp_wrench(self, noise: bool = True) -> np.ndarray:
        """Payload-compensated F/T reading moved to the TCP, base frame (N, Nm): what the tool applies to the world.

        The sensor measures what the flange exerts on the gripper; removing the payload's weight leaves the
        reaction of every contact on the tool, which equals the wrench the tool applies to its environment.
        """
        d = self.data
        r_site = d.site_xmat[self._ft_site_id].reshape(3, 3)
        p_site = d.site_xpos[self._ft_site_id]
        force = r_site @ (d.sensordata[self._ft_force_adr : self._ft_force_adr + 3] + self._ft_drift_sensor)
        torque = r_site @ d.sensordata[self._ft_torque_adr : self._ft_torque_adr + 3]
        weight = self.payload_mass_kg * GRAVITY_M_S2
        force = force + weight
        torque = torque + cross3(r_site @ self._payload_cog_sensor, weight)
        wrench = transport_wrench(np.concatenate([force, torque]), p_site, d.site_xpos[self._tcp_id])
        if noise:
            wrench += self._ft_noise_scale * self._rng.standard_normal(6)
        return wrench

    def gripper_pos(self) -> float:
        """Finger closure, 0 open .. 1 closed."""
        lo, hi = self._finger_range
        return float(np.clip((self.data.qpos[self._finger_qpos_adr] - lo) / (hi - lo), 0.0, 1.0))

    def set_gripper(self, gripper_pos: float) -> None:
        """Command the fingers: 0 open .. 1 closed."""
        lo, hi = self._gripper_range
        self._gripper_ctrl = lo + float(np.clip(gripper_pos, 0.0, 1.0)) * (hi - lo)

    # --------------------------------------------------------------------------------------------- stepping
    def step(self, wrench_for_cycle: Callable[[float, np.ndarray, np.ndarray, np.ndarray], np.ndarray]) -> None:
        """One 2 ms force-mode cycle; `wrench_for_cycle(time_s, tcp_pos (3,), tcp_rot (3, 3), tcp_twist (6,))` gives
        the target wrench (base frame at the TCP)."""
        mujoco.mj_step1(self.model, self.data)
        pos, rot = self.tcp_pose_matrix()
        target = wrench_for_cycle(self.time_s, pos, rot, self.tcp_twist())
        self.measured_wrench = self.tcp_wrench() - self.ft_bias
        self._finish_step(self.force_mode.update(target, self.measured_wrench))

    def step_twist(self, reference_twist: np.ndarray) -> None:
        """One 2 ms cycle of position control: the joints track a reference TCP twist (6,) (m/s, rad/s, base frame),
        as movel, servoj and speedl do on the controller. The F/T reading is still measured."""
        mujoco.mj_step1(self.model, self.data)
        self.measured_wrench = self.tcp_wrench() - self.ft_bias
        self._finish_step(np.asarray(reference_twist, dtype=float))

    def _finish_step(self, v_ref: np.ndarray) -> None:
        m, d = self.model, self.data
        q = d.qpos[self._qpos_adr]
        if self._jac_q is None or np.abs(q - self._jac_q).max() > self._jac_refresh_rad:
            mujoco.mj_jacSite(m, d, self._jac[:3], self._jac[3:], self._tcp_id)
            self._jac_inv = self.force_mode.dls_inverse(self._jac[:, self._arm_dofs])
            self._jac_q = q.copy()
        qd_ref = self._jac_inv @ v_ref
        self.q_ref = np.minimum(np.maximum(self.q_ref + qd_ref * m.opt.timestep, self._q_lo), self._q_hi)
        # The servo tracks q_ref and qd_ref: kp (q_ref - q) + kv (qd_ref - qd) = kp (q_ref + kv/kp qd_ref - q) - kv qd,
        # so the velocity feed-forward rides in the setpoint and stays inside the joint torque limits.
        d.ctrl[self._act_ids] = self.q_ref + self._kv_over_kp * qd_ref
        d.ctrl[self._gripper_act_id] = self._gripper_ctrl
        # The UR controller compensates gravity and Coriolis forces.
        d.qfrc_applied[self._arm_dofs] = d.qfrc_bias[self._arm_dofs]
        mujoco.mj_step2(m, d)
        self.task.update(m, d)
        self.time_s += m.opt.timestep

    def zero_ft_sensor(self) -> None:
        """zero_ftsensor(): later readings subtract the current (noise-free) payload-compensated one, held in the
        sensor frame."""
        d = self.data
        r_site, p_site = d.site_xmat[self._ft_site_id].reshape(3, 3), d.site_xpos[self._ft_site_id]
        at_sensor = transport_wrench(self.tcp_wrench(noise=False), d.site_xpos[self._tcp_id], p_site)
        self._ft_bias_sensor = np.concatenate([r_site.T @ at_sensor[:3], r_site.T @ at_sensor[3:]])

    @property
    def ft_bias(self) -> np.ndarray:
        """The zero_ftsensor offset (6,) as it reads now: base frame at the TCP (N, Nm)."""
        b = self._ft_bias_sensor
        if not b.any():  # never zeroed (the twin's own follower): nothing to turn, in the 500 Hz step
            return b
        d = self.data
        r_site, p_site = d.site_xmat[self._ft_site_id].reshape(3, 3), d.site_xpos[self._ft_site_id]
        at_sensor = np.concatenate([r_site @ b[:3], r_site @ b[3:]])
        return transport_wrench(at_sensor, p_site, d.site_xpos[self._tcp_id])

    def joint_positions(self) -> np.ndarray:
        """The six arm joint angles (rad)."""
        return self.data.qpos[self._qpos_adr].copy()

    def joint_range_rad(self) -> tuple[np.ndarray, np.ndarray]:
        """The six arm joints' lower and upper position limits in the model (rad)."""
        return self._q_lo.copy(), self._q_hi.copy()

    def joint_velocities(self) -> np.ndarray:
        """The six arm joint velocities (rad/s)."""
        return self.data.qvel[self._dof_adr].copy()

    def forward(self) -> None:
        """Recompute poses and velocities (for observation and rendering) for the current state.

        Forces are not recomputed: the F/T reading is the one the force-mode loop measured last cycle
        (`measured_wrench`), as on the robot. A full mj_forward here would pair the new joint angles with the
        previous cycle's servo command and fake a force spike.
        """
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_camlight(m, d)
        mujoco.mj_comVel(m, d)

    def is_success(self) -> bool:
        return self.task.is_success(self.model, self.data)

    def goal(self) -> dict[str, np.ndarray]:
        """The task's goal points (m, base frame); for each of `VIEWED_GOALS` the task has, also `<name>_prior`, its
        position in the nominal scene, and `<name>_in_wrist`, where the wrist camera sees it (`view_coordinates`)."""
        goal = self.task.goal(self.model, self.data)
        for name in VIEWED_GOALS:
            if name in goal:
                goal[f"{name}_prior"] = self._nominal_goal[name].copy()
                goal[f"{name}_in_wrist"] = self.view_coordinates("wrist", goal[name])
        return goal

    def view_coordinates(self, camera: str, point_m: np.ndarray) -> np.ndarray:
        """Where a base-frame point appears in a camera's image: (right, up) in units of half the image height
        (+-1 at its top and bottom edges; the side edges are at +-width/height), and its depth along the view axis
        (m; negative behind the camera)."""
        camera_id = self.model.camera(camera).id
        rotation = self.data.cam_xmat[camera_id].reshape(3, 3)
        in_camera = rotation.T @ (np.asarray(point_m, dtype=float) - self.data.cam_xpos[camera_id])
        depth_m = -in_camera[2]  # a MuJoCo camera looks along its -z
        half_height = np.tan(np.deg2rad(self.model.cam_fovy[camera_id]) / 2.0) * max(abs(depth_m), 1e-9)
        return np.array([in_camera[0] / half_height, in_camera[1] / half_height, depth_m])

    def outcome(self) -> dict[str, float]:
        return self.task.outcome(self.model, self.data)

    # -------------------------------------------------------------------------------------------- rendering
    def render(self, camera: str) -> np.ndarray:
        """RGB image (H, W, 3) uint8 from one of the scene cameras: of the current state, or with
        `physics.render_in_background` of the previous observation's state (see `background_renderer`)."""
        if self.config.physics.render_in_background:
            if self._background is None:
                self._background = BackgroundRenderer(
                    self.model, self.config.image_height, self.config.image_width, CAMERA_NAMES
                )
            return self._background.frames(self.data, (self.episode_index, self.time_s))[camera]
        if self._renderer is None:
            _free_orphaned_renderers()
            self._renderer = mujoco.Renderer(self.model, self.config.image_height, self.config.image_width)
            # Freed by `close()`; a twin that is garbage-collected unclosed hands its renderer to the orphans, freed
            # at the next render, close or exit. Both run before MuJoCo's own exit hook terminates EGL (atexit runs
            # the last-registered first).
            self._renderer_finalizer = weakref.finalize(self, _orphan_renderer, self._renderer)
            self._renderer_finalizer.atexit = False
            ref = weakref.ref(self)
            atexit.register(lambda: ref() is not None and ref().close())
            _register_orphan_exit_hook()
        self._renderer.update_scene(self.data, camera=camera)
        return self._renderer.render()

    def close(self) -> None:
        if self._background is not None:
            self._background.close()
            self._background = None
        if self._renderer is not None:
            self._renderer_finalizer.detach()
            _free_renderer(self._renderer)
            self._renderer = None
        _free_orphaned_renderers()


# Renderers of twins collected unclosed. The garbage collector runs finalizers in whichever thread allocates at the
# time, in the middle of unrelated code, with another twin's GL context current or in the middle of a collection
# whose order frees a renderer's GL context before its MuJoCo context: a GL call there can crash the process.
# They are freed from an ordinary call instead.
_orphaned_renderers: list[mujoco.Renderer] = []
_orphans_lock = threading.Lock()
_orphan_exit_hook_registered = False


def _orphan_renderer(renderer: mujoco.Renderer) -> None:
    with _orphans_lock:
        _orphaned_renderers.append(renderer)


def _free_orphaned_renderers() -> None:
    with _orphans_lock:
        pending = _orphaned_renderers[:]
        _orphaned_renderers.clear()
    for renderer in pending:
        try:
            _free_renderer(renderer)
        except RuntimeError as exc:  # its context is current in a thread that still runs: leave it to exit
            logger.debug("a collected twin's renderer cannot be freed from this thread yet: %s", exc)
            _orphan_renderer(renderer)


def _register_orphan_exit_hook() -> None:
    """Once, after MuJoCo's EGL module has registered its own exit hook, so that ours runs before it."""
    global _orphan_exit_hook_registered
    if not _orphan_exit_hook_registered:
        atexit.register(_free_orphaned_renderers)
        _orphan_exit_hook_registered = True


def _free_renderer(renderer: mujoco.Renderer) -> None:
    """Free a renderer with its own GL context current. `mujoco.Renderer.close` frees the MuJoCo GL context in
    whatever context is current: with several twins in one process that is another twin's (or none, in the
    garbage collector), which corrupted that context or crashed the process (a segfault while collecting garbage
    in one CI rehearsal)."""
    gl_context = getattr(renderer, "_gl_context", None)
    if gl_context is not None:
        gl_context.make_current()
    renderer.close()
