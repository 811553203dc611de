"""A result names the commit of the code that ran, wherever the command was started from."""

import subprocess
from pathlib import Path

import wrench_act
from wrench_act.provenance import git_commit, provenance

PACKAGE = Path(wrench_act.__file__).resolve().parent


def _new_repository(path: Path) -> None:
    subprocess.run(["git", "init", "-q", str(path)], check=True)
    identity = ["-c", "user.email=test@example.com", "-c", "user.name=test"]
    subprocess.run(["git", "-C", str(path), *identity, "commit", "-q", "--allow-empty", "-m", "x"], check=True)


def test_the_commit_is_the_checkout_the_package_is_imported_from_not_the_working_directory(
    tmp_path: Path, monkeypatch
) -> None:
    other = tmp_path / "other_checkout"
    other.mkdir()
    _new_repository(other)
    monkeypatch.chdir(other)
    package_head = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=PACKAGE, capture_output=True, text=True, check=True
    ).stdout.strip()
    assert git_commit().removesuffix("-dirty") == package_head
    assert git_commit(other) != package_head


def test_a_copy_of_the_package_that_its_checkout_does_not_track_has_an_unknown_commit(
    tmp_path: Path, monkeypatch
) -> None:
    """An installed wheel in a virtual environment inside some repository is not that repository's code."""
    import wrench_act.provenance as provenance

    repo = tmp_path / "repo"
    copy = repo / ".venv" / "site-packages" / "wrench_act"
    copy.mkdir(parents=True)
    (copy / "__init__.py").write_text("")
    _new_repository(repo)
    monkeypatch.setattr(provenance, "PACKAGE_DIR", copy)
    assert provenance.git_commit() == "unknown"


def test_a_result_names_the_instruction_set_torch_s_cpu_kernels_ran_on() -> None:
    """CPU kernels of another instruction set may sum in another order, so training from the same data and seed
    can differ between machines: the result says which kernels ran, as torch dispatched them in this process."""
    import torch

    machine = provenance()["machine"]
    assert machine["torch_cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    assert machine["cpu_model"] and machine["cpu_model"] != "unknown"
