"""The `wrench_act` policy type: registration, defaults, validation, stock-ACT architecture, and end-to-end
training / loading through LeRobot's real CLIs on a tiny dataset recorded on the twin."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import torchvision
from lerobot.configs import FeatureType, NormalizationMode, PolicyFeature, PreTrainedConfig
from lerobot.policies.act.configuration_act import ACTConfig
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.policies.factory import get_policy_class, make_pre_post_processors

import wrench_act.plugin  # noqa: F401  (registers the LeRobot types)
from tests.cli import run_cli
from wrench_act.features import CAMERA_NAMES, STATE_NAMES, WRENCH_ACTION_NAMES
from wrench_act.policies.wrench_act import WrenchACTConfig, make_wrench_act_features
from wrench_act.policies.wrench_act.fused_adamw import FusedAdamWConfig
from wrench_act.policies.wrench_act.mixed_precision import cpu_has_native_bf16
from wrench_act.policies.wrench_act.modeling_wrench_act import WrenchACTPolicy

REPO = Path(__file__).resolve().parents[1]
SMOKE_CONFIG = REPO / "configs" / "train_wrench_act_cpu_smoke.json"
PAPER_CONFIG = REPO / "configs" / "train_wrench_act_paper.json"
CPU_CONFIG = REPO / "configs" / "train_wrench_act_cpu.json"
REPO_ID = "local/peg_tiny"
TASK = "Insert the peg into the hole."
H, W = 48, 64  # recorded image size: small keeps the CLI runs to seconds
# Size knobs only (no structural change) so that the CLI runs stay fast on 2 CPU cores.
SMALL = {"dim_model": 64, "n_heads": 8, "dim_feedforward": 128, "n_encoder_layers": 1, "n_vae_encoder_layers": 1}
SMALL_FLAGS = [f"--policy.{k}={v}" for k, v in SMALL.items()]
ARCHITECTURE_FIELDS = (
    "vision_backbone",
    "replace_final_stride_with_dilation",
    "pre_norm",
    "dim_model",
    "n_heads",
    "dim_feedforward",
    "feedforward_activation",
    "n_encoder_layers",
    "n_decoder_layers",
    "use_vae",
    "latent_dim",
    "n_vae_encoder_layers",
    "dropout",
    "kl_weight",
    "optimizer_lr",
    "optimizer_weight_decay",
    "optimizer_lr_backbone",
    "temporal_ensemble_coeff",
)


SMOKE_OPTIMIZER_OVERRIDES = {"optimizer_lr": 1e-4, "optimizer_lr_backbone": 1e-4}


def _config(**overrides) -> WrenchACTConfig:
    inputs, outputs = make_wrench_act_features(H, W)
    return WrenchACTConfig(device="cpu", input_features=inputs, output_features=outputs, **overrides)


def _train_args(root: Path, out: Path, *extra: str) -> list[str]:
    return [
        f"--dataset.repo_id={REPO_ID}",
        f"--dataset.root={root}",
        "--dataset.video_backend=pyav",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        f"--output_dir={out}",
        "--num_workers=0",
        "--log_freq=1",
        "--env_eval_freq=0",
        "--wandb.enable=false",
        *extra,
    ]


def _assert_clean(proc: subprocess.CompletedProcess) -> None:
    assert proc.returncode == 0, proc.stdout[-4000:]
    assert "Traceback" not in proc.stdout, proc.stdout[-4000:]


def _assert_checkpoint(out: Path, step: int, policy_type: str) -> Path:
    ckpt = out / "checkpoints" / f"{step:06d}" / "pretrained_model"
    config = json.loads((ckpt / "config.json").read_text())
    assert config["type"] == policy_type
    assert (ckpt / "model.safetensors").is_file()
    assert (ckpt / "train_config.json").is_file()
    assert (ckpt / "policy_preprocessor.json").is_file()
    assert (ckpt / "policy_postprocessor.json").is_file()
    assert list(ckpt.glob("policy_preprocessor_step_*_normalizer_processor.safetensors"))
    assert list(ckpt.glob("policy_postprocessor_step_*_unnormalizer_processor.safetensors"))
    return ckpt


# ---------------------------------------------------------------------------------------------------------------
# Registration, defaults and validation (fast, in-process).
# ---------------------------------------------------------------------------------------------------------------


def test_wrench_act_is_registered_with_lerobot_policy_registry() -> None:
    assert "wrench_act" in PreTrainedConfig.get_known_choices()
    assert PreTrainedConfig.get_choice_class("wrench_act") is WrenchACTConfig
    assert get_policy_class("wrench_act") is WrenchACTPolicy
    # ACT stays registered as itself: subclassing does not hijack the "act" choice.
    assert PreTrainedConfig.get_choice_class("act") is ACTConfig
    assert _config().type == "wrench_act"
    # LeRobot's processor factory resolves `make_wrench_act_pre_post_processors` by naming convention.
    pre, post = make_pre_post_processors(_config(), dataset_stats=None)
    assert pre.steps and post.steps


def test_importing_the_plugin_shim_registers_wrench_act_in_a_fresh_interpreter() -> None:
    code = (
        "from lerobot.utils.import_utils import register_third_party_plugins\n"
        "from lerobot.configs import PreTrainedConfig\n"
        "register_third_party_plugins()\n"
        "print(PreTrainedConfig.get_choice_class('wrench_act').__name__)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip().splitlines()[-1] == "WrenchACTConfig"


def test_config_defaults_need_no_download(monkeypatch: pytest.MonkeyPatch) -> None:
    cfg = WrenchACTConfig(device="cpu")
    assert cfg.pretrained_backbone_weights is None
    assert cfg.pretrained_backbone_weights_path is None

    def _no_network(*args, **kwargs):
        raise AssertionError("building the default wrench_act policy tried to download weights")

    monkeypatch.setattr(torch.hub, "load_state_dict_from_url", _no_network)
    monkeypatch.setattr(torch.hub, "download_url_to_file", _no_network)
    WrenchACTPolicy(_config(**SMALL))


def test_config_defaults_describe_50hz_wrench_control_with_three_cameras() -> None:
    cfg = WrenchACTConfig(device="cpu")
    assert (cfg.chunk_size, cfg.n_action_steps, cfg.control_fps) == (50, 1, 50)
    assert cfg.chunk_horizon_s == pytest.approx(1.0)
    assert cfg.action_names == list(WRENCH_ACTION_NAMES) and len(cfg.action_names) == 7
    assert cfg.state_names == list(STATE_NAMES) and len(cfg.state_names) == 19
    assert cfg.camera_keys == [f"observation.images.{c}" for c in ("top", "side", "wrist")]
    assert cfg.vision_backbone == "resnet18"
    assert cfg.normalization_mapping == {
        "VISUAL": NormalizationMode.MEAN_STD,
        "STATE": NormalizationMode.MEAN_STD,
        "ACTION": NormalizationMode.MEAN_STD,
    }
    # Every architecture / loss / optimizer field is ACT's default.
    act = ACTConfig(device="cpu")
    for name in ARCHITECTURE_FIELDS:
        assert getattr(cfg, name) == getattr(act, name), name


_MEAN_STD_ALL = {"VISUAL": "MEAN_STD", "STATE": "MEAN_STD", "ACTION": "MEAN_STD"}


@pytest.mark.parametrize(
    ("overrides", "error", "match"),
    [
        ({"chunk_size": 0}, ValueError, "chunk_size"),
        ({"n_action_steps": 0}, ValueError, "n_action_steps"),
        ({"control_fps": 0}, ValueError, "control_fps"),
        ({"dim_model": 100, "n_heads": 8}, ValueError, "divisible"),
        ({"normalization_mapping": {"VISUAL": "MEAN_STD", "STATE": "MEAN_STD"}}, ValueError, "ACTION"),
        ({"normalization_mapping": {**_MEAN_STD_ALL, "ACTION": "L2"}}, ValueError, "ACTION"),
        ({"normalization_mapping": {**_MEAN_STD_ALL, "FOO": "MEAN_STD"}}, ValueError, "FOO"),
        (
            {
                "pretrained_backbone_weights": "ResNet18_Weights.IMAGENET1K_V1",
                "pretrained_backbone_weights_path": "r.pt",
            },
            ValueError,
            "not both",
        ),
        ({"pretrained_backbone_weights_path": "weights.txt"}, ValueError, "pretrained_backbone_weights_path"),
        ({"action_names": ["wrench.fx", "wrench.fx"]}, ValueError, "duplicate"),
        ({"camera_names": ["top", ""]}, ValueError, "camera_names"),
        # ACTConfig's own validation still runs:
        ({"n_action_steps": 60}, ValueError, "chunk size is the upper bound"),
        ({"vision_backbone": "vit_b_16"}, ValueError, "ResNet"),
        ({"n_obs_steps": 2}, ValueError, "observation steps"),
        ({"temporal_ensemble_coeff": 0.01, "n_action_steps": 10}, NotImplementedError, "temporal ensembling"),
        # The simulated-time schedule for lerobot-eval:
        ({"inference_hz": 0.0}, ValueError, "inference_hz"),
        ({"inference_hz": 60.0}, ValueError, "inference_hz"),
        ({"inference_latency_s": -0.02}, ValueError, "inference_latency_s"),
        ({"inference_latency_s": float("nan")}, ValueError, "inference_latency_s"),
        ({"temporal_ensemble_coeff": 0.01, "inference_hz": 50.0}, ValueError, "temporal ensembling"),
        ({"inference_hz": 1.0, "chunk_size": 40}, ValueError, "more than `chunk_size`"),
        ({"inference_hz": 5.0, "inference_latency_s": 0.9}, ValueError, "more than `chunk_size`"),
    ],
)
def test_invalid_config_values_raise_clear_errors(overrides: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        WrenchACTConfig(device="cpu", **overrides)


def _stamped_chunks(policy: WrenchACTPolicy) -> list[int]:
    """Make `policy` predict chunks whose action k of inference n is n * 1000 + k (every axis); the steps at
    which it was queried."""
    queried: list[int] = []

    def predict(batch: dict) -> torch.Tensor:
        n = len(queried)
        queried.append(policy._step_schedule.step)
        stamps = n * 1000.0 + torch.arange(policy.config.chunk_size, dtype=torch.float32)
        return stamps[None, :, None].expand(1, -1, 7).clone()

    policy.predict_action_chunk = predict
    return queried


@pytest.mark.parametrize(("inference_hz", "steps_per_query"), [(50.0, 1), (5.0, 10), (1.0, 50)])
def test_inference_hz_queries_at_that_rate_and_runs_the_chunk_open_loop_between(
    inference_hz: float, steps_per_query: int
) -> None:
    policy = WrenchACTPolicy(_config(inference_hz=inference_hz, n_action_steps=1, **SMALL))
    queried = _stamped_chunks(policy)
    policy.reset()
    executed = [int(policy.select_action({})[0, 0]) for _ in range(100)]
    assert queried == list(range(0, 100, steps_per_query))
    assert executed == [(t // steps_per_query) * 1000 + t % steps_per_query for t in range(100)]
    policy.reset()  # a new episode queries at its first step again
    policy.select_action({})
    assert queried[-1] == 0 and len(queried) == 100 // steps_per_query + 1


def test_30_hz_queries_thirty_times_per_second_in_steps_of_two_two_one() -> None:
    policy = WrenchACTPolicy(_config(inference_hz=30.0, **SMALL))
    queried = _stamped_chunks(policy)
    policy.reset()
    for _ in range(50):
        policy.select_action({})
    assert len(queried) == 30
    assert [b - a for a, b in zip(queried[:6], queried[1:7], strict=True)] == [2, 2, 1, 2, 2, 1]


def test_inference_latency_executes_the_previous_chunk_s_action_for_now_until_the_new_one_arrives() -> None:
    # 61 ms at 50 Hz: a chunk is executable 4 steps after its observation; a query every step.
    policy = WrenchACTPolicy(_config(inference_hz=50.0, inference_latency_s=0.061, **SMALL))
    _stamped_chunks(policy)
    policy.reset()
    executed = [int(policy.select_action({})[0, 0]) for _ in range(10)]
    # Steps 0-4: the episode's first chunk (observed at step 0, the episode waited for it), index = step; from
    # step 5 on, the chunk observed 4 steps earlier, at its index 4.
    assert executed[:5] == [0, 1, 2, 3, 4]
    assert executed[5:] == [n * 1000 + 4 for n in range(1, 6)]


def test_wrench_act_is_stock_act_architecture() -> None:
    for sizes in ({}, SMALL):
        ours = WrenchACTPolicy(_config(**sizes))
        act_cfg = ACTConfig(
            device="cpu",
            pretrained_backbone_weights=None,
            chunk_size=50,
            n_action_steps=1,
            input_features=dict(ours.config.input_features),
            output_features=dict(ours.config.output_features),
            **sizes,
        )
        stock = ACTPolicy(act_cfg)
        ours_shapes = {k: tuple(v.shape) for k, v in ours.state_dict().items()}
        stock_shapes = {k: tuple(v.shape) for k, v in stock.state_dict().items()}
        assert ours_shapes == stock_shapes
        assert type(ours.model) is type(stock.model)

    # Same weights -> the very same predictions: nothing is added to ACT's forward pass.
    ours.load_state_dict(stock.state_dict(), strict=True)
    torch.manual_seed(0)
    batch = {k: torch.rand(2, *ft.shape) for k, ft in act_cfg.input_features.items()}
    torch.testing.assert_close(ours.predict_action_chunk(batch), stock.predict_action_chunk(batch))
    assert ours.predict_action_chunk(batch).shape == (2, 50, 7)


def test_feature_layout_other_than_the_wrench_setting_is_rejected_unless_disabled() -> None:
    inputs, outputs = make_wrench_act_features(H, W)
    six_d = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(6,))}
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        WrenchACTPolicy(WrenchACTConfig(device="cpu", input_features=inputs, output_features=six_d, **SMALL))
    two_cams = {k: v for k, v in inputs.items() if not k.endswith("wrist")}
    with pytest.raises(ValueError, match="cameras"):
        WrenchACTPolicy(WrenchACTConfig(device="cpu", input_features=two_cams, output_features=outputs, **SMALL))
    unchecked = WrenchACTConfig(
        device="cpu", input_features=two_cams, output_features=six_d, check_feature_layout=False, **SMALL
    )
    WrenchACTPolicy(unchecked)

    dataset_features = {
        "action": {"names": list(WRENCH_ACTION_NAMES)},
        "observation.state": {"names": list(STATE_NAMES)},
        **{f"observation.images.{c}": {"names": ["height", "width", "channels"]} for c in CAMERA_NAMES},
    }
    _config().set_dataset_feature_metadata(dataset_features)  # the recorded layout passes
    swapped = {**dataset_features, "action": {"names": list(reversed(WRENCH_ACTION_NAMES))}}
    with pytest.raises(ValueError, match="wrench_act layout"):
        _config().set_dataset_feature_metadata(swapped)


def test_local_backbone_weights_file_initialises_the_backbone_offline(tmp_path: Path) -> None:
    resnet = torchvision.models.resnet18(weights=None)
    with torch.no_grad():
        resnet.conv1.weight.fill_(0.25)
    weights = tmp_path / "resnet18_local.pth"
    torch.save(resnet.state_dict(), weights)

    policy = WrenchACTPolicy(_config(pretrained_backbone_weights_path=str(weights), **SMALL))
    for name, tensor in policy.model.backbone.state_dict().items():
        torch.testing.assert_close(tensor, resnet.state_dict()[name], msg=name)

    # Loading a checkpoint never reads the file again (the backbone is in the checkpoint).
    policy.save_pretrained(tmp_path / "ckpt")
    weights.unlink()
    loaded = WrenchACTPolicy.from_pretrained(tmp_path / "ckpt")
    torch.testing.assert_close(loaded.model.backbone.conv1.weight, resnet.conv1.weight)
    # ... but building from scratch with a missing file says so.
    with pytest.raises(FileNotFoundError, match="pretrained_backbone_weights_path"):
        WrenchACTPolicy(_config(pretrained_backbone_weights_path=str(weights), **SMALL))


def test_training_preset_is_acts_adamw_run_by_torchs_fused_kernel() -> None:
    preset, act = _config().get_optimizer_preset(), ACTConfig(device="cpu").get_optimizer_preset()
    assert preset.type == "adamw_fused"
    fields = ("lr", "betas", "eps", "weight_decay", "grad_clip_norm")
    assert [getattr(preset, f) for f in fields] == [getattr(act, f) for f in fields]
    parameter = [torch.nn.Parameter(torch.zeros(3))]
    assert preset.build(parameter).defaults["fused"] is True
    assert _config(optimizer_fused=False).get_optimizer_preset().build(parameter).defaults["fused"] is False


def test_fused_adamw_takes_the_same_steps_as_torchs_default_adamw() -> None:
    generator = torch.Generator().manual_seed(0)
    start = [torch.randn(64, 32, generator=generator), torch.randn(32, generator=generator)]
    grads = [[torch.randn(p.shape, generator=generator) for p in start] for _ in range(20)]

    def trained(fused: bool) -> list[torch.Tensor]:
        params = [torch.nn.Parameter(p.clone()) for p in start]
        optimizer = FusedAdamWConfig(lr=1e-3, weight_decay=1e-2, fused=fused).build(params)
        for step_grads in grads:
            for param, grad in zip(params, step_grads, strict=True):
                param.grad = grad.clone()
            optimizer.step()
        return [p.detach() for p in params]

    fused, default = trained(True), trained(False)
    for a, b, p0 in zip(fused, default, start, strict=True):
        assert (a - p0).abs().max() > 1e-3  # both moved: 20 steps of lr 1e-3
        torch.testing.assert_close(a, b, rtol=0.0, atol=1e-6)


def test_bf16_autocast_is_switched_off_on_a_cpu_without_bf16_instructions(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: False)
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: False)
    assert _config(use_amp=True).use_amp is False
    assert "no bf16 instructions" in caplog.text
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: True)
    assert _config(use_amp=True).use_amp is True
    assert _config(use_amp=False).use_amp is False


def test_training_config_files_parse_to_the_documented_settings() -> None:
    from lerobot.configs.train import TrainPipelineConfig

    smoke = TrainPipelineConfig.from_pretrained(str(SMOKE_CONFIG), cli_args=["--dataset.repo_id=local/x"])
    assert isinstance(smoke.policy, WrenchACTConfig)
    assert (smoke.steps, smoke.batch_size, smoke.policy.device) == (300, 8, "cpu")
    assert smoke.policy.push_to_hub is False and smoke.dataset.video_backend == "pyav"

    paper = TrainPipelineConfig.from_pretrained(str(PAPER_CONFIG), cli_args=["--policy.device=cpu"])
    assert isinstance(paper.policy, WrenchACTConfig)
    assert (paper.steps, paper.batch_size) == (150_000, 32)
    assert paper.policy.device == "cpu"  # "cuda" in the file, overridable on the command line
    assert json.loads(PAPER_CONFIG.read_text())["policy"]["device"] == "cuda"
    assert paper.policy.push_to_hub is False and paper.dataset.video_backend == "torchcodec"
    act = ACTConfig(device="cpu")
    for name in ARCHITECTURE_FIELDS:
        assert getattr(paper.policy, name) == getattr(act, name), name
        if name not in SMOKE_OPTIMIZER_OVERRIDES:
            assert getattr(smoke.policy, name) == getattr(act, name), name
    # The CPU smoke run is 600x shorter than the paper's: it trains at 10x ACT's learning rate.
    for name, value in SMOKE_OPTIMIZER_OVERRIDES.items():
        assert getattr(smoke.policy, name) == value, name

    # The CPU recipe (issue 10): a smaller ACT that sees the wrist camera and the state, 10 actions per inference.
    cpu = TrainPipelineConfig.from_pretrained(str(CPU_CONFIG), cli_args=["--dataset.repo_id=local/x"])
    assert isinstance(cpu.policy, WrenchACTConfig) and cpu.policy.device == "cpu"
    assert (cpu.steps, cpu.batch_size) == (1600, 8)
    assert cpu.policy.camera_names == ["wrist"] and cpu.policy.use_oracle_state is False
    assert (cpu.policy.dim_model, cpu.policy.dim_feedforward) == (256, 1024)
    assert (cpu.policy.n_encoder_layers, cpu.policy.n_vae_encoder_layers, cpu.policy.n_decoder_layers) == (2, 2, 1)
    assert (cpu.policy.chunk_size, cpu.policy.n_action_steps) == (50, 10)
    assert json.loads(CPU_CONFIG.read_text())["policy"]["use_amp"] is True  # bf16 where the CPU has it
    assert cpu.policy.use_amp is cpu_has_native_bf16()


# ---------------------------------------------------------------------------------------------------------------
# End to end through the real CLIs, on a dataset recorded with lerobot-record on the twin.
# ---------------------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("wrench_act_ds") / "ds"  # must not exist before recording
    proc = run_cli(
        "lerobot-record",
        "--robot.type=ur5e_follower",
        f"--robot.camera_height={H}",
        f"--robot.camera_width={W}",
        "--teleop.type=ur5e_bilateral_leader",
        f"--dataset.repo_id={REPO_ID}",
        f"--dataset.root={root}",
        "--dataset.fps=50",
        "--dataset.num_episodes=2",
        "--dataset.episode_time_s=3",
        "--dataset.reset_time_s=0.5",
        f"--dataset.single_task={TASK}",
        "--dataset.push_to_hub=false",
        "--dataset.no_stamp=true",
        "--dataset.rgb_encoder.vcodec=h264",
        "--play_sounds=false",
        timeout_s=300,
    )
    _assert_clean(proc)
    return root


@pytest.fixture(scope="module")
def trained_wrench_act(tiny_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("wrench_act_train") / "out"
    proc = run_cli(
        "lerobot-train",
        "--policy.type=wrench_act",
        *_train_args(tiny_dataset, out, "--steps=3", "--batch_size=2", "--save_freq=3", *SMALL_FLAGS),
        timeout_s=300,
    )
    return {"proc": proc, "out": out}


@pytest.mark.slow
def test_lerobot_train_cli_trains_wrench_act_offline(trained_wrench_act: dict) -> None:
    _assert_clean(trained_wrench_act["proc"])
    assert "step:3" in trained_wrench_act["proc"].stdout
    ckpt = _assert_checkpoint(trained_wrench_act["out"], 3, "wrench_act")
    config = json.loads((ckpt / "config.json").read_text())
    assert config["pretrained_backbone_weights"] is None
    assert config["output_features"]["action"]["shape"] == [7]
    assert config["input_features"]["observation.state"]["shape"] == [19]


@pytest.mark.slow
def test_train_from_config_file_works(tiny_dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = run_cli(
        "lerobot-train",
        f"--config_path={SMOKE_CONFIG}",
        f"--dataset.repo_id={REPO_ID}",
        f"--dataset.root={tiny_dataset}",
        "--steps=2",
        "--num_workers=0",  # the file's 2 spawn workers only cost start-up time for 2 steps
        f"--output_dir={out}",
        timeout_s=300,
    )
    _assert_clean(proc)
    ckpt = _assert_checkpoint(out, 2, "wrench_act")
    train_config = json.loads((ckpt / "train_config.json").read_text())
    assert train_config["batch_size"] == 8 and train_config["steps"] == 2
    assert train_config["policy"]["dim_model"] == 512  # the file keeps ACT's architecture


@pytest.mark.slow
def test_cpu_recipe_trains_from_its_config_file_on_the_wrist_camera_alone_and_resumes(
    tiny_dataset: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    proc = run_cli(
        "lerobot-train",
        f"--config_path={CPU_CONFIG}",
        f"--dataset.repo_id={REPO_ID}",
        f"--dataset.root={tiny_dataset}",
        "--steps=2",
        "--batch_size=2",
        "--num_workers=0",
        f"--output_dir={out}",
        timeout_s=300,
    )
    _assert_clean(proc)
    ckpt = _assert_checkpoint(out, 2, "wrench_act")
    config = json.loads((ckpt / "config.json").read_text())
    assert sorted(config["input_features"]) == ["observation.images.wrist", "observation.state"]
    assert config["dim_model"] == 256 and config["n_action_steps"] == 10
    assert config["use_amp"] is cpu_has_native_bf16()
    train_config = json.loads((ckpt / "train_config.json").read_text())
    assert (train_config["optimizer"]["type"], train_config["optimizer"]["fused"]) == ("adamw_fused", True)

    # The saved train config names our optimizer type: resuming parses it and loads the fused optimizer's state.
    proc = run_cli(
        "lerobot-train",
        f"--config_path={ckpt / 'train_config.json'}",
        "--resume=true",
        "--steps=3",
        "--save_freq=3",
        timeout_s=300,
    )
    _assert_clean(proc)
    resumed = _assert_checkpoint(out, 3, "wrench_act")
    assert json.loads((resumed / "train_config.json").read_text())["optimizer"]["type"] == "adamw_fused"


@pytest.mark.slow
def test_stock_act_trains_on_the_same_dataset(tiny_dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = run_cli(
        "lerobot-train",
        "--policy.type=act",
        "--policy.pretrained_backbone_weights=null",  # ACT's default downloads ImageNet weights
        "--policy.chunk_size=50",
        "--policy.n_action_steps=1",
        *_train_args(tiny_dataset, out, "--steps=2", "--batch_size=2", "--save_freq=2", *SMALL_FLAGS),
        timeout_s=300,
    )
    _assert_clean(proc)
    ckpt = _assert_checkpoint(out, 2, "act")
    assert json.loads((ckpt / "config.json").read_text())["pretrained_backbone_weights"] is None


@pytest.mark.slow
def test_checkpoint_loads_and_predicts_finite_7d_actions(trained_wrench_act: dict, tiny_dataset: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    _assert_clean(trained_wrench_act["proc"])
    ckpt = trained_wrench_act["out"] / "checkpoints" / "000003" / "pretrained_model"
    policy = WrenchACTPolicy.from_pretrained(ckpt)
    assert isinstance(policy.config, WrenchACTConfig) and policy.config.device == "cpu"
    preprocessor, postprocessor = make_pre_post_processors(policy.config, pretrained_path=str(ckpt))

    dataset = LeRobotDataset(REPO_ID, root=tiny_dataset, video_backend="pyav")
    frame = dataset[len(dataset) // 2]
    observation = {key: frame[key] for key in policy.config.input_features}
    assert observation["observation.images.top"].shape == (3, H, W)
    batch = preprocessor(observation)

    policy.reset()
    for _ in range(3):  # n_action_steps=1: every call re-infers a chunk and returns its first action
        action = postprocessor(policy.select_action(batch))
        assert action.shape == (1, 7)
        assert torch.isfinite(action).all()
    chunk = policy.predict_action_chunk(batch)
    assert chunk.shape == (1, 50, 7) and torch.isfinite(chunk).all()
