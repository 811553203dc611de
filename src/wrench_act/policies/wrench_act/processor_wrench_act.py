"""Pre/post-processors of `wrench_act`: exactly ACT's (rename -> batch -> device -> normalize; unnormalize -> cpu).

LeRobot finds `make_wrench_act_pre_post_processors` by naming convention (`configuration_` -> `processor_`).
The per-feature normalization modes come from `WrenchACTConfig.normalization_mapping`.
"""

from __future__ import annotations

from typing import Any

import torch
from lerobot.policies.act.processor_act import make_act_pre_post_processors
from lerobot.processor import PolicyAction, PolicyProcessorPipeline

from wrench_act.policies.wrench_act.configuration_wrench_act import WrenchACTConfig


def make_wrench_act_pre_post_processors(
    config: WrenchACTConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """ACT's processor pipelines for a `WrenchACTConfig`; `dataset_stats` holds the per-axis mean/std."""
    return make_act_pre_post_processors(config, dataset_stats=dataset_stats)
