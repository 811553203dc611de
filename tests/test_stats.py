"""Statistics for success rates: Wilson intervals, two-proportion z-test, Fisher's exact test."""

import pytest

from wrench_act.stats import (
    compare_success_rates,
    fisher_exact_test,
    mcnemar_exact_test,
    two_proportion_z_test,
    wilson_interval,
)


def test_wilson_interval_matches_the_textbook_value() -> None:
    # 37/50 (the paper's 74 %): Wilson 95 % interval 0.604 .. 0.841.
    lo, hi = wilson_interval(37, 50)
    assert lo == pytest.approx(0.6039, abs=1e-3) and hi == pytest.approx(0.8410, abs=1e-3)


def test_wilson_interval_stays_inside_zero_one_at_the_extremes() -> None:
    assert wilson_interval(0, 20)[0] == 0.0 and wilson_interval(0, 20)[1] == pytest.approx(0.161, abs=1e-3)
    assert wilson_interval(50, 50)[1] == 1.0 and wilson_interval(50, 50)[0] == pytest.approx(0.9287, abs=1e-3)


def test_z_test_matches_a_hand_computed_p_value() -> None:
    # 40/50 vs 20/50: pooled p = 0.6, se = 0.09798, z = 4.082, p = 4.47e-5.
    assert two_proportion_z_test(40, 50, 20, 50) == pytest.approx(4.47e-5, rel=0.01)
    assert two_proportion_z_test(25, 50, 25, 50) == pytest.approx(1.0)


def test_fisher_exact_test_matches_the_tea_tasting_table() -> None:
    # Fisher's lady tasting tea: 3 of 4 right in each group of 4 -> two-sided p = 0.4857.
    assert fisher_exact_test(3, 4, 1, 4) == pytest.approx(0.4857, abs=1e-4)


def test_paper_rule_uses_fisher_when_an_expected_count_is_below_five() -> None:
    # Peg insertion in the paper: 74 % (37/50) vs 6 % (3/50): expected failures 30 and successes 20 -> z-test;
    # 2 % vs 6 % (1/50 vs 3/50): expected successes 2 -> Fisher.
    assert compare_success_rates(37, 50, 3, 50)[0] == "z"
    test, p = compare_success_rates(1, 50, 3, 50)
    assert test == "fisher" and p > 0.05


def test_mcnemar_exact_test_is_the_two_sided_binomial_tail_of_the_discordant_seeds() -> None:
    # 1 seed only A solved, 6 only B: P = 2 * (C(7,0) + C(7,1)) / 2^7 = 16 / 128.
    assert mcnemar_exact_test(1, 6) == pytest.approx(0.125)
    assert mcnemar_exact_test(6, 1) == pytest.approx(0.125)
    assert mcnemar_exact_test(0, 0) == 1.0
    assert mcnemar_exact_test(3, 3) == 1.0
    assert mcnemar_exact_test(0, 10) == pytest.approx(2 / 1024)
