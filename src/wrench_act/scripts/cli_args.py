"""Argument checking for the `wrench-act-*` commands: bad input is refused before any work starts, with one line
naming the argument, the value given and what is valid, and exit status 2. No traceback, unless the environment
sets `WRENCH_ACT_DEBUG=1` (then errors found after parsing show their traceback too)."""

import argparse
import ipaddress
import os
import sys
from collections.abc import Callable
from pathlib import Path

DEBUG_ENV = "WRENCH_ACT_DEBUG"
USAGE_ERROR = 2
INTERRUPTED = 130  # the shell's status for a command ended by SIGINT (Ctrl-C)


class InputError(ValueError):
    """Bad input found after parsing (e.g. a dataset with the wrong layout): one line, exit 2."""


class CliParser(argparse.ArgumentParser):
    """argparse, but an error is one line (`prog: error: argument --x: ...`), not the usage block and a line."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(USAGE_ERROR, f"{self.prog}: error: {message}\n")


def run(prog: str, main: Callable[[], None]) -> None:
    """Run a command's body; an `InputError` becomes one line and exit status 2, Ctrl-C one line and 130 (the
    body's own clean-up has run by then: what it saved stays saved)."""
    try:
        main()
    except KeyboardInterrupt:
        if os.environ.get(DEBUG_ENV) == "1":
            raise
        sys.stderr.write(f"{prog}: interrupted\n")
        raise SystemExit(INTERRUPTED) from None
    except InputError as exc:
        if os.environ.get(DEBUG_ENV) == "1":
            raise
        sys.stderr.write(f"{prog}: error: {exc}\n")
        raise SystemExit(USAGE_ERROR) from None


def _number(kind: type, text: str) -> int | float:
    try:
        return kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {'a whole number' if kind is int else 'a number'}") from None


def positive_int(text: str) -> int:
    value = _number(int, text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{value} is not positive (give 1 or more)")
    return value


def non_negative_int(text: str) -> int:
    value = _number(int, text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} is negative (give 0 or more)")
    return value


def positive_float(text: str) -> float:
    value = _number(float, text)
    if not value > 0.0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{value} is not a positive finite number")
    return value


def loopback_host(text: str) -> str:
    try:
        address = ipaddress.ip_address(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an IP address (give a loopback one, 127.x.x.x)") from None
    if not address.is_loopback:
        raise argparse.ArgumentTypeError(f"{text} is not a loopback address: the fake serves 127.x.x.x only")
    return text


def dataset_dir(text: str) -> Path:
    """A local LeRobot dataset folder: it must exist and hold `meta/info.json` (never looked up on the hub)."""
    path = Path(text)
    if not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is not a folder (a local LeRobot dataset; nothing is fetched)")
    if not (path / "meta" / "info.json").is_file():
        raise argparse.ArgumentTypeError(f"{text} holds no LeRobot dataset (no meta/info.json)")
    return path


def existing_file(text: str) -> Path:
    path = Path(text)
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"{text} is not a file")
    return path


def output_dir(marker: str | None) -> Callable[[str], Path]:
    """An output folder: absent, empty, or (when `marker` is given) holding this command's own earlier output,
    recognised by the file or folder `marker` inside it, which the command then resumes. It must be creatable."""

    def check(text: str) -> Path:
        path = Path(text)
        if path.exists():
            if not path.is_dir():
                raise argparse.ArgumentTypeError(f"{text} is a file, not a folder")
            if any(path.iterdir()) and (marker is None or not (path / marker).exists()):
                what = f" (no {marker} from an earlier run to resume)" if marker else ""
                raise argparse.ArgumentTypeError(f"{text} holds something else{what}; give an empty or new folder")
        _check_creatable(path, text)
        return path

    return check


def new_dir(text: str) -> Path:
    """An output folder that does not exist yet and can be created."""
    path = Path(text)
    if path.exists():
        raise argparse.ArgumentTypeError(f"{text} exists; give a new folder")
    _check_creatable(path, text)
    return path


def new_file(suffix: str) -> Callable[[str], Path]:
    """An output file that does not exist yet, ends in `suffix` (for example ".safetensors") and can be created."""

    def check(text: str) -> Path:
        path = Path(text)
        if path.suffix != suffix:
            raise argparse.ArgumentTypeError(f"{text} does not end in {suffix}")
        if path.exists():
            raise argparse.ArgumentTypeError(f"{text} exists; give a new file")
        _check_creatable(path.parent, text)
        return path

    return check


def _check_creatable(path: Path, text: str) -> None:
    ancestor = path
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise argparse.ArgumentTypeError(f"{text} cannot be created: {ancestor} is a file")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{text} cannot be created: {ancestor} is not writable")
