"""The exam's compression ramp against a scripted controller and segmenter (no processes): f_d
rises at the settings' rate in RAMP_STEP steps from the rest force, and pauses while the
segmenter's newest answer is stale."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from robdvt.exam.compression import RAMP_STEP, STALE_ANSWER, CompressionSettings, _ramp
from robdvt.exam.recording import SiteObservation

TICK = 0.002          # s of robot time per handle() of the scripted controller
FRAME = 1.0 / 30.0    # s between ultrasound frames
AREA = 20.0           # mm²: a vein that never closes (the ramp runs to the maximum)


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

    def send(self, mode: str, **fields) -> None:
        assert mode == "SWEEP"
        self.sent.append((self.now, fields["f_d"]))
        self.status.f = fields["f_d"]


@dataclass
class ScriptedLive:
    """A segmenter that answers every frame at once, except in `silent` (robot time)."""

    client: ScriptedClient
    silent: tuple[float, float] = (0.0, 0.0)
    observations: list[SiteObservation] = field(default_factory=list)
    next_frame: float = 0.0

    def since(self, t: float) -> list[SiteObservation]:
        while self.next_frame <= self.client.now:
            if not self.silent[0] <= self.next_frame < self.silent[1]:
                self.observations.append(SiteObservation(self.next_frame, self.client.status.f,
                                                         True, AREA, "open"))
            self.next_frame += FRAME
        return [o for o in self.observations if o.t >= t]


def run_ramp(silent=(0.0, 0.0)) -> tuple[ScriptedClient, float]:
    client = ScriptedClient()
    live = ScriptedLive(client, silent, next_frame=client.now - 0.5)
    rest = live.since(client.now - 0.5)
    start = client.now
    _ramp(live, 0, 0.05, CompressionSettings(), start, rest)
    return client, start


def test_the_ramp_raises_f_d_at_its_rate_in_small_steps_from_the_rest_force():
    settings = CompressionSettings()
    client, start = run_ramp()
    times, forces = np.array(client.sent).T
    assert forces[-1] == settings.max_force
    steps = np.diff(np.concatenate([[settings.rest_force], forces]))
    assert np.all(steps > 0) and steps.max() <= RAMP_STEP + settings.rate * TICK + 1e-9
    # Mid-way (7 N) after (7 − 2) / 3 N/s = 1.67 s, within one step and one frame.
    mid = times[np.searchsorted(forces, 7.0)] - start
    assert mid == pytest.approx((7.0 - settings.rest_force) / settings.rate,
                                abs=RAMP_STEP / settings.rate + FRAME)
    assert times[0] - start <= RAMP_STEP / settings.rate + FRAME


def test_the_ramp_pauses_while_the_segmenter_is_silent():
    settings = CompressionSettings()
    quiet_from, quiet_to = 11.0, 12.0   # robot time; the ramp starts at 10.0
    client, start = run_ramp(silent=(quiet_from, quiet_to))
    times, forces = np.array(client.sent).T
    paused = times[(times > quiet_from + STALE_ANSWER + FRAME) & (times < quiet_to)]
    assert paused.size == 0
    before = forces[times <= quiet_from + STALE_ANSWER + FRAME].max()
    assert before == pytest.approx(settings.rest_force + settings.rate * (1.0 + STALE_ANSWER),
                                   abs=RAMP_STEP + settings.rate * FRAME)
    # Silent for 1 s minus the staleness allowance: the ramp ends that much later.
    assert times[-1] - start == pytest.approx(
        (settings.max_force - settings.rest_force) / settings.rate + 1.0 - STALE_ANSWER,
        abs=RAMP_STEP / settings.rate + 2 * FRAME)
