"""Every `wrench-act-*` command parses its flags with draccus, as LeRobot's CLIs do; the earlier argparse
spellings parse to the same config for one release."""

from pathlib import Path

import pytest

from wrench_act.scripts.generate import GenerateConfig
from wrench_act.scripts.generate_study import StudyDataConfig


@pytest.mark.parametrize(
    ("config_class", "draccus_args", "argparse_args"),
    [
        (
            GenerateConfig,
            ["--repo_id=local/x", "--root=/tmp/wa_new", "--num_episodes=4", "--object_labels=true", "--seed=3"],
            ["--repo-id", "local/x", "--root", "/tmp/wa_new", "--num-episodes", "4", "--object-labels", "--seed=3"],
        ),
        (
            StudyDataConfig,
            ["--root=/tmp/wa_new", "--tasks=[peg_insertion,pen_writing]", "--styles=[vr]", "--convert=true"],
            ["--root=/tmp/wa_new", "--tasks", "peg_insertion", "pen_writing", "--styles=vr", "--convert"],
        ),
    ],
)
def test_earlier_argparse_spellings_parse_to_the_same_config(config_class, draccus_args, argparse_args) -> None:
    from wrench_act.scripts.cli_args import parse_config

    new, old = parse_config(config_class, draccus_args, "test"), parse_config(config_class, argparse_args, "test")
    assert new == old
    assert isinstance(new.root, Path)


def test_a_config_file_gives_the_flags_as_lerobot_configs_do(tmp_path: Path) -> None:
    """`--config_path=file.json` sets the fields; a flag on the command line overrides the file."""
    from wrench_act.scripts.cli_args import parse_config

    config = tmp_path / "generate.json"
    config.write_text('{"repo_id": "local/from_file", "root": "/tmp/wa_new", "num_episodes": 7}')
    parsed = parse_config(GenerateConfig, [f"--config_path={config}", "--num_episodes=9"], "test")
    assert (parsed.repo_id, parsed.num_episodes) == ("local/from_file", 9)
