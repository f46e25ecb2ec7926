"""The exam's assisted mode at one site: the simulated clinician drives the 6D path virtual
fixture (INTERACT) to the site and, with the pedal held, does the compression–release to the
exam's maximum force and back (robdvt.sim.operator_assist, the paper's Sec. IV-B workflow).

The exam marks the phases from the clinician's own events, so that the verdict reads the same
VESSEL_OBS series as in the autonomous mode: `rest` when the pedal goes down (the probe held at
the site at the rest force), `compress` when the press begins, `release` when the lift begins,
`site_end` once the pedal is up and the segmenter has answered the last frame.

The fixture holds a detent at each planned site (INTERACT with `detent`), and the clinician
presses the way a clinician does: until it sees the lumen closed on the image — the verdict's own
rule, exam.verdict.all_closed (every vein seen at rest since the pedal went down has closed in the
frames since the press began), as the autonomous ramp stops — or until f_d is within EXAM_HAND.force_tolerance of the
exam's maximum force (inside the verdict's FORCE_REACHED_TOLERANCE: a vein that stayed open there
is non-compressible, not "maximum force not reached"). The clinician's style (robdvt.sim.operator
STYLES) is the exam's `style`.
"""

from __future__ import annotations

from robdvt import _core
from robdvt.exam.compression import REST_OBSERVATIONS, CompressionSettings, LiveExam, verdict_of
from robdvt.exam.recording import ExamEvent
from robdvt.exam.verdict import SiteVerdict, all_closed
from robdvt.sim.operator import HandModel

# The clinician's event → the exam's phase event.
PHASE_OF_EVENT = {"pedal_down": "rest", "compress": "compress", "release": "release"}
# The exam's clinician stops pressing within 0.15 N of the maximum force: with the tissue force
# tracking f_d within ~0.2 N, that keeps it inside the verdict's FORCE_REACHED_TOLERANCE (0.5 N).
EXAM_HAND = HandModel(force_tolerance=0.15)


class _LumenWatch:
    """What the clinician sees of the lumen (Observation.lumen_closed): None at rest until the
    segmenter has answered REST_OBSERVATIONS frames since the pedal went down (the clinician
    looks before it presses, as the robot does), then whether the verdict's rule finds every vein
    of the site closed in the frames since the press began (its veins: those seen at rest)."""

    def __init__(self, live: LiveExam) -> None:
        self.live = live
        self.rest_t: float | None = None
        self.compress_t: float | None = None
        self.rest: list = []
        self._closed = False
        self._judged = -1  # observations since the press at the last judgement

    def mark(self, phase: str, t: float) -> None:
        if phase == "rest":
            self.rest_t = t
        elif phase == "compress":
            self.compress_t = t
            self.rest = [o for o in self.live.since(self.rest_t or t) if o.t < t]

    def __call__(self) -> bool | None:
        if self.compress_t is None:
            if self.rest_t is None or len(self.live.since(self.rest_t)) < REST_OBSERVATIONS:
                return None
            return False
        if not self._closed:
            compress = self.live.since(self.compress_t)
            if len(compress) != self._judged:  # judged once per new answer
                self._judged = len(compress)
                self._closed = all_closed(self.rest, compress)
        return self._closed


def assisted_test(live: LiveExam, site: int, s: float, settings: CompressionSettings,
                  model: _core.PathModel, style: str = "expert") -> SiteVerdict:
    """One site's compression–release by the simulated clinician in `style`; its live verdict.
    WorkflowFailure (ControllerFault, AssistFailed, ...) when it could not be done."""
    from robdvt.runtime.controller_process import run_pacing
    from robdvt.sim.operator_assist import assist_site
    from robdvt.sim.operator_lcm import LOCKSTEP_HOLD, REALTIME_HOLD

    force_of_phase = {"rest": settings.rest_force, "compress": settings.max_force,
                      "release": settings.rest_force}
    live.publish("site_start", site, s)
    lumen = _LumenWatch(live)

    def on_event(name: str, t: float) -> None:
        phase = PHASE_OF_EVENT.get(name)
        if phase is not None:
            live.publish(phase, site, s, force_of_phase[phase], t=t)
            lumen.mark(phase, t)

    hold = REALTIME_HOLD if run_pacing() == "realtime" else LOCKSTEP_HOLD
    assist_site(live.client, model, s, settings.max_force, rest=settings.rest_force,
                hand=EXAM_HAND, style=style, seed=site, hold=hold, lumen_closed=lumen,
                on_event=on_event)
    end_t = live.client.robot_time
    live.answered_after(end_t)
    verdict = verdict_of(live.observations,
                         [*live.events, ExamEvent(end_t, "site_end", site, s, 0.0, {})],
                         site, settings.max_force)
    live.publish("site_end", site, s, detail=verdict.to_dict(), t=end_t)
    return verdict
