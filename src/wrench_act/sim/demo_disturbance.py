"""A disturbance on the follower while the twin's experts demonstrate, so the demonstrations show recoveries.

Imitation learning from an expert who never leaves its path has no samples of the states a policy's small errors
lead to, and of what to do there (covariate shift). Following DART (Laskey et al., CoRL 2017), the generator adds
a random force to what the follower executes, while the dataset records the operator's own command: the expert
feels the follower pushed off its path and corrects, and the labels are its corrections, never the noise.

The force is an Ornstein-Uhlenbeck process (base frame, N): each axis has standard deviation `force_std_n` and
correlation time `time_constant_s`, so it pushes like a slow, unsteady hand rather than sensor noise. A pose action
is disturbed by the pose offset that the impedance law turns into the same force, dx = F / Kp, so both action
spaces see the same push.
"""

from dataclasses import dataclass

import numpy as np

from wrench_act.control.impedance import ImpedanceGains
from wrench_act.features import POSE_NAMES, WRENCH_NAMES

# Seeds of the disturbance, apart from the scene's (an episode's scene seed with this salt).
_SEED_SALT = 0xD157


@dataclass(frozen=True)
class DemoDisturbance:
    """The disturbance force: per-axis standard deviation (N, base frame) and correlation time (s); 0 N: none."""

    force_std_n: float = 0.0
    time_constant_s: float = 0.3

    def __post_init__(self) -> None:
        if not (np.isfinite(self.force_std_n) and self.force_std_n >= 0.0):
            raise ValueError(f"disturbance force_std_n must be finite and >= 0 N, got {self.force_std_n}")
        if not (np.isfinite(self.time_constant_s) and self.time_constant_s > 0.0):
            raise ValueError(f"disturbance time_constant_s must be finite and > 0 s, got {self.time_constant_s}")


class DisturbanceForce:
    """One episode's disturbance force, stepped once per control period; reproducible from the scene seed."""

    def __init__(self, spec: DemoDisturbance, seed: int, period_s: float) -> None:
        self._std_n = spec.force_std_n
        self._decay = float(np.exp(-period_s / spec.time_constant_s))
        self._rng = np.random.default_rng([seed, _SEED_SALT])
        # Stationary from the first step: the episode starts with a push of the process's own size.
        self.force_n = self._std_n * self._rng.standard_normal(3)

    def disturb(self, action: dict[str, float], impedance: ImpedanceGains) -> dict[str, float]:
        """`action` as the follower executes it this period: with the next push added (`disturbed_action`), or
        unchanged when the disturbance is off."""
        return action if self._std_n == 0.0 else disturbed_action(action, self.step(), impedance)

    def step(self) -> np.ndarray:
        """The next force (3,) in N, base frame; its stationary standard deviation is `force_std_n` per axis."""
        innovation = self._std_n * np.sqrt(1.0 - self._decay**2) * self._rng.standard_normal(3)
        self.force_n = self._decay * self.force_n + innovation
        return self.force_n


def disturbed_action(action: dict[str, float], force_n: np.ndarray, impedance: ImpedanceGains) -> dict[str, float]:
    """`action` (wrench or pose, by its names) with the disturbance force `force_n` (N, base frame) added: to the
    commanded force, or as the target offset F / Kp (m) that the impedance law turns into that force."""
    out = dict(action)
    if WRENCH_NAMES[0] in out:
        for name, force in zip(WRENCH_NAMES[:3], force_n, strict=True):
            out[name] = float(out[name]) + float(force)
    elif POSE_NAMES[0] in out:
        for name, force, kp in zip(POSE_NAMES[:3], force_n, impedance.kp_linear_n_m, strict=True):
            out[name] = float(out[name]) + float(force) / kp
    else:
        raise ValueError(f"cannot disturb an action with names {sorted(out)}: neither wrench nor pose")
    return out
