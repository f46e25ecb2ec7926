"""Interval estimates for a study's clinical figures."""

from __future__ import annotations

import math

from scipy import stats

CONFIDENCE = 0.95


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
