"""Checks of the MuJoCo model files: UR5e kinematics, gripper mass, F/T sign, stepping, hole fit, cameras."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from pathlib import Path

import mujoco
import numpy as np
import pytest

from wrench_act.package_files import ASSETS_DIR

ROBOT_XML = ASSETS_DIR / "ur5e_gripper.xml"
SCENE_XML = ASSETS_DIR / "scene_peg_insertion.xml"

# Universal Robots, "DH parameters for calculations of kinematics and dynamics", UR5e row.
DH_D = [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996]
DH_A = [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0]
DH_ALPHA = [np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0]
ARM_JOINTS = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]
GRAVITY = 9.81


def dh_forward_kinematics(q: np.ndarray) -> np.ndarray:
    """T01 T12 ... T56 (4 x 4) with T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)."""
    t = np.eye(4)
    for qi, d, a, alpha in zip(q, DH_D, DH_A, DH_ALPHA, strict=True):
        ct, st, ca, sa = np.cos(qi), np.sin(qi), np.cos(alpha), np.sin(alpha)
        t = t @ np.array(
            [
                [ct, -st * ca, st * sa, a * ct],
                [st, ct * ca, -ct * sa, a * st],
                [0.0, sa, ca, d],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
    return t


@pytest.fixture(scope="module")
def scene() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(SCENE_XML))


def _home_data(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    return data


def _pose(data: mujoco.MjData, body: int) -> tuple[np.ndarray, np.ndarray]:
    return data.xpos[body].copy(), data.xmat[body].reshape(3, 3).copy()


def _peg_in_gripper_frame(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    p_g, r_g = _pose(data, model.body("gripper_base").id)
    p_p, _ = _pose(data, model.body("peg").id)
    return r_g.T @ (p_p - p_g)


def _task_model(task: str) -> mujoco.MjModel:
    """The compiled scene a twin task runs (its scene file, edited by the task's geometry parameters)."""
    from wrench_act.sim.tasks import TASKS

    return TASKS[task]().build_model()


def _all_task_names() -> list[str]:
    from wrench_act.sim.tasks import TASKS

    return sorted(TASKS)


def test_every_scene_file_is_the_scene_of_a_task() -> None:
    from wrench_act.sim.tasks import TASKS

    used = {Path(TASKS[name]().scene_path).name for name in TASKS}
    assert used == {p.name for p in ASSETS_DIR.glob("scene_*.xml")}


@pytest.mark.parametrize("xml", [ROBOT_XML, *_all_task_names()])
def test_flange_pose_matches_ur5e_dh_forward_kinematics(xml: Path | str) -> None:
    """In the bare arm and in every task's scene, the flange is where UR's published DH parameters put it."""
    model = mujoco.MjModel.from_xml_path(str(xml)) if isinstance(xml, Path) else _task_model(xml)
    data = mujoco.MjData(model)
    qadr = [model.joint(name).qposadr[0] for name in ARM_JOINTS]
    site = model.site("attachment_site").id
    base = model.body("base_link").id
    rng = np.random.default_rng(1234)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 6)
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        p_b, r_b = _pose(data, base)
        pos = r_b.T @ (data.site_xpos[site] - p_b)
        rot = r_b.T @ data.site_xmat[site].reshape(3, 3)
        expected = dh_forward_kinematics(q)
        np.testing.assert_allclose(pos, expected[:3, 3], rtol=0, atol=1e-9)
        np.testing.assert_allclose(rot, expected[:3, :3], rtol=0, atol=1e-9)


def test_gripper_assembly_weighs_about_one_kg(scene: mujoco.MjModel) -> None:
    mass = scene.body_subtreemass[scene.body("gripper_base").id]
    # The peg is a free body of the world, held by the weld; it is not in gripper_base's subtree.
    assert scene.body_parentid[scene.body("peg").id] == 0
    assert 0.9 <= mass <= 1.1


def test_tcp_offset_and_home_keyframe(scene: mujoco.MjModel) -> None:
    data = _home_data(scene)
    flange = scene.site("attachment_site").id
    tcp = scene.site("tcp").id
    r_f = data.site_xmat[flange].reshape(3, 3)
    r_t = data.site_xmat[tcp].reshape(3, 3)
    offset = r_f.T @ (data.site_xpos[tcp] - data.site_xpos[flange])
    np.testing.assert_allclose(offset[:2], 0.0, atol=1e-12)
    assert 0.16 <= offset[2] <= 0.18
    np.testing.assert_allclose(r_t, r_f, atol=1e-12)
    # Home: tool z straight down, tcp above the nominal hole, ctrl = qpos, peg where the weld holds it.
    np.testing.assert_allclose(r_t[:, 2], [0.0, 0.0, -1.0], atol=1e-8)
    np.testing.assert_allclose(data.site_xpos[tcp], [0.45, 0.0, 0.15], atol=1e-6)
    qadr = [scene.joint(name).qposadr[0] for name in ARM_JOINTS]
    np.testing.assert_allclose(data.ctrl[:6], data.qpos[qadr], atol=1e-12)
    np.testing.assert_allclose(data.ctrl[6], data.qpos[scene.joint("left_finger_joint").qposadr[0]])
    weld = scene.eq("peg_grasp")
    np.testing.assert_allclose(_peg_in_gripper_frame(scene, data), scene.eq_data[weld.id][3:6], atol=1e-8)
    tip = data.site_xpos[scene.site("peg_tip").id]
    assert abs(np.dot(tip - data.site_xpos[tcp], r_t[:, 2]) - 0.04) < 0.005


def test_hanging_gripper_ft_reads_its_weight(scene: mujoco.MjModel) -> None:
    model = scene
    data = _home_data(model)
    for _ in range(int(1.0 / model.opt.timestep)):  # servos hold the home ctrl; let the arm settle
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    mujoco.mj_rnePostConstraint(model, data)
    site = model.site("ft_sensor").id
    force_world = data.site_xmat[site].reshape(3, 3) @ data.sensor("ft_force").data
    mass = model.body_subtreemass[model.body("gripper_base").id] + model.body_mass[model.body("peg").id]
    weight = mass * GRAVITY
    assert abs(model.opt.gravity[2] + GRAVITY) < 1e-9
    # Sign convention: the flange holds the gripper (and the welded peg) up, the reading points up.
    assert abs(force_world[2] - weight) < 0.02 * weight
    assert np.linalg.norm(force_world[:2]) < 0.02 * weight


@pytest.mark.parametrize("task", _all_task_names())
def test_every_task_scene_rests_in_force_mode_holding_zero_wrench(task: str) -> None:
    """In every task's scene, the follower at home in force mode with a zero wrench target (payload compensated)
    stays where it is: one simulated second moves the TCP by less than a millimetre, the F/T reads no contact, and
    MuJoCo reports no solver warning."""
    from wrench_act.backends import make_follower_backend
    from wrench_act.follower_settings import FollowerSettings

    arm, _ = make_follower_backend("twin", FollowerSettings(task=task, camera_height=16, camera_width=16))
    arm.connect()
    try:
        start = arm.read_state().tcp_pose
        for _ in range(50):
            arm.command_wrench(np.zeros(6), 1.0)
        state = arm.read_state()
        assert np.linalg.norm(state.tcp_pose[:3] - start[:3]) < 1e-3
        assert np.linalg.norm(state.tcp_wrench[:3]) < 0.5
        assert all(w.number == 0 for w in arm.twin.data.warning), [w.number for w in arm.twin.data.warning]
    finally:
        arm.disconnect()


@pytest.mark.parametrize("task", _all_task_names())
def test_every_task_scene_has_the_one_kg_gripper_and_renders_its_three_cameras(task: str) -> None:
    model = _task_model(task)
    assert 0.9 <= model.body_subtreemass[model.body("gripper_base").id] <= 1.1
    data = _home_data(model)
    with mujoco.Renderer(model, height=96, width=128) as renderer:
        for cam in ("top", "side", "wrist"):
            renderer.update_scene(data, camera=cam)
            image = renderer.render()
            assert image.shape == (96, 128, 3) and image.std() > 5.0, cam


def test_scene_steps_without_warnings(scene: mujoco.MjModel) -> None:
    model = scene
    data = _home_data(model)
    rel0 = _peg_in_gripper_frame(model, data)
    ctrl = data.ctrl.copy()
    for _ in range(int(1.0 / model.opt.timestep)):
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning), [w.number for w in data.warning]
    assert np.all(np.isfinite(data.qpos))
    assert np.linalg.norm(_peg_in_gripper_frame(model, data) - rel0) < 1e-3


def _box(m: mujoco.MjModel, name: str) -> tuple[np.ndarray, np.ndarray]:
    g = m.geom(name)
    assert g.type[0] == mujoco.mjtGeom.mjGEOM_BOX
    return m.geom_pos[g.id].copy(), m.geom_size[g.id].copy()


def _hole_clearances_m(m: mujoco.MjModel) -> np.ndarray:
    """Hole width minus peg width along the block's x and y axes (m), from the compiled wall boxes."""
    (p_px, s_px), (p_nx, s_nx) = _box(m, "hole_wall_px"), _box(m, "hole_wall_nx")
    (p_py, s_py), (p_ny, s_ny) = _box(m, "hole_wall_py"), _box(m, "hole_wall_ny")
    gap_x = (p_px[0] - s_px[0]) - (p_nx[0] + s_nx[0])
    gap_y = (p_py[1] - s_py[1]) - (p_ny[1] + s_ny[1])
    _, s_peg = _box(m, "peg")
    return np.array([gap_x, gap_y]) - 2 * s_peg[:2]


def test_set_hole_clearance_changes_only_the_gap_around_the_peg() -> None:
    from wrench_act.sim.tasks.peg_insertion import PegInsertion, PegInsertionParams

    wide = PegInsertion(PegInsertionParams(clearance_m=0.0003)).build_model()
    np.testing.assert_allclose(_hole_clearances_m(wide), [0.0003, 0.0003], atol=1e-12)
    for m in (wide, PegInsertion().build_model()):
        (p_px, s_px), (p_ny, s_ny) = _box(m, "hole_wall_px"), _box(m, "hole_wall_ny")
        assert abs(p_px[0] + s_px[0] - 0.04) < 1e-12 and abs(p_ny[1] - s_ny[1] + 0.04) < 1e-12  # outer faces
        assert abs(s_px[1] - 0.04) < 1e-12 and abs(s_px[2] - 0.015) < 1e-12


def test_peg_fits_hole_with_a_twentieth_of_a_millimetre_clearance(scene: mujoco.MjModel) -> None:
    m = scene
    np.testing.assert_allclose(_hole_clearances_m(m), [0.00005, 0.00005], atol=1e-12)
    # Hole depth 0.03 m from hole_top to hole_bottom; the floor's top face is the hole bottom.
    top = m.site_pos[m.site("hole_top").id]
    bottom = m.site_pos[m.site("hole_bottom").id]
    assert abs(top[2] - bottom[2] - 0.03) < 1e-12
    p_floor, s_floor = _box(m, "hole_floor")
    (p_px, s_px), (_, s_peg) = _box(m, "hole_wall_px"), _box(m, "peg")
    assert abs(p_floor[2] + s_floor[2] - bottom[2]) < 1e-12
    assert abs(p_px[2] + s_px[2] - top[2]) < 1e-12
    # The peg is longer than the hole is deep and its tip site is on its end face.
    assert 2 * s_peg[2] > 0.03
    np.testing.assert_allclose(np.abs(m.site_pos[m.site("peg_tip").id]), [0.0, 0.0, s_peg[2]])


def test_three_cameras_render(scene: mujoco.MjModel) -> None:
    data = _home_data(scene)
    try:
        renderer = mujoco.Renderer(scene, height=96, width=128)
    except Exception as exc:  # no OpenGL backend on this machine
        pytest.skip(f"no OpenGL context (MUJOCO_GL={os.environ.get('MUJOCO_GL')}): {exc}")
    try:
        for cam in ("top", "side", "wrist"):
            renderer.update_scene(data, camera=cam)
            img = renderer.render()
            assert img.shape == (96, 128, 3)
            assert img.std() > 5.0, cam
    finally:
        renderer.close()


def test_closing_one_twin_leaves_another_twin_s_camera_images_intact() -> None:
    """`mujoco.Renderer.close` frees its GL resources in whatever GL context is current; closing one twin while
    another twin's context was current corrupted that twin's images (and crashed the garbage collector once)."""
    from wrench_act.sim.config_twin import TwinConfig
    from wrench_act.sim.twin import Ur5eTwin

    keep = Ur5eTwin(TwinConfig(image_height=48, image_width=64))
    keep.reset(0)
    before = keep.render("top")
    for _ in range(3):
        other = Ur5eTwin(TwinConfig(image_height=48, image_width=64))
        other.reset(0)
        other.render("top")
        other.close()
    after = keep.render("top")
    keep.close()

    np.testing.assert_array_equal(before, after)


def test_a_garbage_collected_twin_frees_its_renderer_at_the_next_render_not_inside_the_collector() -> None:
    """The collector runs finalizers wherever it happens to run, with whatever GL context current: a twin collected
    unclosed only hands its renderer over there, and the next render frees it with its own context current."""
    import gc

    from wrench_act.sim import twin as twin_module
    from wrench_act.sim.config_twin import TwinConfig
    from wrench_act.sim.twin import Ur5eTwin

    keep = Ur5eTwin(TwinConfig(image_height=48, image_width=64))
    keep.reset(0)
    before = keep.render("top")
    lost = Ur5eTwin(TwinConfig(image_height=48, image_width=64))
    lost.reset(0)
    lost.render("top")
    renderer = lost._renderer
    lost.cycle = lost  # only the cycle collector can free it
    del lost
    gc.collect()

    assert any(r is renderer for r in twin_module._orphaned_renderers), "handed over, not freed inside the collector"
    assert renderer._mjr_context is not None
    after = Ur5eTwin(TwinConfig(image_height=48, image_width=64))
    after.reset(0)
    after.render("top")  # a new renderer: the orphans are freed first
    assert renderer._mjr_context is None and renderer._gl_context is None
    assert not any(r is renderer for r in twin_module._orphaned_renderers)
    np.testing.assert_array_equal(before, keep.render("top"))
    after.close()
    keep.close()


@pytest.mark.parametrize("seed", [0, 2])
def test_the_wrist_view_coordinates_of_the_clip_plate_land_on_its_yellow_pixels(seed: int) -> None:
    """`Ur5eTwin.view_coordinates` is where the renderer draws a point: the fuse rail's yellow clip plate, in view of
    the wrist camera at home, shows within 3 pixels of its top face's centre projected into the 96 x 128 image."""
    from wrench_act.sim.config_twin import TwinConfig
    from wrench_act.sim.twin import Ur5eTwin

    twin = Ur5eTwin(TwinConfig(task="fuse_clipping", image_height=96, image_width=128))
    try:
        twin.reset(seed)
        image = twin.render("wrist").astype(int)
        rows, cols = np.nonzero((image[..., 0] > 150) & (image[..., 1] > 100) & (image[..., 2] < 80))
        right, up, depth_m = twin.view_coordinates("wrist", twin.goal()["entry"])
    finally:
        twin.close()
    assert len(rows) > 50 and depth_m > 0.0
    half_height_px = 96 / 2
    assert np.median(cols) == pytest.approx(128 / 2 + right * half_height_px, abs=3.0)
    assert np.median(rows) == pytest.approx(96 / 2 - up * half_height_px, abs=3.0)
