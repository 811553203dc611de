"""How finely each twin camera resolves the peg hole: millimetres per pixel at the hole, per image size.

This sets the scripted operators' honest aim error (`PegOperatorParams.aim_noise_m`): a policy that sees only these
images cannot place the hole more finely than about a pixel. Distances are from the camera to the hole entrance
with the arm at home (peg tip 80 mm above the hole) and at the operators' hover height (15 mm above); the fixed
cameras do not move. Run: `.venv/bin/python benchmarks/camera_resolution.py`.
"""

import argparse

import mujoco
import numpy as np

from wrench_act.features import CAMERA_NAMES
from wrench_act.sim.operators.peg_insertion import PegOperatorParams
from wrench_act.sim.tasks.peg_insertion import PegInsertion


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--heights", type=int, nargs="+", default=[96, 240], help="image heights (px)")
    args = p.parse_args()
    task = PegInsertion()
    model = task.build_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    task.bind(model)
    goal = task.goal(model, data)
    lowered_by_m = goal["peg_tip"][2] - goal["hole_top"][2] - PegOperatorParams().hover_height_m
    print(f"{'camera':8s} {'pose':6s} {'distance':>9s} " + " ".join(f"{h:>4d} px: mm/px" for h in args.heights))
    for name in CAMERA_NAMES:
        cam = model.camera(name).id
        poses = {"home": data.cam_xpos[cam].copy()}
        if model.cam_bodyid[cam] != 0:  # moves with the tool, straight down onto the hole from home
            poses["hover"] = poses["home"] - np.array([0.0, 0.0, lowered_by_m])
        for pose, position in poses.items():
            distance = float(np.linalg.norm(goal["hole_top"] - position))
            span = 2.0 * distance * np.tan(np.radians(model.cam_fovy[cam]) / 2.0)
            cells = " ".join(f"{span / h * 1e3:13.2f}" for h in args.heights)
            print(f"{name:8s} {pose:6s} {distance:8.3f}m {cells}")


if __name__ == "__main__":
    main()
