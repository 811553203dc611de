"""Configuration of the `wrench_act` policy: stock ACT with defaults for 50 Hz wrench-action control.

Registering happens on import (`@PreTrainedConfig.register_subclass("wrench_act")`); LeRobot then finds
`WrenchACTPolicy` in the sibling `modeling_wrench_act` module and `make_wrench_act_pre_post_processors` in the
sibling `processor_wrench_act` module by replacing `configuration_` in this module's name.
"""

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lerobot.configs import FeatureType, NormalizationMode, PolicyFeature, PreTrainedConfig
from lerobot.policies.act.configuration_act import ACTConfig
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGES, OBS_STATE

from wrench_act.features import CAMERA_NAMES, STATE_NAMES, WRENCH_ACTION_NAMES
from wrench_act.policies.wrench_act.fused_adamw import FusedAdamWConfig
from wrench_act.policies.wrench_act.mixed_precision import cpu_has_native_bf16
from wrench_act.policies.wrench_act.step_schedule import max_chunk_index

logger = logging.getLogger(__name__)

# File types `pretrained_backbone_weights_path` may point at: a torch.save'd state dict or a safetensors file.
BACKBONE_WEIGHT_SUFFIXES = (".pth", ".pt", ".bin", ".safetensors")
_REQUIRED_NORM_KEYS = ("VISUAL", "STATE", "ACTION")


@PreTrainedConfig.register_subclass("wrench_act")
@dataclass
class WrenchACTConfig(ACTConfig):
    """ACT, unchanged, with defaults for the force-domain setting (wrench actions at 50 Hz, three cameras).

    The network is LeRobot's `ACT` exactly (ResNet-18 backbone per camera, 4-layer transformer encoder, 1-layer
    decoder, CVAE with a 32-D latent, L1 + KL loss); every architecture field keeps `ACTConfig`'s default. Only
    the input/output layout, chunking, normalization and the backbone initialisation get new defaults:

    Layout (checked against the dataset when `check_feature_layout` is true, see `set_dataset_feature_metadata`):
        action (7): `wrench.fx wrench.fy wrench.fz` [N], `wrench.tx wrench.ty wrench.tz` [Nm] commanded at the TCP
            in the base frame, and `gripper.pos` [0 open .. 1 closed].
        observation.state (19): `ee.x..ee.wz` pose [m, rad], `ee_vel.*` twist [m/s, rad/s], `ft.fx..ft.tz`
            measured wrench [N, Nm], `gripper.pos`.
        cameras: `observation.images.top`, `observation.images.side`, `observation.images.wrist`.

    Chunking: `chunk_size=50` is 1 s of actions at the 50 Hz control rate (`control_fps`). ACT's chunk objective
    is kept for training; at run time `n_action_steps=1` re-infers the policy every 20 ms control step, as the
    paper does (~50 Hz), and the robot side holds the last predicted wrench until the next inference result
    arrives. Raise `n_action_steps` (<= `chunk_size`) to execute several actions per inference instead, e.g.
    when inference cannot keep up with 50 Hz on the deployment computer.

    Normalization: MEAN_STD for STATE and ACTION, per axis (`normalization_mapping`).
        - Per-axis standardisation puts forces (N, std of a few N) and torques (Nm, std of hundredths of a Nm)
          on a comparable unit scale. ACT's L1 loss is computed in normalized space, so without it the torque
          axes would contribute almost nothing to the loss.
        - MIN_MAX is rejected as a default because one contact spike sets the whole range: on the twin's peg
          insertion data the measured `ft.fz` has std ~10 N but a range of about +-83 N, so MIN_MAX would squash
          every ordinary contact force into ~+-0.12 of the [-1, 1] interval. Mean and std move much less under a
          few spikes.
        - QUANTILES would need q01/q99 stats (not written by every recording path) and hides exactly the rare,
          large contact forces that matter in insertion; it remains available via `normalization_mapping`.
        - VISUAL stays MEAN_STD as in ACT (with `dataset.use_imagenet_stats=true` these are ImageNet stats).
        A constant axis (e.g. a gripper that never moves in the data, std 0) normalizes to 0 and is restored
        exactly, because LeRobot adds a small epsilon to the std.

    Backbone: `pretrained_backbone_weights=None` (random init, FrozenBatchNorm as in ACT) so that building the
    policy never downloads anything. To start from ImageNet weights offline, set
    `pretrained_backbone_weights_path` to a local torchvision ResNet state dict (e.g. `resnet18-f37072fd.pth`
    from a torch hub cache, or a `.safetensors` of it); it is read from disk only, when a policy is built from
    scratch (never when loading a checkpoint, whose weights already include the backbone). Setting
    `pretrained_backbone_weights` to a torchvision enum name (`ResNet18_Weights.IMAGENET1K_V1`) keeps ACT's
    downloading behaviour for machines that have network access.

    Args (beyond `ACTConfig`):
        inference_hz: For `lerobot-eval`: query the policy at exactly this rate in simulated time (the paper's
            50, 30, 15, 5, 1 Hz ablation), the control steps between queries executing the chunk open loop. Set,
            it replaces `n_action_steps`. The robot rollout has its own `--inference_hz`.
        inference_latency_s: For `lerobot-eval`: each chunk becomes executable this long after its observation
            (rounded up to whole control steps), and each step executes the action predicted for its own time,
            as asynchronous inference does on a robot.
        control_fps: The control / dataset rate the chunking defaults are meant for. A dataset recorded at a
            different rate only logs a warning (the chunk then spans `chunk_size / fps` seconds).
        pretrained_backbone_weights_path: Local file with ResNet weights for the vision backbone, or None.
        action_names / state_names / camera_names: The expected dataset layout (exact names, in order).
            `camera_names` may name a subset of the recorded cameras (or none, with an environment state): the
            policy then sees only those, and training does not decode the others.
        check_feature_layout: Verify that the dataset has exactly that layout; set false to train stock ACT
            hyper-parameters on another layout.
        use_amp (LeRobot's): bf16 autocast in lerobot-train and lerobot-eval. On a CPU it is switched off, with
            a warning, where the CPU has no bf16 instructions (`mixed_precision`), as LeRobot switches it off
            where a device has no AMP.
        optimizer_fused: Train with ACT's AdamW preset run by torch's fused kernel (`fused_adamw`), the same
            update in one pass per tensor; false gives torch's default AdamW for the device.
    """

    # Input / output structure: 1 s chunks at 50 Hz, re-inferred every control step.
    chunk_size: int = 50
    n_action_steps: int = 1
    control_fps: int = 50
    # Run-time schedule in simulated time for `lerobot-eval` (see `step_schedule`); None / 0 keep ACT's queue.
    # Queries per second (<= control_fps), the steps between them open loop; replaces n_action_steps when set.
    inference_hz: float | None = None
    # Seconds from an observation to its chunk's first executable step (asynchronous inference on a robot).
    inference_latency_s: float = 0.0

    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.MEAN_STD,
            "STATE": NormalizationMode.MEAN_STD,
            "ACTION": NormalizationMode.MEAN_STD,
        }
    )

    # Vision backbone: ACT's ResNet-18, but never downloaded by default.
    vision_backbone: str = "resnet18"
    pretrained_backbone_weights: str | None = None
    pretrained_backbone_weights_path: str | None = None

    # Expected dataset layout.
    action_names: list[str] = field(default_factory=lambda: list(WRENCH_ACTION_NAMES))
    state_names: list[str] = field(default_factory=lambda: list(STATE_NAMES))
    camera_names: list[str] = field(default_factory=lambda: list(CAMERA_NAMES))
    check_feature_layout: bool = True
    # Oracle perception, for experiments only: also take the dataset's `observation.environment_state` (the
    # task's object positions from the simulator, `wrench-act-generate --oracle_state`) as an input. Off, a
    # dataset's environment state is ignored: the default policy sees only what the real robot has.
    use_oracle_state: bool = False
    optimizer_fused: bool = True

    def __post_init__(self) -> None:
        # ACTConfig's own checks first (ResNet backbone, n_action_steps <= chunk_size, temporal ensembling,
        # n_obs_steps == 1) and, through it, PreTrainedConfig's device / AMP resolution.
        super().__post_init__()
        if self.use_amp and str(self.device).startswith("cpu") and not cpu_has_native_bf16():
            logger.warning(
                "use_amp (bf16 autocast) is off: this CPU has no bf16 instructions (AVX512-BF16 or AMX), and "
                "emulated bf16 is many times slower than float32 here."
            )
            self.use_amp = False

        for name in ("chunk_size", "n_action_steps", "control_fps", "dim_model", "n_heads", "latent_dim"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"`{name}` must be a positive integer. Got {value!r}.")
        if self.dim_model % self.n_heads != 0:
            raise ValueError(
                f"`dim_model` ({self.dim_model}) must be divisible by `n_heads` ({self.n_heads}) for multi-head "
                "attention."
            )

        self._validate_inference_schedule()
        if self.use_oracle_state:
            # Object positions vary by centimetres around half a metre: standardised, like the state.
            self.normalization_mapping.setdefault("ENV", NormalizationMode.MEAN_STD)
        self._validate_normalization_mapping()
        self._validate_backbone_weights()

        for name in ("action_names", "state_names", "camera_names"):
            names = getattr(self, name)
            if not isinstance(names, (list, tuple)) or not all(isinstance(n, str) and n for n in names):
                raise ValueError(f"`{name}` must be a list of non-empty strings. Got {names!r}.")
            duplicates = sorted({n for n in names if list(names).count(n) > 1})
            if duplicates:
                raise ValueError(f"`{name}` has duplicate entries: {duplicates}.")
        if self.check_feature_layout and not self.action_names:
            raise ValueError("`action_names` must not be empty when `check_feature_layout` is true.")

    def _validate_inference_schedule(self) -> None:
        if self.inference_hz is not None and not 0.0 < self.inference_hz <= self.control_fps:
            raise ValueError(
                f"`inference_hz` must lie in (0, control_fps = {self.control_fps}]. Got {self.inference_hz}."
            )
        if not (math.isfinite(self.inference_latency_s) and self.inference_latency_s >= 0.0):
            raise ValueError(f"`inference_latency_s` must be a finite number >= 0. Got {self.inference_latency_s}.")
        if self.temporal_ensemble_coeff is not None and (self.inference_hz or self.inference_latency_s):
            raise ValueError(
                "temporal ensembling infers every step without delay: leave `inference_hz` and "
                "`inference_latency_s` unset with `temporal_ensemble_coeff`."
            )
        hz = self.query_hz
        needed = max_chunk_index(hz, self.control_fps, self.inference_latency_s) + 1
        if needed > self.chunk_size:
            raise ValueError(
                f"`inference_hz`={hz} with `inference_latency_s`={self.inference_latency_s} executes up to {needed} "
                f"actions of a chunk, more than `chunk_size` ({self.chunk_size})."
            )

    def get_optimizer_preset(self) -> FusedAdamWConfig:
        """ACT's AdamW preset (lr, weight decay; ACT's parameter groups give the backbone its own lr)."""
        return FusedAdamWConfig(
            lr=self.optimizer_lr, weight_decay=self.optimizer_weight_decay, fused=self.optimizer_fused
        )

    @property
    def query_hz(self) -> float:
        """Policy queries per second under the simulated-time schedule: `inference_hz`, or every control step."""
        return self.inference_hz if self.inference_hz is not None else float(self.control_fps)

    @property
    def uses_step_schedule(self) -> bool:
        """Whether `select_action` runs the simulated-time schedule instead of ACT's action queue."""
        return self.inference_hz is not None or self.inference_latency_s > 0.0

    def _validate_normalization_mapping(self) -> None:
        valid_keys = {ft.name for ft in FeatureType}
        unknown = sorted(set(self.normalization_mapping) - valid_keys)
        if unknown:
            raise ValueError(
                f"`normalization_mapping` has unknown feature types {unknown}; expected keys among "
                f"{sorted(valid_keys)}."
            )
        missing = [key for key in _REQUIRED_NORM_KEYS if key not in self.normalization_mapping]
        if missing:
            raise ValueError(
                f"`normalization_mapping` must set a mode for {list(_REQUIRED_NORM_KEYS)}; missing {missing}. "
                "An unnormalized wrench (N next to Nm) would let the force axes dominate ACT's L1 loss."
            )
        for key, mode in list(self.normalization_mapping.items()):
            try:
                self.normalization_mapping[key] = NormalizationMode(mode)
            except ValueError as e:
                raise ValueError(
                    f"`normalization_mapping[{key!r}]` must be one of {[m.value for m in NormalizationMode]}. "
                    f"Got {mode!r}."
                ) from e

    def _validate_backbone_weights(self) -> None:
        path = self.pretrained_backbone_weights_path
        if path is None:
            return
        if not isinstance(path, (str, Path)) or not str(path):
            raise ValueError(f"`pretrained_backbone_weights_path` must be a file path or None. Got {path!r}.")
        if self.pretrained_backbone_weights is not None:
            raise ValueError(
                "Set either `pretrained_backbone_weights` (a torchvision weights name, downloaded) or "
                "`pretrained_backbone_weights_path` (a local file), not both. Got "
                f"{self.pretrained_backbone_weights!r} and {str(path)!r}."
            )
        if Path(path).suffix.lower() not in BACKBONE_WEIGHT_SUFFIXES:
            raise ValueError(
                f"`pretrained_backbone_weights_path` must be a {'/'.join(BACKBONE_WEIGHT_SUFFIXES)} file with a "
                f"torchvision {self.vision_backbone} state dict. Got {str(path)!r}."
            )
        # Existence is checked when the weights are loaded (policy built from scratch), not here: a checkpoint's
        # config keeps the path, and loading that checkpoint on another machine must not need the file.
        self.pretrained_backbone_weights_path = str(path)

    @property
    def chunk_horizon_s(self) -> float:
        """Seconds of motion one predicted chunk covers at `control_fps`."""
        return self.chunk_size / self.control_fps

    @property
    def camera_keys(self) -> list[str]:
        return [f"{OBS_IMAGES}.{name}" for name in self.camera_names]

    def validate_features(self) -> None:
        """ACT's check (an image or an env state is needed) plus, optionally, the wrench layout's shapes."""
        super().validate_features()
        if not self.check_feature_layout:
            return
        action = self.action_feature
        if action is None or tuple(action.shape) != (len(self.action_names),):
            raise ValueError(
                f"wrench_act expects `{ACTION}` of shape ({len(self.action_names)},) ({', '.join(self.action_names)}). "
                f"Got {None if action is None else tuple(action.shape)}. Set `check_feature_layout=false` to "
                "train on another layout."
            )
        if self.state_names:
            state = self.robot_state_feature
            if state is None or tuple(state.shape) != (len(self.state_names),):
                raise ValueError(
                    f"wrench_act expects `{OBS_STATE}` of shape ({len(self.state_names)},). "
                    f"Got {None if state is None else tuple(state.shape)}. Set `check_feature_layout=false` to "
                    "train on another layout."
                )
        if sorted(self.image_features) != sorted(self.camera_keys):
            raise ValueError(
                f"wrench_act expects the cameras {self.camera_keys}. Got {sorted(self.image_features)}. Set "
                "`camera_names` to the cameras you recorded, or `check_feature_layout=false`."
            )

    def set_dataset_feature_metadata(self, dataset_features: dict[str, Any]) -> None:
        """Hook called by LeRobot's `make_policy` with the dataset's features: with `check_feature_layout`, keep
        only the cameras in `camera_names` as inputs, and check the names, not just shapes.

        A camera the policy does not see is also dropped from `dataset_features` (the dataset's own metadata,
        which `make_policy` passes here), so that the training DataLoader stops decoding its video: with three
        96 x 128 cameras decoding is a large part of a CPU training step (`benchmarks/train_step_profile.py`).
        """
        if not self.check_feature_layout:
            return
        unused = [
            key
            for key, ft in self.input_features.items()
            if ft.type is FeatureType.VISUAL and key not in self.camera_keys
        ]
        if unused:
            logger.info("wrench_act: the policy sees %s; not using (or decoding) %s", self.camera_keys, unused)
            self.input_features = {k: v for k, v in self.input_features.items() if k not in unused}
            for key in unused:
                dataset_features.pop(key, None)
        if OBS_ENV_STATE in self.input_features and not self.use_oracle_state:
            logger.info("wrench_act: ignoring the dataset's %s (oracle perception is off)", OBS_ENV_STATE)
            self.input_features = {k: v for k, v in self.input_features.items() if k != OBS_ENV_STATE}
        elif self.use_oracle_state and OBS_ENV_STATE not in dataset_features:
            raise ValueError(
                f"use_oracle_state is set but the dataset has no `{OBS_ENV_STATE}`; generate it with "
                "`wrench-act-generate --oracle_state`"
            )
        problems = []
        action_names = list((dataset_features.get(ACTION) or {}).get("names") or [])
        if action_names != list(self.action_names):
            problems.append(f"`{ACTION}` names are {action_names}, expected {list(self.action_names)}")
        if self.state_names:
            state_names = list((dataset_features.get(OBS_STATE) or {}).get("names") or [])
            if state_names != list(self.state_names):
                problems.append(f"`{OBS_STATE}` names are {state_names}, expected {list(self.state_names)}")
        missing_cameras = [key for key in self.camera_keys if key not in dataset_features]
        if missing_cameras:
            problems.append(f"cameras {missing_cameras} are missing from the dataset")
        if problems:
            raise ValueError(
                "The dataset does not have the wrench_act layout: "
                + "; ".join(problems)
                + ". Record with the ur5e_follower robot, or set `--policy.check_feature_layout=false`."
            )


def make_wrench_act_features(
    image_height: int = 240, image_width: int = 320, camera_names: tuple[str, ...] | list[str] = CAMERA_NAMES
) -> tuple[dict[str, PolicyFeature], dict[str, PolicyFeature]]:
    """The `(input_features, output_features)` of the wrench_act layout, for building a policy without a dataset
    (benchmarks, tests, deployment code). Image shapes are channel-first, as LeRobot policies see them."""
    inputs = {OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(len(STATE_NAMES),))}
    for name in camera_names:
        inputs[f"{OBS_IMAGES}.{name}"] = PolicyFeature(type=FeatureType.VISUAL, shape=(3, image_height, image_width))
    outputs = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(len(WRENCH_ACTION_NAMES),))}
    return inputs, outputs
