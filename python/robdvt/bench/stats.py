"""The benchmarks' statistics, in one place (each has a known-answer test).

    mean_ci(values)                  mean and the half-width of its 95 % Student-t interval
    paired_p_value(differences)      two-sided one-sample t-test of paired differences against 0
    holm_significant(p_values)       Holm–Bonferroni rejections at family-wise level 5 %
    confusion(truth, verdicts)       site counts tp/fn/tn/fp/inconclusive (non-compressible is
                                     the positive finding)
    rates(counts)                    sensitivity and specificity of those counts
    wilson_interval(successes, n)    a proportion with its Wilson score 95 % interval
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
from scipy import stats

from robdvt.exam.verdict import INCONCLUSIVE, NON_COMPRESSIBLE

CONFIDENCE = 0.95


def mean_ci(values: list[float]) -> dict:
    """Mean and half-width of its CONFIDENCE interval (Student t; None below two values)."""
    array = np.asarray(values, dtype=float)
    if array.size == 0:
        return {"mean": None, "ci": None, "n": 0}
    half = None
    if array.size > 1:
        half = float(stats.t.ppf(0.5 + CONFIDENCE / 2, array.size - 1) * array.std(ddof=1)
                     / np.sqrt(array.size))
    return {"mean": float(array.mean()), "ci": half, "n": int(array.size)}


def holm_significant(p_values: list[float], alpha: float = 1 - CONFIDENCE) -> list[bool]:
    """Holm–Bonferroni: which of the hypotheses are rejected at family-wise level `alpha`."""
    order = np.argsort(p_values)
    significant = [False] * len(p_values)
    for rank, index in enumerate(order):
        if p_values[index] > alpha / (len(p_values) - rank):
            break
        significant[index] = True
    return significant


def paired_p_value(differences) -> float:
    """Two-sided p of a one-sample t-test of `differences` against 0 (1 below two values).
    Identical differences (to rounding, 1e-12) are certain: p = 0 unless they are zero."""
    difference = np.asarray(differences, dtype=float)
    if difference.size < 2:
        return 1.0
    if np.ptp(difference) <= 1e-12:
        return float(abs(difference[0]) < 1e-12)
    return float(stats.ttest_1samp(difference, 0.0).pvalue)


def confusion(truth: list[bool | None], verdicts: list[str]) -> dict:
    """Counts over conclusive sites with a truth; non-compressible is positive."""
    counts = Counter()
    for thrombosed, verdict in zip(truth, verdicts, strict=True):
        if thrombosed is None or verdict == INCONCLUSIVE:
            counts["inconclusive"] += 1
            continue
        positive = verdict == NON_COMPRESSIBLE
        counts[("tp" if positive else "fn") if thrombosed else ("fp" if positive else "tn")] += 1
    return {key: counts[key] for key in ("tp", "fn", "tn", "fp", "inconclusive")}


def rates(counts: dict) -> dict:
    """Sensitivity tp/(tp+fn) and specificity tn/(tn+fp); None without cases."""
    positives, negatives = counts["tp"] + counts["fn"], counts["tn"] + counts["fp"]
    return {"sensitivity": counts["tp"] / positives if positives else None,
            "specificity": counts["tn"] / negatives if negatives else None}


def wilson_interval(successes: int, trials: int, confidence: float = CONFIDENCE) -> dict:
    """The proportion successes/trials with its Wilson score interval (Wilson 1927; the interval
    of choice for a sensitivity near 1, where the normal one passes 1): {"estimate", "low",
    "high", "successes", "trials"}; the bounds are None without trials."""
    if successes < 0 or trials < 0 or successes > trials:
        raise ValueError(f"wilson_interval: expected 0 ≤ successes ≤ trials, got {successes} of "
                         f"{trials}")
    if not 0 < confidence < 1:
        raise ValueError(f"wilson_interval: confidence must be in (0, 1), got {confidence}")
    record = {"successes": successes, "trials": trials, "confidence": confidence}
    if trials == 0:
        return {**record, "estimate": None, "low": None, "high": None}
    z = stats.norm.ppf(0.5 + confidence / 2)
    p = successes / trials
    denominator = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    return {**record, "estimate": p, "low": max(0.0, centre - half), "high": min(1.0, centre + half)}
