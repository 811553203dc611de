"""A trained LeRobot policy as the inference schedules see it: an observation frame in, a chunk of actions out.

Loading is LeRobot's (`get_policy_class(...).from_pretrained`, `make_pre_post_processors` with the checkpoint's
saved normalization), and so is the observation preparation (`prepare_observation_for_inference`); the chunk
comes from the policy's own `predict_action_chunk`, unnormalized by its postprocessor.
"""

import logging
from typing import Any

import numpy as np
import torch

logger = logging.getLogger(__name__)


class PolicyChunks:
    """`__call__(observation_frame) -> (chunk_size, action_dim)` numpy array of unnormalized actions."""

    def __init__(self, policy_config, device: str, task: str, robot_type: str, torch_threads: int | None) -> None:
        from lerobot.policies.factory import get_policy_class, make_pre_post_processors

        if torch_threads is not None:
            # The 50 Hz loop needs a core of its own while the policy infers (async schedule on few cores).
            torch.set_num_threads(torch_threads)
        self.device = torch.device(device)
        policy_class = get_policy_class(policy_config.type)
        self.policy = policy_class.from_pretrained(policy_config.pretrained_path, config=policy_config)
        self.policy.to(self.device).eval()
        self.preprocessor, self.postprocessor = make_pre_post_processors(
            policy_cfg=policy_config,
            pretrained_path=policy_config.pretrained_path,
            preprocessor_overrides={"device_processor": {"device": device}},
        )
        self.task, self.robot_type = task, robot_type
        self.chunk_size = int(getattr(policy_config, "chunk_size", 1))

    def reset(self) -> None:
        self.policy.reset()
        self.preprocessor.reset()
        self.postprocessor.reset()

    def __call__(self, observation: dict[str, Any]) -> np.ndarray:
        from lerobot.policies.utils import prepare_observation_for_inference

        with torch.inference_mode():
            batch = prepare_observation_for_inference(dict(observation), self.device, self.task, self.robot_type)
            batch = self.preprocessor(batch)
            chunk = self.policy.predict_action_chunk(batch)
            chunk = self.postprocessor(chunk)
        return chunk.squeeze(0).to("cpu").numpy()
