"""A device calibration (a dataclass) as the JSON file LeRobot keeps it in, written and read with draccus as
LeRobot's own devices do."""

from pathlib import Path
from typing import TypeVar

import draccus

Calibration = TypeVar("Calibration")


def read_calibration(kind: type[Calibration], path: Path) -> Calibration:
    with open(path) as f, draccus.config_type("json"):
        return draccus.load(kind, f)


def write_calibration(calibration: object, path: Path) -> None:
    with open(path, "w") as f, draccus.config_type("json"):
        draccus.dump(calibration, f, indent=4)
