"""Evaluation statistics as pure functions: success-rate confidence intervals and contact-force percentiles."""

import math

import numpy as np


def force_percentile(force_norms_n: np.ndarray, percentile: float = 99.0) -> float:
    """Percentile of an episode's TCP force magnitudes (N); 0 for an empty episode."""
    arr = np.asarray(force_norms_n, dtype=float)
    return float(np.percentile(arr, percentile)) if arr.size else 0.0


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion; sound at 0 % and 100 % and for few trials."""
    if trials <= 0:
        raise ValueError("a success rate needs at least one trial")
    if not 0 <= successes <= trials:
        raise ValueError(f"successes ({successes}) must lie in [0, trials={trials}]")
    z = _normal_quantile(0.5 + confidence / 2.0)
    p = successes / trials
    denom = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _normal_quantile(q: float) -> float:
    """Inverse standard normal CDF by bisection on erf (accurate to 1e-10; no SciPy needed)."""
    lo, hi = -10.0, 10.0
    for _ in range(100):
        mid = (lo + hi) / 2.0
        if 0.5 * (1.0 + math.erf(mid / math.sqrt(2.0))) < q:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2.0
