"""`WrenchACTPolicy`: LeRobot's `ACTPolicy`, unchanged, plus offline backbone initialisation from a local file
and, for `lerobot-eval`, the rollout's inference rate and latency in simulated time (`step_schedule`).

LeRobot resolves this class by name from `WrenchACTConfig` (`configuration_` -> `modeling_`, `Config` -> `Policy`).
The network, loss, action queue and optimizer groups are ACT's; nothing here changes the architecture.
"""

from __future__ import annotations

import contextvars
import logging
from pathlib import Path
from typing import Any

import torch
from lerobot.policies.act.modeling_act import ACTPolicy
from torch import nn

from wrench_act.policies.wrench_act.configuration_wrench_act import WrenchACTConfig
from wrench_act.policies.wrench_act.step_schedule import StepSchedule

logger = logging.getLogger(__name__)

# True while `from_pretrained` builds the instance: the checkpoint's weights (backbone included) are loaded right
# after, so the local backbone file is neither needed nor read then.
_LOADING_CHECKPOINT: contextvars.ContextVar[bool] = contextvars.ContextVar("wrench_act_loading_ckpt", default=False)


def load_backbone_state_dict(path: str | Path) -> dict[str, torch.Tensor]:
    """Read a torchvision ResNet state dict from disk (never from the network)."""
    path = Path(path).expanduser()
    if not path.is_file():
        raise FileNotFoundError(
            f"`pretrained_backbone_weights_path` {str(path)!r} does not exist. Give a local torchvision ResNet "
            "state dict (e.g. resnet18-f37072fd.pth), or leave it unset for a randomly initialised backbone."
        )
    if path.suffix.lower() == ".safetensors":
        from safetensors.torch import load_file

        state = load_file(str(path), device="cpu")
    else:
        state = torch.load(path, map_location="cpu", weights_only=True)
        # Accept a checkpoint dict that wraps the weights, as some training scripts save them.
        for key in ("state_dict", "model"):
            if isinstance(state, dict) and isinstance(state.get(key), dict):
                state = state[key]
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise ValueError(f"{str(path)!r} does not hold a state dict of tensors.")
    return state


def init_backbone_from_file(backbone: nn.Module, path: str | Path) -> None:
    """Copy ResNet weights from `path` into ACT's backbone (the ResNet trunk up to layer4; `fc` is not used)."""
    state = {k: v for k, v in load_backbone_state_dict(path).items() if not k.startswith("fc.")}
    try:
        backbone.load_state_dict(state, strict=True)
    except RuntimeError as e:
        raise ValueError(
            f"{str(path)!r} does not match the backbone's layers (is it a state dict of the same ResNet variant?): {e}"
        ) from e
    logger.info("Initialised the vision backbone from %s", path)


class WrenchACTPolicy(ACTPolicy):
    """Stock ACT for wrench actions (see `WrenchACTConfig` for the defaults and their reasons)."""

    config_class = WrenchACTConfig
    name = "wrench_act"

    def __init__(
        self,
        config: WrenchACTConfig,
        dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
        dataset_meta: Any | None = None,
        **kwargs: Any,
    ):
        """`dataset_stats` are accepted for LeRobot's factory but unused: normalization lives in the processors."""
        super().__init__(config, **kwargs)
        if config.pretrained_backbone_weights_path and not _LOADING_CHECKPOINT.get() and config.image_features:
            init_backbone_from_file(self.model.backbone, config.pretrained_backbone_weights_path)
        fps = getattr(dataset_meta, "fps", None)
        if fps is not None and int(fps) != config.control_fps:
            logger.warning(
                "The dataset is recorded at %s fps but wrench_act's chunking assumes control_fps=%s: a chunk of %s "
                "actions now spans %.2f s. Set --policy.control_fps and --policy.chunk_size to match.",
                fps,
                config.control_fps,
                config.chunk_size,
                config.chunk_size / fps,
            )

        self._step_schedule = (
            StepSchedule(config.query_hz, config.control_fps, config.inference_latency_s)
            if config.uses_step_schedule
            else None
        )

    def reset(self) -> None:
        super().reset()
        schedule = getattr(self, "_step_schedule", None)  # ACTPolicy.__init__ resets before it exists
        if schedule is not None:
            schedule.reset()

    @torch.no_grad()
    def select_action(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """ACT's action queue, or with `inference_hz` / `inference_latency_s` set, the simulated-time schedule."""
        if self._step_schedule is None:
            return super().select_action(batch)
        self.eval()
        chunk = self.predict_action_chunk(batch) if self._step_schedule.wants_inference() else None
        return self._step_schedule.action(chunk)

    @classmethod
    def from_pretrained(cls, *args: Any, **kwargs: Any) -> WrenchACTPolicy:
        token = _LOADING_CHECKPOINT.set(True)
        try:
            return super().from_pretrained(*args, **kwargs)
        finally:
            _LOADING_CHECKPOINT.reset(token)
