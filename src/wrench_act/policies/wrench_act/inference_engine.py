"""How a loaded ACT checkpoint's network runs at inference: eager PyTorch, `torch.compile`, or ONNX Runtime.

Acceleration is applied on load to the checkpoint LeRobot saved; the weights and the pre/post processors stay
LeRobot's. Every engine computes `ACT.forward` in inference mode (no VAE encoder, latent zero) on the processed
(normalized) state and images and returns the normalized action chunk, (1, chunk_size, action_dim), exactly what
`ACTPolicy.predict_action_chunk` returns.

- `eager`: `predict_action_chunk` itself.
- `compile`: `torch.compile` (inductor, static shapes), compiled and warmed up on load.
- `onnxruntime`: the same forward exported to ONNX (a temporary file, never beside the checkpoint) and run by ONNX
  Runtime's CPU provider (optional: `pip install "lerobot_robot_wrench_act[onnx]"`, i.e. onnxruntime and onnx).
- `channels_last` (eager or compile): the convolutional backbone in NHWC memory layout.
- `int8_linear` (eager or compile): dynamic int8 quantisation of the `nn.Linear` layers. It changes the numbers
  (`benchmarks/bench_policy.py --check` reports by how much), so it is opt-in.
- `bf16` (eager or compile): CPU autocast to bfloat16, float32 out; changes the numbers too, opt-in.
"""

from __future__ import annotations

import copy
import logging
import tempfile
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from lerobot.utils.constants import OBS_IMAGES, OBS_STATE
from torch import nn

logger = logging.getLogger(__name__)

EngineBackend = Literal["eager", "compile", "onnxruntime"]
ChunkFunction = Callable[[dict[str, torch.Tensor]], torch.Tensor]


@dataclass
class InferenceEngine:
    """Which engine runs the network (see the module docstring); the caller gives the thread count."""

    backend: EngineBackend = "eager"
    channels_last: bool = False
    int8_linear: bool = False
    bf16: bool = False

    def __post_init__(self) -> None:
        if self.backend not in ("eager", "compile", "onnxruntime"):
            raise ValueError(f"engine backend {self.backend!r} is unknown; choose eager, compile or onnxruntime")
        if self.backend == "onnxruntime" and (self.channels_last or self.int8_linear or self.bf16):
            raise ValueError("channels_last, int8_linear and bf16 apply to the PyTorch engines, not onnxruntime")

    @classmethod
    def parse(cls, name: str) -> "InferenceEngine":
        """From its `name`: the backend, then its options, joined by "+" (`compile+channels_last`)."""
        backend, *options = name.split("+")
        unknown = set(options) - {"channels_last", "int8_linear", "bf16"}
        if unknown:
            raise ValueError(f"engine {name!r}: unknown options {sorted(unknown)}")
        return cls(backend=backend, **{option: True for option in options})

    @property
    def name(self) -> str:
        options = [name for name in ("channels_last", "int8_linear", "bf16") if getattr(self, name)]
        return "+".join([self.backend, *options])


class ChunkNetwork(nn.Module):
    """`ACT.forward` in inference mode as a function of tensors: (state (1, S), *images (1, 3, H, W)) -> the
    normalized chunk (1, chunk_size, action_dim). Images in the order of the config's image features."""

    def __init__(self, act_model: nn.Module) -> None:
        super().__init__()
        self.act = act_model

    def forward(self, state: torch.Tensor, *images: torch.Tensor) -> torch.Tensor:
        return self.act({OBS_STATE: state, OBS_IMAGES: list(images)})[0]


def _inputs(policy, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, ...]:
    return (batch[OBS_STATE], *(batch[key] for key in policy.config.image_features))


def example_batch(policy) -> dict[str, torch.Tensor]:
    """Zeros of the policy's input shapes, batch 1 (a normalized observation of mean values)."""
    return {key: torch.zeros(1, *feature.shape) for key, feature in policy.config.input_features.items()}


def make_chunk_function(policy, engine: InferenceEngine, threads: int | None = None) -> ChunkFunction:
    """`f(processed batch) -> normalized chunk` for `policy` (an eval-mode ACT policy on the CPU) run by `engine`;
    any compilation or export happens here, on load."""
    policy.eval()
    if engine.backend == "eager" and not (engine.channels_last or engine.int8_linear or engine.bf16):
        return policy.predict_action_chunk
    if policy.config.robot_state_feature is None or policy.config.env_state_feature is not None:
        raise ValueError(f"engine {engine.name} needs a policy whose inputs are the robot state and images")
    if engine.backend == "onnxruntime":
        return _onnxruntime_function(policy, threads)
    network: nn.Module = ChunkNetwork(copy.deepcopy(policy.model)).eval()  # the policy's own model stays as loaded
    if engine.int8_linear:
        network = torch.ao.quantization.quantize_dynamic(network, {nn.Linear}, dtype=torch.qint8)
    image_format = torch.channels_last if engine.channels_last else torch.contiguous_format
    if engine.channels_last:
        network = network.to(memory_format=torch.channels_last)
    if engine.backend == "compile":
        network = torch.compile(network, dynamic=False)

    def run(batch: dict[str, torch.Tensor]) -> torch.Tensor:
        state, *images = _inputs(policy, batch)
        images = [image.contiguous(memory_format=image_format) for image in images]
        with torch.inference_mode(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=engine.bf16):
            return network(state, *images).float()

    run(example_batch(policy))  # compile (inductor) or allocate on load, not in the first control step
    return run


def _onnxruntime_function(policy, threads: int | None) -> ChunkFunction:
    try:
        import onnxruntime
    except ImportError as exc:
        raise ImportError(
            "engine onnxruntime needs ONNX Runtime and onnx: pip install onnxruntime onnx"
        ) from exc
    network = ChunkNetwork(policy.model).eval()
    inputs = _inputs(policy, example_batch(policy))
    names = ["state", *(f"image{i}" for i in range(len(inputs) - 1))]
    with tempfile.TemporaryDirectory(prefix="wrench_act_onnx_") as folder:
        path = Path(folder) / "act_chunk.onnx"
        with torch.inference_mode(), warnings.catch_warnings():
            # The tracer notes that ACT's token lists unbind fixed shapes: true, the shapes are static here.
            warnings.simplefilter("ignore", torch.jit.TracerWarning)
            torch.onnx.export(network, inputs, str(path), input_names=names, output_names=["chunk"], dynamo=False)
        options = onnxruntime.SessionOptions()
        options.graph_optimization_level = onnxruntime.GraphOptimizationLevel.ORT_ENABLE_ALL
        if threads is not None:
            options.intra_op_num_threads = threads
            options.inter_op_num_threads = 1
        session = onnxruntime.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])

    def run(batch: dict[str, torch.Tensor]) -> torch.Tensor:
        feeds = {name: np.ascontiguousarray(t.detach().cpu().numpy()) for name, t in zip(names, _inputs(policy, batch))}
        return torch.from_numpy(session.run(None, feeds)[0])

    return run
