"""bench/stats.py on cases with known answers: Student-t intervals, paired t-tests, Holm's
correction, site confusion counts and rates (Wilson intervals: test_study.py)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from robdvt.bench.stats import (
    confusion,
    holm_significant,
    mean_ci,
    paired_p_value,
    rates,
)
from robdvt.exam.verdict import COMPRESSIBLE, INCONCLUSIVE, NON_COMPRESSIBLE


def test_mean_ci_is_student_t():
    values = [1.0, 2.0, 3.0, 4.0]
    result = mean_ci(values)
    # t(0.975, 3) = 3.182; std (ddof 1) = 1.291; half-width = 3.182 · 1.291 / 2 = 2.054.
    assert result["mean"] == pytest.approx(2.5)
    assert result["ci"] == pytest.approx(3.182446 * np.std(values, ddof=1) / 2, rel=1e-6)
    assert result["ci"] == pytest.approx(2.054, abs=1e-3)
    assert mean_ci([5.0]) == {"mean": 5.0, "ci": None, "n": 1}
    assert mean_ci([])["mean"] is None


def test_holm_rejects_in_order_and_stops_at_the_first_failure():
    # α = 0.05, 4 hypotheses: thresholds 0.0125, 0.0167, 0.025, 0.05 for the sorted p-values.
    assert holm_significant([0.01, 0.04, 0.03, 0.005]) == [True, False, False, True]
    assert holm_significant([0.001, 0.013, 0.02, 0.04]) == [True, True, True, True]
    assert holm_significant([0.03, 0.001]) == [True, True]   # 0.001 ≤ 0.025, then 0.03 ≤ 0.05
    assert holm_significant([0.03, 0.03]) == [False, False]  # 0.03 > 0.025 stops at once
    assert holm_significant([0.2, 0.3]) == [False, False]


def test_paired_p_value_is_the_one_sample_t_test_of_the_differences():
    differences = [0.1, 0.3, 0.2, 0.4]
    assert paired_p_value(differences) == pytest.approx(stats.ttest_1samp(differences, 0).pvalue)
    # mean 0.25, std 0.129, t = 0.25 / (0.129 / 2) = 3.873 with 3 degrees of freedom: p = 0.0305
    assert paired_p_value(differences) == pytest.approx(0.0305, abs=5e-4)
    assert paired_p_value([0.2, 0.2, 0.2]) == 0.0 and paired_p_value([0.0, 0.0]) == 1.0
    assert paired_p_value([0.5]) == 1.0


def test_confusion_counts_conclusive_sites_with_non_compressible_positive():
    truth = [True, True, False, False, False, True, None]
    verdicts = [NON_COMPRESSIBLE, COMPRESSIBLE, COMPRESSIBLE, NON_COMPRESSIBLE, INCONCLUSIVE,
                INCONCLUSIVE, COMPRESSIBLE]
    counts = confusion(truth, verdicts)
    assert counts == {"tp": 1, "fn": 1, "tn": 1, "fp": 1, "inconclusive": 3}


def test_rates_are_sensitivity_and_specificity():
    assert rates({"tp": 9, "fn": 1, "tn": 18, "fp": 2, "inconclusive": 4}) == \
        pytest.approx({"sensitivity": 0.9, "specificity": 0.9})
    assert rates({"tp": 0, "fn": 0, "tn": 3, "fp": 0, "inconclusive": 0})["sensitivity"] is None
