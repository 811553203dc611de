"""`adamw_fused`: LeRobot's AdamW optimizer config with torch's fused kernel, registered in LeRobot's optimizer
registry so that `lerobot-train` builds it from the policy's preset and a checkpoint's `train_config.json`
resumes it.

The update rule, its hyper-parameters and the parameter groups are AdamW's and ACT's; only the implementation
differs. On a CPU, torch's default AdamW loops over the parameter tensors one by one (its multi-tensor `foreach`
path is the default on GPUs only); the fused kernel updates each tensor in one pass, which takes the optimizer
step of the 15.6M-parameter CPU recipe from about 0.06 s to 0.02 s (`benchmarks/train_step_profile.py`).
"""

from dataclasses import dataclass

from lerobot.optim.optimizers import AdamWConfig, OptimizerConfig


@OptimizerConfig.register_subclass("adamw_fused")
@dataclass
class FusedAdamWConfig(AdamWConfig):
    """AdamW (LeRobot's fields: lr, betas, eps, weight_decay, grad_clip_norm) run by `torch.optim.AdamW(...,
    fused=True)`; `fused=false` gives torch's default implementation for the device."""

    fused: bool = True
