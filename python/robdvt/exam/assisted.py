"""The exam's assisted mode at one site: the simulated clinician drives the 6D path virtual
fixture (INTERACT) to the site and, with the pedal held, does the compression–release to the
exam's maximum force and back (robdvt.sim.operator_assist, the paper's Sec. IV-B workflow).

The exam marks the phases from the clinician's own events, so that the verdict reads the same
VESSEL_OBS series as in the autonomous mode: `rest` when the pedal goes down (the probe held at
the site at the rest force), `compress` when the press begins, `release` when the lift begins,
`site_end` once the pedal is up and the segmenter has answered the last frame.
"""

from __future__ import annotations

from robdvt import _core
from robdvt.exam.compression import CompressionSettings, LiveExam, verdict_of
from robdvt.exam.recording import ExamEvent
from robdvt.exam.verdict import SiteVerdict
from robdvt.sim.operator import HandModel

# The clinician's event → the exam's phase event.
PHASE_OF_EVENT = {"pedal_down": "rest", "compress": "compress", "release": "release"}
# The exam's clinician stops pressing within 0.15 N of the maximum force: with the tissue force
# tracking f_d within ~0.2 N, that keeps it inside the verdict's FORCE_REACHED_TOLERANCE (0.5 N).
EXAM_HAND = HandModel(force_tolerance=0.15)


def assisted_test(live: LiveExam, site: int, s: float, settings: CompressionSettings,
                  model: _core.PathModel) -> SiteVerdict:
    """One site's compression–release by the simulated clinician; its live verdict.
    WorkflowFailure (ControllerFault, AssistFailed, ...) when it could not be done."""
    from robdvt.sim.operator_assist import assist_site

    force_of_phase = {"rest": settings.rest_force, "compress": settings.max_force,
                      "release": settings.rest_force}
    live.publish("site_start", site, s)

    def on_event(name: str, t: float) -> None:
        phase = PHASE_OF_EVENT.get(name)
        if phase is not None:
            live.publish(phase, site, s, force_of_phase[phase], t=t)

    assist_site(live.client, model, s, settings.max_force, rest=settings.rest_force,
                hand=EXAM_HAND, on_event=on_event)
    end_t = live.client.robot_time
    live.answered_after(end_t)
    verdict = verdict_of(live.observations,
                         [*live.events, ExamEvent(end_t, "site_end", site, s, 0.0, {})],
                         site, settings.max_force)
    live.publish("site_end", site, s, detail=verdict.to_dict(), t=end_t)
    return verdict
