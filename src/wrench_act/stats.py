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
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == trials else min(1.0, centre + half)
    return lo, hi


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


def two_proportion_z_test(successes_a: int, n_a: int, successes_b: int, n_b: int) -> float:
    """Two-sided p-value of H0: p_a == p_b, pooled two-proportion z-test."""
    if n_a <= 0 or n_b <= 0:
        raise ValueError("both groups need at least one trial")
    pooled = (successes_a + successes_b) / (n_a + n_b)
    se = math.sqrt(pooled * (1 - pooled) * (1 / n_a + 1 / n_b))
    if se == 0.0:
        return 1.0
    z = (successes_a / n_a - successes_b / n_b) / se
    return math.erfc(abs(z) / math.sqrt(2.0))


def fisher_exact_test(successes_a: int, n_a: int, successes_b: int, n_b: int) -> float:
    """Two-sided p-value of Fisher's exact test on the 2 x 2 table (sum of tables no more likely than observed)."""
    row, col, total = n_a, successes_a + successes_b, n_a + n_b

    def probability(k: int) -> float:
        return math.comb(col, k) * math.comb(total - col, row - k) / math.comb(total, row)

    observed = probability(successes_a)
    lo, hi = max(0, row + col - total), min(row, col)
    p = sum(probability(k) for k in range(lo, hi + 1) if probability(k) <= observed * (1 + 1e-9))
    return min(1.0, p)


def compare_success_rates(successes_a: int, n_a: int, successes_b: int, n_b: int) -> tuple[str, float]:
    """The paper's test choice: Fisher's exact test if any expected cell count is below 5, else the z-test."""
    total, succ = n_a + n_b, successes_a + successes_b
    expected = [n * s / total for n in (n_a, n_b) for s in (succ, total - succ)]
    if min(expected) < 5.0:
        return "fisher", fisher_exact_test(successes_a, n_a, successes_b, n_b)
    return "z", two_proportion_z_test(successes_a, n_a, successes_b, n_b)


def mcnemar_exact_test(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value for two policies run on the same seeds.

    `only_a`: seeds that only policy A solved; `only_b`: seeds that only B solved. Seeds both (or neither) solved
    carry no information on the difference. Under H0 each discordant seed is A's with probability 1/2.
    """
    if only_a < 0 or only_b < 0:
        raise ValueError("discordant counts cannot be negative")
    n, k = only_a + only_b, min(only_a, only_b)
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2**n
    return min(1.0, 2.0 * tail)
