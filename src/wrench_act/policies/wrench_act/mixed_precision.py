"""Whether bf16 mixed precision (`use_amp`, LeRobot's autocast in lerobot-train and lerobot-eval) pays on a CPU.

Autocast to bfloat16 runs the convolutions and matrix products in bf16 through oneDNN. A CPU with bf16 dot
products in hardware (AVX512-BF16, AMX) trains the CPU recipe's step about 1.3x faster; one without them emulates
bf16 and took 13x longer in the same step (`benchmarks/train_step_profile.py`, docs/performance.md).
"""

import torch


def cpu_has_native_bf16() -> bool:
    """True when this CPU multiplies bf16 in hardware (AVX512-BF16 or AMX tiles), as torch's CPU probe reports."""
    probes = ("_is_avx512_bf16_supported", "_is_amx_tile_supported")
    return any(bool(getattr(torch.cpu, name, lambda: False)()) for name in probes)
