"""The study's cells: one policy evaluated on one task (optionally at a reduced inference rate), its rollouts'
outcomes, and the small JSON file a finished cell leaves behind (`<task>__<policy>[__<hz>hz].json`)."""

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

# The four policies of the paper's Table I: (dataset's interface, action space).
POLICIES: dict[str, tuple[str, str]] = {
    "BW": ("bilateral", "wrench"),
    "BP": ("bilateral", "pose"),
    "VW": ("vr", "wrench"),
    "VP": ("vr", "pose"),
}


@dataclass(frozen=True)
class EpisodeOutcome:
    """One evaluation rollout: its scene seed, whether the task's success rule held, and the 99th percentile of
    the measured TCP force magnitude over the rollout (N)."""

    seed: int
    success: bool
    p99_force_n: float


@dataclass
class CellResult:
    """A policy's rollouts on one task. `inference_hz` None: the recipe's nominal rate (re-inference every
    `n_action_steps`); a number: the inference-frequency ablation's rate (Hz)."""

    task: str
    policy: str
    episodes: list[EpisodeOutcome]
    inference_hz: float | None = None
    meta: dict = field(default_factory=dict)  # scale, commit, command, wall times: carried, never analysed

    def __post_init__(self) -> None:
        if self.policy not in POLICIES:
            raise ValueError(f"unknown policy {self.policy!r}; the study's policies are {list(POLICIES)}")
        self.episodes = [e if isinstance(e, EpisodeOutcome) else EpisodeOutcome(**e) for e in self.episodes]

    @property
    def successes(self) -> int:
        return sum(e.success for e in self.episodes)

    @property
    def trials(self) -> int:
        return len(self.episodes)

    @property
    def file_name(self) -> str:
        rate = "" if self.inference_hz is None else f"__{self.inference_hz:g}hz"
        return f"{self.task}__{self.policy}{rate}.json"

    def write(self, directory: Path) -> Path:
        path = Path(directory) / self.file_name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(asdict(self), indent=1) + "\n")
        return path


def read_cell(path: Path) -> CellResult:
    """The cell in the file `path` (written by `CellResult.write`)."""
    return CellResult(**json.loads(Path(path).read_text()))


def read_cells(directory: Path) -> list[CellResult]:
    """Every finished cell under `directory` (files written by `CellResult.write`)."""
    return [read_cell(p) for p in sorted(Path(directory).glob("*__*.json"))]


def find(cells: list[CellResult], task: str, policy: str, inference_hz: float | None = None) -> CellResult | None:
    for cell in cells:
        if (cell.task, cell.policy, cell.inference_hz) == (task, policy, inference_hz):
            return cell
    return None
