"""The `wrench-act-*` commands' one CLI framework: a config dataclass parsed by draccus, as LeRobot's CLIs parse
theirs (`--num_episodes=3`, `--config_path=file.json`). Bad input is refused before any work starts, with one line
naming the argument, the value given and what is valid, and exit status 2. No traceback, unless the environment
sets `WRENCH_ACT_DEBUG=1` (then errors found after parsing show their traceback too).

A field's check is data on the field (`flag(50, check=positive)`); `parse_config` runs it after draccus has
decoded the value. For one release the earlier argparse spellings are accepted too: `--num_episodes 3`, a bare
boolean `--push_to_hub`, and a list as separate values `--tasks peg_insertion pen_writing`.
"""

import dataclasses
import ipaddress
import os
import sys
import typing
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

DEBUG_ENV = "WRENCH_ACT_DEBUG"
USAGE_ERROR = 2
INTERRUPTED = 130  # the shell's status for a command ended by SIGINT (Ctrl-C)
CHECK = "check"

T = TypeVar("T")
Check = Callable[[Any], None]


class InputError(ValueError):
    """Bad input found after parsing (e.g. a dataset with the wrong layout): one line, exit 2."""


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


def usage_error(prog: str, message: str) -> typing.NoReturn:
    """One line, `prog: error: message`, and exit status 2."""
    sys.stderr.write(f"{prog}: error: {' '.join(str(message).split())}\n")
    raise SystemExit(USAGE_ERROR)


def flag(default: Any = dataclasses.MISSING, *, check: Check | None = None, default_factory: Any = dataclasses.MISSING):
    """A config field whose value `check` accepts (it raises `ValueError` saying what is valid)."""
    metadata = {CHECK: check} if check is not None else {}
    return dataclasses.field(default=default, default_factory=default_factory, metadata=metadata)


def parse_config(config_class: type[T], argv: Sequence[str] | None, prog: str) -> T:
    """`argv` (default: the command line) as a `config_class`, through draccus; then every field's check, and the
    config's own `check()` if it has one (for rules across fields). Any error: `usage_error`."""
    from draccus.argparsing import ArgumentParser

    args = legacy_spellings(config_class, list(sys.argv[1:] if argv is None else argv))
    parser = ArgumentParser(config_class=config_class, prog=prog)
    parser.parser.error = lambda message: usage_error(prog, message)
    try:
        config = parser.parse_args(args)
    except SystemExit:
        raise
    except Exception as exc:  # draccus's decoding errors and the dataclass's own __post_init__ errors
        if os.environ.get(DEBUG_ENV) == "1":
            raise
        usage_error(prog, _root_cause(exc))
    for f in dataclasses.fields(config):
        check = f.metadata.get(CHECK)
        if check is None:
            continue
        try:
            check(getattr(config, f.name))
        except ValueError as exc:
            usage_error(prog, f"argument --{f.name}: {exc}")
    cross_check = getattr(config, "check", None)
    if callable(cross_check):
        try:
            cross_check()
        except ValueError as exc:
            usage_error(prog, str(exc))
    return config


def check_fields(config: Any, checks: dict[str, Check]) -> None:
    """Run `checks` (field name -> check) on fields a config inherits from a class it does not own; a failure is a
    `ValueError` naming the argument (for a config's `check()`)."""
    for name, check in checks.items():
        try:
            check(getattr(config, name))
        except ValueError as exc:
            raise ValueError(f"argument --{name}: {exc}") from None


def _root_cause(exc: BaseException) -> str:
    """The innermost error's message, after the argument it concerns: draccus wraps a field's own error in its
    "Failed when parsing" lines."""
    from draccus.utils import DecodingError

    argument = ""
    while True:
        if isinstance(exc, DecodingError) and exc.key_path and not argument:
            argument = "argument --" + ".".join(str(k) for k in exc.key_path) + ": "
        if exc.__cause__ is None and exc.__context__ is None:
            break
        exc = exc.__cause__ or exc.__context__
    message = exc.message if isinstance(exc, DecodingError) else str(exc)
    return argument + message


def legacy_spellings(config_class: type, args: list[str]) -> list[str]:
    """The earlier argparse spellings of `args` in draccus's: `--a-b` is `--a_b`, a bare boolean flag is
    `--flag=true`, and a list given as separate values (or one, `--items=x`) is `--items=[x,y]`. Draccus's own
    spellings pass as given."""
    hints = typing.get_type_hints(config_class)
    out: list[str] = []
    i = 0
    while i < len(args):
        arg = args[i]
        i += 1
        if not arg.startswith("--") or arg in ("--help", "-h"):
            out.append(arg)
            continue
        name, eq, value = arg[2:].partition("=")
        name = name.replace("-", "_")
        kind = hints.get(name)
        if not eq and kind is bool and (i == len(args) or args[i].startswith("--")):
            out.append(f"--{name}=true")
        elif typing.get_origin(kind) is list and not value.startswith("["):
            values = [value] if eq else []
            while i < len(args) and not args[i].startswith("--"):
                values.append(args[i])
                i += 1
            out.append(f"--{name}=[{','.join(values)}]")
        else:
            out.append(f"--{name}{eq}{value}")
    return out


# ------------------------------------------------------------------------------------------- field checks
def positive(value: float) -> None:
    if not value > 0 or value == float("inf"):
        valid = "1 or more" if isinstance(value, int) else "a positive finite number"
        raise ValueError(f"{value} is not positive (give {valid})")


def non_negative(value: float) -> None:
    if value < 0:
        raise ValueError(f"{value} is negative (give 0 or more)")


def unless_none(check: Check) -> Check:
    """`check`, for a value that may also be left unset (None)."""

    def checked(value: Any) -> None:
        if value is not None:
            check(value)

    return checked


def one_of(choices: Sequence[str]) -> Check:
    def check(value: str | list[str]) -> None:
        for item in value if isinstance(value, list) else [value]:
            if item not in choices:
                raise ValueError(f"{item!r} is not one of {list(choices)}")

    return check


def loopback_host(value: str | None) -> None:
    if value is None:
        return
    try:
        address = ipaddress.ip_address(value)
    except ValueError:
        raise ValueError(f"{value!r} is not an IP address (give a loopback one, 127.x.x.x)") from None
    if not address.is_loopback:
        raise ValueError(f"{value} is not a loopback address: the fake serves 127.x.x.x only")


def dataset_dir(path: Path) -> None:
    """A local LeRobot dataset folder: it must exist and hold `meta/info.json` (never looked up on the hub)."""
    if not path.is_dir():
        raise ValueError(f"{path} is not a folder (a local LeRobot dataset; nothing is fetched)")
    if not (path / "meta" / "info.json").is_file():
        raise ValueError(f"{path} holds no LeRobot dataset (no meta/info.json)")


def existing_file(path: Path | None) -> None:
    if path is not None and not path.is_file():
        raise ValueError(f"{path} is not a file")


def output_dir(marker: str | tuple[str, ...] | None) -> Check:
    """An output folder: absent, empty, or (when `marker` is given) holding this command's own earlier output,
    recognised by the file or folder `marker` (or any of several) inside it, which the command then resumes. It
    must be creatable."""
    markers = (marker,) if isinstance(marker, str) else marker or ()

    def check(path: Path | None) -> None:
        if path is None:
            return
        if path.exists():
            if not path.is_dir():
                raise ValueError(f"{path} is a file, not a folder")
            if any(path.iterdir()) and not any((path / m).exists() for m in markers):
                what = f" (no {' or '.join(markers)} from an earlier run to resume)" if markers else ""
                raise ValueError(f"{path} holds something else{what}; give an empty or new folder")
        _check_creatable(path)

    return check


def new_dir(path: Path) -> None:
    """An output folder that does not exist yet and can be created."""
    if path.exists():
        raise ValueError(f"{path} exists; give a new folder")
    _check_creatable(path)


def new_file(suffix: str) -> Check:
    """An output file that does not exist yet, ends in `suffix` (for example ".safetensors") and can be created."""

    def check(path: Path) -> None:
        if path.suffix != suffix:
            raise ValueError(f"{path} does not end in {suffix}")
        if path.exists():
            raise ValueError(f"{path} exists; give a new file")
        _check_creatable(path.parent)

    return check


def _check_creatable(path: Path) -> None:
    ancestor = path
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ValueError(f"{path} cannot be created: {ancestor} is a file")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ValueError(f"{path} cannot be created: {ancestor} is not writable")
