"""The ultrasound servo's law (runtime/vein_servo.py) in closed loop with a scripted plant: the
controller's own path-offset limiter (robdvt._core.PathOffsetLimiter, stepped at 1 kHz), the
probe following the applied offset, and the vein observed at 30 Hz with the segmenter's delay.
Known answers from the law's first-order closed loop (module docstring): a 10 mm step is back
within 1 mm after the rate-limited 0.67 s plus ln(3.3)/k = 0.40 s plus the delay; a 2 mm/s ramp
is followed with a constant lag of v/k + deadband; a lost vein holds the offset; the deadband
keeps jitter out."""

from __future__ import annotations

import math

import numpy as np
import pytest
from robdvt_lcm import vessel_obs_t

from robdvt import _core
from robdvt.runtime.vein_servo import ServoLaw, ServoSettings, lateral_image_offset
from robdvt.sim.motion import recentring

TICK = 0.001           # s, the controller's period
FRAME = 1.0 / 30.0     # s, the US frame period
DELAY = 0.07           # s from a frame's acquisition to the servo's answer reaching the controller


def closed_loop(vein, seconds: float, lost=lambda t: False) -> dict:
    """The vein's lateral offset in the image (m) at every frame: vein(t) is where the vein lies
    relative to the unshifted path; the probe sits at the limiter's applied offset; each frame is
    answered DELAY s after its acquisition."""
    limiter = _core.PathOffsetLimiter(_core.path_offset_limits())
    law = ServoLaw()
    frames, errors, pending = [], [], []
    ticks_per_frame = round(FRAME / TICK)
    for k in range(round(seconds / TICK)):
        t = k * TICK
        if k % ticks_per_frame == 0:
            error = vein(t) - limiter.offset[0]
            frames.append(t)
            errors.append(error)
            pending.append((t + DELAY, t, None if lost(t) else error))
        while pending and pending[0][0] <= t + 1e-12:
            _, acquired, seen = pending.pop(0)
            assert limiter.want(law.update(acquired, seen), 0.0, 0)
        limiter.step(TICK)
    return {"t": np.array(frames), "offset": np.array(errors), "law": law, "limiter": limiter}


def test_a_10mm_step_is_back_within_1mm_as_the_first_order_loop_says():
    step_at = 1.0
    run = closed_loop(lambda t: 0.010 if t >= step_at else 0.0, 6.0)
    timing = recentring(run)
    assert timing["left_band_at_s"] == pytest.approx(step_at, abs=FRAME)
    k = ServoSettings().gain
    rate_limited = (0.010 - ServoSettings().max_rate / k) / ServoSettings().max_rate  # 0.67 s
    expected = rate_limited + math.log(ServoSettings().max_rate / k / 0.001) / k + DELAY
    assert timing["back_within_band_after_s"] == pytest.approx(expected, abs=0.15)
    assert timing["back_within_band_after_s"] <= 2.0  # the target
    after = run["offset"][run["t"] > step_at + 2.0]
    assert np.abs(after).max() <= 0.0004  # settled inside the deadband's reach
    assert run["offset"].min() >= -0.0005  # no overshoot to the other side beyond 0.5 mm


def test_a_2mm_per_s_ramp_is_followed_with_the_lag_of_its_rate_over_the_gain():
    speed = 0.002
    run = closed_loop(lambda t: speed * max(t - 1.0, 0.0), 12.0)
    steady = run["offset"][run["t"] > 6.0]
    s = ServoSettings()
    expected = speed / s.gain + s.deadband  # constant: the delay adds no lag to a steady ramp
    assert steady.mean() == pytest.approx(expected, abs=0.0001)
    assert steady.max() - steady.min() < 0.0002
    assert np.abs(run["offset"]).max() <= 0.002  # the p95 target for a drift, everywhere


def test_the_offset_never_exceeds_the_controllers_limits_and_stops_at_the_total():
    run = closed_loop(lambda t: 0.040 if t >= 0.5 else 0.0, 5.0)
    assert run["limiter"].offset[0] == pytest.approx(0.025, abs=1e-12)
    assert run["law"].offset == pytest.approx(0.025, abs=1e-12)  # no wind-up beyond it
    assert run["offset"][-1] == pytest.approx(0.015, abs=1e-9)


def test_a_lost_vein_holds_the_offset():
    run = closed_loop(lambda t: 0.010 if t >= 0.5 else 0.0, 4.0, lost=lambda t: t >= 1.0)
    held = run["limiter"].offset[0]
    assert 0.003 < held < 0.007  # it had moved 0.5 s at ≤ 10 mm/s, then held
    assert run["law"].offset == pytest.approx(held, abs=1e-12)


def test_the_deadband_keeps_jitter_out_and_has_no_step_at_its_edge():
    law = ServoLaw()
    for k in range(300):
        law.update(k * FRAME, 0.00015 * (-1) ** k)  # ±0.15 mm: inside the 0.2 mm band
    assert law.offset == 0.0
    law = ServoLaw()
    law.update(0.0, 0.0)
    law.update(1.0 / 30.0, 0.00021)  # 0.01 mm beyond the band: 3/s · 0.01 mm · 1/30 s
    assert law.offset == pytest.approx(3.0 * 0.00001 / 30.0, rel=1e-9)


def test_a_long_pause_between_answers_integrates_only_max_gap():
    law = ServoLaw()
    law.update(0.0, 0.001)
    law.update(5.0, 0.001)  # 5 s later (a stalled segmenter): 0.1 s of it counts
    assert law.offset == pytest.approx(3.0 * 0.0008 * 0.1, rel=1e-9)


def test_its_defaults_are_the_controllers_limits():
    limits = _core.path_offset_limits()
    assert ServoSettings().max_rate == limits.max_rate
    assert ServoSettings().max_total == limits.max_total
    assert ServoSettings().bandwidth_hz < 30.0 / 10  # far below the observation rate


@pytest.mark.parametrize("field, value", [("gain", 0.0), ("max_rate", -1.0), ("deadband", -0.1),
                                          ("max_gap", math.nan)])
def test_bad_settings_name_the_field(field, value):
    with pytest.raises(ValueError, match=f"servo {field}"):
        ServoSettings(**{field: value})


def test_the_lateral_image_offset_is_the_open_target_veins_centroid_along_y_p():
    observation = vessel_obs_t()
    observation.found = True
    observation.lumen_state = "open"
    observation.position = [0.5, 0.0, 0.1]
    # the probe turned 90° about z: y_P is −x_B
    observation.orientation = [math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]
    observation.centroid_b = [0.497, 0.0, 0.08]
    assert lateral_image_offset(observation) == pytest.approx(0.003, abs=1e-12)
    observation.lumen_state = "sliver"
    assert lateral_image_offset(observation) == pytest.approx(0.003, abs=1e-12)
    observation.found, observation.lumen_state = False, "closed"  # held: not followed
    assert lateral_image_offset(observation) is None
    observation.found, observation.lumen_state = False, "no_contact"
    assert lateral_image_offset(observation) is None


def test_recentring_known_answers():
    t = np.arange(0.0, 5.0, 0.1)
    offset = np.where((t >= 1.0) & (t < 2.0), 0.005, 0.0)
    offset[30] = np.nan  # out of the image once at 3.0 s: outside the band
    result = recentring({"t": t, "offset": offset})
    assert result["left_band_at_s"] == pytest.approx(1.0)
    assert result["back_within_band_after_s"] == pytest.approx(2.1)  # 2.0–2.9 is not 1 s long
    assert recentring({"t": t, "offset": np.zeros_like(t)})["left_band_at_s"] is None
    assert recentring({"t": t, "offset": np.full_like(t, 0.002)})["back_within_band_after_s"] is None
