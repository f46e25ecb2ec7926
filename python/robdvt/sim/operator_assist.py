"""The simulated clinician at one compression site, for the exam's assisted mode.

    assist_site(client, path, s, peak)  -> AssistedSite

With a running controller (the workflow's ControllerClient, which owns it) and the path model it
follows, the simulated clinician of robdvt.sim.operator takes the handle in INTERACT, pushes the
probe along the path virtual fixture to path parameter `s` (normalised arc length), dwells there,
holds the pedal, presses along the probe axis until the desired force f_d reaches `peak`, dwells,
lifts until f_d is back at `rest`, dwells, and releases the pedal: one compression–release
(scenario step `compress: {at: s, peak: peak, rest: rest, cycles: 1}`, with the scenario's hand).

Entering: INTERACT is commanded with f_d = rest and (detent, the default) a detent at `s`: a
controller already in INTERACT keeps the probe where it is and only the detent moves; from LAND
or SWEEP the controller takes the probe over in contact near the path; from free space the F/T
is tared first and the controller approaches and lands at `s` itself (then the push along the
path is nil). Once the clinician's push has brought the probe within the detent's width and the
hand rests inside the fixture's dead zone, the detent draws s onto the site; a push beyond the
dead zone goes through it. Without the detent, nothing is commanded in INTERACT.
The clinician answers every ROBOT_STATE 5 ms of robot time apart, each wrench held `hold` s: 7 ms
by default (lockstep with a --fast controller); a real-time controller needs
operator_lcm.REALTIME_HOLD, which covers the answer's latency on a loaded machine (a wrench that
arrives after the robot time it answered + hold has expired: held 7 ms at load 20, the
controller felt the hand's 4 N press a fraction of the time and f_d stalled short of 12 N). The client's messages are
dispatched while waiting (heartbeats included), so the workflow must not handle its LCM elsewhere
meanwhile. `on_event(name, t)` is called as the clinician goes, with robot time t (s), in order:

    at_site     the push along the path has ended at s (the dwell at rest begins)
    pedal_down  the pedal is held: f_d follows the hand, s stays put
    compress    the press along the probe axis begins (f_d rising)
    release     the lift begins (f_d falling back to rest)
    pedal_up    the pedal is released; the call returns right after, the probe still in INTERACT

Returns what was done (AssistedSite) once the probe sat at s within hand.site_tolerance of arc
length (2 · that without the detent), f_d reached peak and came back to rest within 2 · hand.force_tolerance each, the hand
off the handle and the pedal released. Raises (WorkflowFailure subclasses of
robdvt.runtime.lcm_client, the hand let go whatever happens):
    ControllerFault     the controller left INTERACT (a safety stop or another command)
    ControllerTimeout   not finished within `timeout` s of wall clock
    ControllerTakenOver another commander took the controller
    AssistFailed        the clinician got no closer after its attempts (ClinicianStuck), or it
                        finished with the probe or f_d not where asked (named in the message)
and ScenarioError (ValueError) before anything moves when s, peak or rest is out of range
(s in [0, 1], peak and rest in the fixture's [f_min, f_max], peak above rest + force_tolerance).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

from robdvt import _core
from robdvt.runtime import phases
from robdvt.runtime.lcm_client import ControllerClient, ControllerFault, WorkflowFailure
from robdvt.sim.operator import Clinician, ClinicianStuck, HandModel, parse_scenario
from robdvt.sim.operator_lcm import LOCKSTEP_HOLD, OperatorNode

ASSIST_TIMEOUT = 300.0  # s of wall clock for one site
EVENTS = ("at_site", "pedal_down", "compress", "release", "pedal_up")


class AssistFailed(WorkflowFailure):
    """The simulated clinician did not bring the probe to the site or f_d to the forces asked."""


@dataclass(frozen=True)
class AssistedSite:
    s: float                           # path parameter while the pedal was held
    peak_f_d: float                    # N, the highest f_d while the pedal was held
    rest_f_d: float                    # N, f_d when the pedal was released
    events: tuple[tuple[str, float], ...]  # (EVENTS name, robot time s), in order


def site_scenario(s: float, peak: float, rest: float, start_s: float, hand: HandModel,
                  fixture: _core.VirtualFixtureParams | None = None, style: str = "expert",
                  until_closed: bool = False):
    """The one-site scenario, validated like a scenario file (ScenarioError naming the field)."""
    hand_fields = dataclasses.asdict(hand)
    hand_fields["tremor"]["band"] = list(hand.tremor.band)
    document = {"name": f"assisted site s={s:.3f}", "style": style,
                "start": {"s": start_s, "force": rest}, "hand": hand_fields,
                "steps": [{"compress": {"at": s, "peak": peak, "rest": rest, "cycles": 1,
                                        "until_closed": until_closed}}]}
    return parse_scenario(document, "assist_site", fixture)


class _Progress:
    """Watches the clinician's actions and the controller's f_d; emits the EVENTS once each."""

    def __init__(self, node: OperatorNode, on_event: Callable[[str, float], None] | None) -> None:
        self.node, self.on_event = node, on_event
        self.events: list[tuple[str, float]] = []
        self.peak_f_d = 0.0
        self.s_held: float | None = None

    def _emit(self, name: str) -> None:
        if name in (event for event, _ in self.events):
            return
        self.events.append((name, self.node.last_answer))
        if self.on_event is not None:
            self.on_event(name, self.node.last_answer)

    def update(self, client: ControllerClient) -> bool:
        """Called with every message handled; True once the clinician is done."""
        clinician, status = self.node.clinician, client.status
        if status.pedal_pressed:
            self.peak_f_d = max(self.peak_f_d, status.f_d)
            self.s_held = status.s
        if self.node.active or clinician.done:
            kind = clinician.actions[0][0] if clinician.actions else "done"
            if kind != "move":
                self._emit("at_site")
            if clinician.pedal:
                self._emit("pedal_down")
            if (kind in ("press", "lift", "done") and "pedal_down" in dict(self.events)
                    and not clinician.waiting_for_image):
                self._emit("compress")
            if kind == "lift" or (kind == "done" and "compress" in dict(self.events)):
                self._emit("release")
            if not clinician.pedal and "pedal_down" in dict(self.events):
                self._emit("pedal_up")
        return self.node.finished


def assist_site(client: ControllerClient, path: _core.PathModel, s: float, peak: float,
                rest: float | None = None, *, hand: HandModel | None = None, seed: int = 0,
                style: str = "expert", detent: bool = True, hold: float = LOCKSTEP_HOLD,
                lumen_closed: Callable[[], bool | None] | None = None,
                controller: str = "", gain: float = 0.0,
                on_event: Callable[[str, float], None] | None = None,
                timeout: float = ASSIST_TIMEOUT) -> AssistedSite:
    """The module docstring's compression–release at `s` by the simulated clinician.

    rest: N, f_d before and after the compression (default: the controller's f_d now); hand: the
    clinician's HandModel (default: HandModel()) in `style` (operator.STYLES); seed: its tremor
    and push spread; detent: the fixture holds a detent at s (INTERACT commanded with it, also
    when the controller is in INTERACT already: the probe carries on where it is); lumen_closed:
    asked at every answer whether the image shows the lumen closed (None: not judged yet) —
    given, the clinician presses only once the image has been judged, and stops there
    (until_closed) or at `peak`, whichever comes first; controller, gain: the
    force law when INTERACT is commanded (default: the configured one)."""
    hand = hand or HandModel()
    status = client.status
    if status is None:
        client.wait_for_controller()
        status = client.status
    rest = status.f_d if rest is None else rest
    start_s = status.s if status.mode == "INTERACT" else s
    scenario = site_scenario(s, peak, rest, start_s, hand, style=style,
                             until_closed=lumen_closed is not None)
    node = OperatorNode(client.lcm, Clinician(scenario, path, seed), hold=hold,
                        lumen_closed=lumen_closed)
    progress = _Progress(node, on_event)
    try:
        if status.mode != "INTERACT":
            phases.tare_unless_in_contact(client, timeout)
            client.command_and_wait("INTERACT", timeout, f_d=rest, s_start=s, detent=detent,
                                    controller=controller, controller_gain=gain)
        elif detent:
            client.command_and_wait("INTERACT", timeout, f_d=rest, s_start=s, detent=True,
                                    controller=controller, controller_gain=gain)
        phases.interacting(client, progress.update, timeout)
    except ClinicianStuck as stuck:
        raise AssistFailed(f"assisted site s = {s:.3f}: {stuck}") from stuck
    finally:
        if node.active:
            node.release()
        node.close()
    if node.failure is not None:
        failure = node.failure
        raise ControllerFault("INTERACT", failure.mode, client.status.fault_flags)
    client.handle(0.05)  # the release reaches the controller before the caller goes on
    result = AssistedSite(progress.s_held if progress.s_held is not None else client.status.s,
                          progress.peak_f_d, client.status.f_d, tuple(progress.events))
    _check(result, s, peak, rest, hand, path.path_length, detent, lumen_closed is not None)
    return result


def _check(result: AssistedSite, s: float, peak: float, rest: float, hand: HandModel,
           path_length: float, detent: bool, until_closed: bool) -> None:
    """AssistFailed naming the first thing that is not where it was asked (a press that stopped
    at the closed lumen may stay below peak)."""
    where = f"assisted site s = {s:.3f}"
    off = abs(result.s - s) * path_length
    tolerance = hand.site_tolerance * (1.0 if detent else 2.0)
    if off > tolerance:
        raise AssistFailed(f"{where}: the pedal was held {off * 1e3:.1f} mm along the path from "
                           f"the site (tolerance {1e3 * tolerance:.1f} mm)")
    for name, reached, target in (("peak", result.peak_f_d, peak), ("rest", result.rest_f_d, rest)):
        if name == "peak" and until_closed and reached <= target:
            continue
        if abs(reached - target) > 2.0 * hand.force_tolerance:
            raise AssistFailed(f"{where}: f_d {reached:.2f} N at the {name}, asked {target:.2f} N "
                               f"(tolerance {2.0 * hand.force_tolerance:.2f} N)")
    missing = [name for name in EVENTS if name not in dict(result.events)]
    if missing:
        raise AssistFailed(f"{where}: the clinician finished without {', '.join(missing)}")
