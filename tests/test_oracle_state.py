"""Oracle perception, an option for experiments and never a default: `observation.environment_state` holds the
task's object positions from the simulator, in the generated dataset and in the env, and nothing else changes."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.cli import run_cli
from wrench_act.envs import WrenchActSimEnvConfig
from wrench_act.features import ORACLE_STATE_FEATURE
from wrench_act.sim.config_twin import TwinConfig
from wrench_act.sim.twin import Ur5eTwin

H, W = 32, 48
SEED = 21


def _hole_for_scene(seed: int) -> np.ndarray:
    twin = Ur5eTwin(TwinConfig(task="peg_insertion"))
    twin.reset(seed)
    return twin.goal()["hole_top"]


def _generate(root: Path, *extra: str) -> dict:
    proc = run_cli(
        "wrench-act-generate",
        "--repo-id=local/oracle_test",
        f"--root={root}",
        "--num-episodes=1",
        f"--seed={SEED}",
        f"--camera-height={H}",
        f"--camera-width={W}",
        *extra,
    )
    assert proc.returncode == 0, proc.stdout[-3000:]
    return json.loads((root / "meta" / "info.json").read_text())["features"]


@pytest.mark.slow
def test_oracle_generation_adds_exactly_the_environment_state_with_the_hole_position(tmp_path: Path) -> None:
    plain = _generate(tmp_path / "plain")
    oracle = _generate(tmp_path / "oracle", "--oracle-state")

    assert set(oracle) - set(plain) == {ORACLE_STATE_FEATURE}
    assert {k: v for k, v in oracle.items() if k != ORACLE_STATE_FEATURE} == plain
    feature = oracle[ORACLE_STATE_FEATURE]
    assert feature["names"] == ["hole_top.x", "hole_top.y", "hole_top.z"] and feature["shape"] == [3]
    frames = pd.concat(pd.read_parquet(p) for p in sorted((tmp_path / "oracle" / "data").rglob("*.parquet")))
    values = np.stack(frames[ORACLE_STATE_FEATURE].to_numpy())
    np.testing.assert_allclose(values, np.broadcast_to(_hole_for_scene(SEED), values.shape), atol=1e-6)


def test_env_oracle_option_observes_the_hole_under_lerobot_s_environment_state_key() -> None:
    from lerobot.envs.utils import preprocess_observation
    from lerobot.utils.constants import OBS_ENV_STATE

    assert "environment_state" not in WrenchActSimEnvConfig(camera_height=H, camera_width=W).features
    cfg = WrenchActSimEnvConfig(camera_height=H, camera_width=W, oracle_state=True)
    assert cfg.features_map["environment_state"] == ORACLE_STATE_FEATURE == OBS_ENV_STATE
    vec = cfg.create_envs(1)["wrench_act_sim"][0]
    try:
        obs, _ = vec.reset(seed=[SEED])
        np.testing.assert_allclose(obs["environment_state"][0], _hole_for_scene(SEED), atol=1e-6)
        batch = preprocess_observation(obs)
        np.testing.assert_allclose(batch[OBS_ENV_STATE][0].numpy(), _hole_for_scene(SEED), atol=1e-6)
    finally:
        vec.close()
