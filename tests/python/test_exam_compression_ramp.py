"""The exam's compression pacing against a scripted controller and segmenter (no processes): f_d
rises in RAMP_STEP steps from the rest force at the approach rate while the vein keeps its lumen
and at the slower rate once it narrows, and pauses while the segmenter's newest answer is stale;
at the maximum it holds while a vein is still closing, at most MAX_HOLD_TIME; the rests end once
the lumen reading is stable (or reopened), at the latest after rest_time."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from robdvt.exam.compression import (
    FORCE_SETTLED,
    HOLD_TREND_OBSERVATIONS,
    MAX_HOLD_TIME,
    NARROWING_AREA_FRACTION,
    RAMP_STEP,
    REOPENED_OBSERVATIONS,
    REST_STABLE_OBSERVATIONS,
    STALE_ANSWER,
    CompressionSettings,
    _await,
    _ramp,
    narrowest_fraction,
    reopened,
    rest_is_stable,
    still_closing,
)
from robdvt.exam.recording import SiteObservation
from robdvt.exam.verdict import rest_tracks

TICK = 0.002          # s of robot time per handle() of the scripted controller
FRAME = 1.0 / 30.0    # s between ultrasound frames
AREA = 20.0           # mm²: the vein's lumen at rest


def never_closes(force: float) -> float:
    """A thrombosed vein: it keeps its lumen (the ramp runs to the maximum)."""
    return AREA


def closes_at_4_n(force: float) -> float:
    """A healthy vein whose lumen shrinks linearly from the rest force (2 N) to closed at 4 N."""
    return AREA * float(np.clip((4.0 - force) / 2.0, 0.0, 1.0))


@dataclass
class Status:
    mode: str = "SWEEP"
    fault_flags: int = 0
    f: float = 2.0


@dataclass
class ScriptedClient:
    """Robot time advances TICK per handle(); the force follows the newest f_d sent."""

    now: float = 10.0
    status: Status = field(default_factory=Status)
    sent: list[tuple[float, float]] = field(default_factory=list)   # (robot time, f_d)

    @property
    def robot_time(self) -> float:
        return self.now

    def handle(self, timeout: float) -> None:
        self.now += TICK

    def wait_for(self, condition, timeout: float, what: str) -> None:
        while not condition(self):
            self.handle(0.002)

    def send(self, mode: str, **fields) -> None:
        assert mode == "SWEEP"
        self.sent.append((self.now, fields["f_d"]))
        self.status.f = fields["f_d"]


@dataclass
class ScriptedLive:
    """A segmenter that answers every frame at once, except in `silent` (robot time); the vein's
    area follows the force (`lumen`), or `areas(t)` when given."""

    client: ScriptedClient
    silent: tuple[float, float] = (0.0, 0.0)
    lumen: object = never_closes
    observations: list[SiteObservation] = field(default_factory=list)
    next_frame: float = 0.0
    areas: object = None

    def since(self, t: float) -> list[SiteObservation]:
        while self.next_frame <= self.client.now:
            if not self.silent[0] <= self.next_frame < self.silent[1]:
                force = self.client.status.f
                area = self.areas(self.next_frame) if self.areas else self.lumen(force)
                self.observations.append(observation(self.next_frame, force, area))
            self.next_frame += FRAME
        return [o for o in self.observations if o.t >= t]


def observation(t: float, force: float, area: float | None) -> SiteObservation:
    """A frame showing the vein with `area` (closed at 0, not seen at None)."""
    if area is None:
        return SiteObservation(t, force, False, 0.0, "absent")
    return SiteObservation(t, force, area > 0, area, "open" if area > 0 else "closed")


def run_ramp(silent=(0.0, 0.0), lumen=never_closes,
             creep=None) -> tuple[ScriptedClient, float, ScriptedLive]:
    """The ramp from the rest force; `creep(seconds at the maximum force)`, when given, is the
    vein's area once f_d is there (AREA before)."""
    client = ScriptedClient()
    areas = None
    if creep is not None:
        reached: list[float] = []

        def areas(t: float) -> float:
            if client.status.f < CompressionSettings().max_force:
                return AREA
            reached.append(reached[0] if reached else t)
            return creep(t - reached[0])

    live = ScriptedLive(client, silent, lumen, next_frame=client.now - 0.5, areas=areas)
    rest = live.since(client.now - 0.5)
    start = client.now
    _ramp(live, 0, 0.05, CompressionSettings(), start, rest)
    return client, start, live


def test_the_ramp_raises_f_d_at_the_approach_rate_in_small_steps_while_the_vein_keeps_its_lumen():
    settings = CompressionSettings()
    client, start, _ = run_ramp()
    times, forces = np.array(client.sent).T
    assert forces[-1] == settings.max_force
    steps = np.diff(np.concatenate([[settings.rest_force], forces]))
    assert np.all(steps > 0) and steps.max() <= RAMP_STEP + settings.approach_rate * TICK + 1e-9
    # Mid-way (7 N) after (7 − 2) / 5 N/s = 1.0 s, within one step and one frame.
    mid = times[np.searchsorted(forces, 7.0)] - start
    assert mid == pytest.approx((7.0 - settings.rest_force) / settings.approach_rate,
                                abs=RAMP_STEP / settings.approach_rate + FRAME)
    assert times[0] - start <= RAMP_STEP / settings.approach_rate + FRAME


def test_the_ramp_slows_to_its_rate_once_the_vein_narrows_and_stops_when_it_closed():
    settings = CompressionSettings()
    client, start, live = run_ramp(lumen=closes_at_4_n)
    times, forces = np.array(client.sent).T
    narrowed = next(o.t for o in live.observations
                    if o.t >= start and o.area_mm2 <= NARROWING_AREA_FRACTION * AREA)
    fast = (times > start + FRAME) & (times < narrowed - FRAME)
    slow = times > narrowed + FRAME
    assert fast.sum() >= 2 and slow.sum() >= 5
    assert np.polyfit(times[fast], forces[fast], 1)[0] == pytest.approx(settings.approach_rate, rel=0.1)
    assert np.polyfit(times[slow], forces[slow], 1)[0] == pytest.approx(settings.rate, rel=0.1)
    # It stops at the closure (2 closed answers in a row from 4 N), far below the maximum.
    assert forces[-1] == pytest.approx(4.0, abs=2 * settings.rate * FRAME + RAMP_STEP)


def test_the_ramp_pauses_while_the_segmenter_is_silent():
    settings = CompressionSettings()
    quiet_from, quiet_to = 11.0, 12.0   # robot time; the ramp starts at 10.0
    client, start, _ = run_ramp(silent=(quiet_from, quiet_to))
    times, forces = np.array(client.sent).T
    paused = times[(times > quiet_from + STALE_ANSWER + FRAME) & (times < quiet_to)]
    assert paused.size == 0
    before = forces[times <= quiet_from + STALE_ANSWER + FRAME].max()
    rate = settings.approach_rate   # the vein keeps its lumen
    assert before == pytest.approx(settings.rest_force + rate * (1.0 + STALE_ANSWER),
                                   abs=RAMP_STEP + rate * FRAME)
    # Silent for 1 s minus the staleness allowance: the ramp ends that much later.
    assert times[-1] - start == pytest.approx(
        (settings.max_force - settings.rest_force) / rate + 1.0 - STALE_ANSWER,
        abs=RAMP_STEP / rate + 2 * FRAME)


def rest_frames(areas, forces=None) -> list[SiteObservation]:
    forces = [2.0] * len(areas) if forces is None else forces
    return [observation(i * FRAME, f, a) for i, (a, f) in enumerate(zip(areas, forces))]


def test_the_rest_reading_is_stable_only_when_enough_answers_agree_on_every_vein_at_the_rest_force():
    n = REST_STABLE_OBSERVATIONS
    steady = [20.0, 20.5, 19.6, 20.2, 19.9, 20.4, 19.8, 20.1][:n]
    assert rest_is_stable(rest_frames(steady), 2.0)
    assert not rest_is_stable(rest_frames(steady[:-1]), 2.0)                  # too few answers
    assert not rest_is_stable(rest_frames([*steady[:-1], 17.0]), 2.0)        # 15 % spread
    assert not rest_is_stable(rest_frames([*steady[:-1], None]), 2.0)        # one frame lost it
    assert not rest_is_stable(rest_frames(steady, [2.0] * (n - 1) + [2.4]), 2.0)  # not settled
    assert not rest_is_stable(rest_frames([None] * n), 2.0)                   # no vein at all
    # Only the last answers count: a settling lumen before them does not hold the rest up.
    assert rest_is_stable(rest_frames([14.0, 16.0, 18.0, *steady]), 2.0)


def test_a_vein_reopened_after_the_release_only_when_it_regained_its_lumen_in_answers_in_a_row():
    tracks = rest_tracks(rest_frames([20.0] * 8))
    n = REOPENED_OBSERVATIONS
    assert reopened(tracks, rest_frames([0.0, 10.0, *[17.0] * n]))
    assert not reopened(tracks, rest_frames([*[17.0] * (n - 1), 15.0]))   # below 0.8 of 20 mm²
    assert not reopened(tracks, rest_frames([*[17.0] * (n - 1), None]))
    assert not reopened(tracks, rest_frames([17.0] * (n - 1)))
    assert not reopened([], rest_frames([17.0] * n))                        # no vein at rest
    assert narrowest_fraction(tracks, observation(0.0, 3.0, 5.0)) == pytest.approx(0.25)
    assert narrowest_fraction(tracks, observation(0.0, 3.0, None)) == 0.0
    assert narrowest_fraction([], observation(0.0, 3.0, 5.0)) == 0.0


@pytest.mark.parametrize(("areas", "expected"), [
    (lambda t: AREA, (REST_STABLE_OBSERVATIONS - 1) * FRAME),    # steady: as soon as it agrees
    (lambda t: AREA * (1.0 + 0.2 * (-1) ** round(t / FRAME)), 0.8),  # flickering: rest_time
    (lambda t: None, 0.8),                                      # no vein: rest_time
])
def test_the_rest_ends_once_the_reading_is_stable_and_at_the_latest_after_rest_time(areas, expected):
    settings = CompressionSettings()
    client = ScriptedClient()
    live = ScriptedLive(client, areas=areas, next_frame=client.now)
    start = client.now
    _await(live, start, settings.rest_time,
           lambda answers: rest_is_stable(answers, settings.rest_force), "rest")
    assert client.now - start == pytest.approx(expected, abs=2 * TICK)


@pytest.mark.parametrize(("field", "value", "message"), [
    ("approach_rate", 6.0, "approach.max_force_rate"),
    ("rate", 5.5, "expected 0 < rate ≤ approach_rate"),
    ("rate", 0.0, "expected 0 < rate ≤ approach_rate"),
])
def test_compression_rates_the_controller_cannot_follow_are_refused_with_their_names(field, value,
                                                                                    message):
    settings = CompressionSettings(**{field: value})
    with pytest.raises(ValueError, match=message):
        settings.validate()


def at_max_frames(areas) -> list[SiteObservation]:
    return [observation(i * FRAME, 12.0, a) for i, a in enumerate(areas)]


def test_a_vein_is_still_closing_while_its_shrinking_would_close_it_within_the_horizon():
    tracks = rest_tracks(rest_frames([20.0] * 8))
    n = HOLD_TREND_OBSERVATIONS
    assert still_closing(tracks, at_max_frames([10.0] * (n - 1)))          # too few answers
    assert not still_closing(tracks, at_max_frames([10.0] * n))            # steady: done
    # 10 → 8 mm² over 7 frames: 8.6 mm²/s, 6 mm² above the closed area (2 mm²): 0.7 s away.
    assert still_closing(tracks, at_max_frames(np.linspace(10.0, 8.0, n)))
    # 10 → 9.9 mm²: 0.43 mm²/s, 7.9 mm² left: 18 s away, beyond the horizon.
    assert not still_closing(tracks, at_max_frames(np.linspace(10.0, 9.9, n)))
    assert still_closing(tracks, at_max_frames([*[10.0] * (n - 1), None]))  # lost in one answer
    assert not still_closing(tracks, at_max_frames([0.0] * n))             # closed throughout
    assert not still_closing(tracks, at_max_frames([None] * n))            # not seen throughout
    assert not still_closing([], at_max_frames([10.0] * n))                # no vein at rest


def seconds_at_max(client: ScriptedClient) -> float:
    """Robot time from the first f_d at the maximum to the ramp's end."""
    reached = next(t for t, f in client.sent if f >= CompressionSettings().max_force)
    return client.now - reached


def test_the_hold_at_the_maximum_ends_as_soon_as_a_thrombosed_vein_is_seen_steady():
    client, _, live = run_ramp()
    assert client.sent[-1][1] == CompressionSettings().max_force
    at_max = [o for o in live.observations if o.force >= 12.0 - FORCE_SETTLED]
    assert len(at_max) == HOLD_TREND_OBSERVATIONS
    assert seconds_at_max(client) == pytest.approx((HOLD_TREND_OBSERVATIONS - 1) * FRAME,
                                                   abs=FRAME + 2 * TICK)


def test_the_hold_waits_for_a_vein_that_creeps_closed_at_the_maximum_force():
    # 6 mm² at the maximum, closing at 2.5 mm²/s: closed (2 mm²) after 1.6 s, and two answers later.
    client, _, live = run_ramp(creep=lambda held: max(0.0, 6.0 - 2.5 * held))
    closed_at = (6.0 - 0.1 * AREA) / 2.5
    assert seconds_at_max(client) == pytest.approx(closed_at + FRAME, abs=2 * FRAME)
    assert live.observations[-1].area_mm2 <= 0.1 * AREA


def test_the_hold_stops_at_the_most_time_a_vein_that_seems_to_close_but_never_does_may_take():
    # Closing ever more slowly towards the closed area, never reaching it: always 0.5 s away.
    client, _, _ = run_ramp(creep=lambda held: 0.1 * AREA + 4.0 * np.exp(-held / 0.5))
    assert seconds_at_max(client) == pytest.approx(MAX_HOLD_TIME, abs=2 * FRAME)
