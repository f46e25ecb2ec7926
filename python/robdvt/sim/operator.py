"""The simulated clinician: human-like hand forces on the probe's handle and a foot pedal, for
INTERACT (the 6D path virtual fixture, paper Sec. IV-B). A library (the benchmark, the exam
workflow) and, through robdvt.sim.operator_lcm, the process `robdvt sim operator`.

The hand (all forces on the handle, in B; frames from the path model at the s the clinician sees)
is a closed loop on what the clinician sees, `reaction_delay` s late, along one axis at a time:
the path tangent (pedal released: the force moves s, Eq. 7) or the probe axis (pedal held: the
force changes f_d, Eq. 8). Along that axis (HandServo):
  * the clinician predicts where the quantity (s in m of arc length, or f_d in N) will be once
    its own loop has acted, e_pred = e_seen − rate_seen · anticipation, and wants the rate
    sign(e_pred) · min(cruise, (|e_pred| − tolerance/2) / approach_time) (none within half its
    tolerance): it cruises, slows down near the target and stops short of overshooting;
  * it pushes with the force that gives that rate through the fixture's law as it feels it,
    F = sign · (d̂ + |rate| / g), g the fixture's gain and d̂ the threshold (dead zone) it has
    learned: d̂ starts at the fixture's dead zone plus `threshold_margin` and adapts while it
    pushes, rising while the quantity moves slower than wanted (a push that moves nothing grows
    until it moves) and falling while faster, within [dead zone, dead zone + push limit], so
    every correction clears the dead zone, whatever the estimate's friction residual adds;
  * the hand's force follows that intent through a critically damped second-order response with
    10–90 % rise time `rise_time` (smooth, no steps), capped at push_force (along the path) or
    press_force (along the probe axis);
  * a push along the path carries a lateral component across the path, `lateral_fraction` of the
    push with a random sign drawn each time a push starts from rest, and a twist about the probe axis,
    `twist_per_newton` N·m per N of push; a press along the probe axis carries the same lateral
    fraction;
  * physiological tremor on every axis throughout: a sinusoid of `tremor.amplitude` N per axis
    at a frequency drawn in `tremor.band` (8–12 Hz) with a random phase.
An action is done once the quantity, as seen, sits within `tolerance` of its target and has been
still for reaction_delay; a press with `until_closed` also ends as soon as the clinician sees the
lumen closed on the image (Observation.lumen_closed), and does not begin before the image has
been judged at rest (lumen_closed None: the clinician holds still, looking). An action not done
after `give_up_after`
s raises ClinicianStuck.

At a compression site: move there, dwell, hold the pedal, press along the probe axis to raise f_d
to `peak` (or until the lumen closes), dwell, lift to lower f_d to `rest`, dwell, `cycles` times,
release the pedal.

Styles (scenario `style`, applied to the scenario's hand; robdvt.sim.operator.styled):
    expert   the hand as given: smooth, corrections at about 1 Hz (rise_time 0.4 s, approach 0.6 s)
    novice   twice the tremor, reactions 0.3 s later, and pushes that overshoot: it anticipates
             its loop as the expert does, 0.3 s short of its own
    hurried  twice the speed: cruise and force rate doubled, rise, approach, dwell and pedal
             delay halved

Scenarios are YAML (scenarios/paper-phri.yaml; every field below, validated, unknown fields are
errors naming the file and field):

    name: paper-phri
    seed: 1                       # tremor, lateral signs, cruise spread; a run seed is added
    style: expert                 # expert | novice | hurried
    start: {s: 0.1, force: 3.0}   # where the exam lands and INTERACT's starting f_d, N
    hand: {cruise_speed: 0.012, ...}  # HandModel's fields, below
    steps:
      - move: 0.35                # push the probe along the path to s = 0.35
      - compress: {at: 0.3, peak: 8.0, rest: 3.0, cycles: 2, until_closed: false}

Units SI (N, N·m, s, m); s is normalised arc length on the path.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
import yaml

from robdvt import _core

PHASES = ("moving", "compression", "release", "still")
STYLES = ("expert", "novice", "hurried")
STILL_SPEED = 1e-4       # m/s along the path (as seen): the probe is not moving
STILL_FORCE_RATE = 0.05  # N/s of f_d (as seen): f_d is not moving
RATE_WINDOW = 0.05       # s over which the clinician judges a rate (what it sees move)


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message names the file and the field."""


class ClinicianStuck(RuntimeError):
    """The clinician did not bring the probe to a site or f_d to a force within give_up_after."""


@dataclass(frozen=True)
class Tremor:
    amplitude: float = 0.15           # N per axis (sinusoid amplitude)
    band: tuple[float, float] = (8.0, 12.0)  # Hz


@dataclass(frozen=True)
class HandModel:
    cruise_speed: float = 0.012       # m/s along the path the clinician moves the probe at
    cruise_spread: float = 0.1        # each move's cruise speed is cruise_speed · (1 ± spread)
    approach_time: float = 0.6        # s: near a site the wanted speed is remaining / approach_time
    force_rate: float = 3.0           # N/s the clinician raises or lowers f_d at
    force_approach_time: float = 0.4  # s: near a target force, remaining / this
    anticipation_shortfall: float = 0.0  # s of its own loop delay (reaction, hand and fixture
                                      # lag) the clinician does not allow for when it judges an error
    threshold_margin: float = 0.15    # N above the fixture's dead zone of its first push
    learning_rate: float = 2.0        # 1/s: how fast d̂ follows the threshold the clinician sees
    stall_force_rate: float = 1.0     # N/s d̂ rises while a push moves nothing
    push_force: float = 3.0           # N, the most it pushes along the path
    press_force: float = 4.0          # N, the most it presses (or lifts) along the probe axis
    lateral_fraction: float = 0.15    # of every push, across the path
    twist_per_newton: float = 0.01    # N·m about the probe axis per N of a push along the path
    rise_time: float = 0.4            # s, 10–90 % of the hand's response to a change of intent
    reaction_delay: float = 0.15      # s
    site_tolerance: float = 0.002     # m along the path: close enough to a site
    force_tolerance: float = 0.3      # N: close enough to a target f_d
    dwell: float = 1.0                # s of stillness after reaching a site or a force
    pedal_delay: float = 0.3          # s between the foot and the hand
    give_up_after: float = 30.0       # s on one action before ClinicianStuck
    tremor: Tremor = field(default_factory=Tremor)


def styled(hand: HandModel, style: str) -> HandModel:
    """`hand` as a clinician of `style` (module docstring) handles it."""
    if style == "expert":
        return hand
    if style == "novice":
        return dataclasses.replace(
            hand, reaction_delay=hand.reaction_delay + 0.3,
            anticipation_shortfall=hand.anticipation_shortfall + 0.3,
            tremor=Tremor(2.0 * hand.tremor.amplitude, hand.tremor.band))
    if style == "hurried":
        return dataclasses.replace(
            hand, cruise_speed=2.0 * hand.cruise_speed, force_rate=2.0 * hand.force_rate,
            approach_time=0.5 * hand.approach_time,
            force_approach_time=0.5 * hand.force_approach_time, rise_time=0.5 * hand.rise_time,
            dwell=0.5 * hand.dwell, pedal_delay=0.5 * hand.pedal_delay)
    raise ValueError(f"style: expected one of {', '.join(STYLES)}, got {style!r}")


@dataclass(frozen=True)
class Move:
    to: float                         # s


@dataclass(frozen=True)
class Compress:
    at: float                         # s of the site
    peak: float                       # N, f_d to press up to
    rest: float                       # N, f_d to lift back to
    cycles: int = 2
    until_closed: bool = False        # stop pressing as soon as the lumen is seen closed


@dataclass(frozen=True)
class Scenario:
    name: str
    seed: int
    start_s: float
    start_force: float
    base_hand: HandModel              # the scenario's hand, before its style
    steps: tuple[Move | Compress, ...]
    style: str = "expert"

    @property
    def hand(self) -> HandModel:
        """The hand the clinician uses: base_hand in the scenario's style."""
        return styled(self.base_hand, self.style)

    def with_style(self, style: str) -> Scenario:
        styled(self.base_hand, style)  # ValueError for an unknown style
        return dataclasses.replace(self, style=style)


class _Fields:
    """Typed reading of one YAML mapping with errors naming the file and the field path."""

    def __init__(self, node: object, source: str, path: str) -> None:
        self.source, self.path = source, path
        if node is None:
            node = {}
        if not isinstance(node, dict):
            self.fail("", f"expected a mapping, got {type(node).__name__}")
        self.node: dict = node
        self.known: set[str] = set()

    def name(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def fail(self, key: str, problem: str) -> None:
        where = self.name(key) if key else (self.path or "the file")
        raise ScenarioError(f"{self.source}: field '{where}': {problem}")

    def number(self, key: str, default: float | None, low: float, high: float) -> float:
        self.known.add(key)
        value = self.node.get(key, default)
        if value is None:
            self.fail(key, "required")
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            self.fail(key, f"expected a number, got {value!r}")
        if not low <= value <= high:
            self.fail(key, f"expected {low:g} to {high:g}, got {value:g}")
        return float(value)

    def integer(self, key: str, default: int, low: int, high: int) -> int:
        value = self.number(key, default, low, high)
        if value != int(value):
            self.fail(key, f"expected an integer, got {value:g}")
        return int(value)

    def child(self, key: str) -> _Fields:
        self.known.add(key)
        return _Fields(self.node.get(key), self.source, self.name(key))

    def reject_unknown(self) -> None:
        for key in self.node:
            if key not in self.known:
                self.fail(str(key), "unknown field")


    def boolean(self, key: str, default: bool) -> bool:
        self.known.add(key)
        value = self.node.get(key, default)
        if not isinstance(value, bool):
            self.fail(key, f"expected true or false, got {value!r}")
        return value


def _hand(fields_: _Fields) -> HandModel:
    d = HandModel()
    tremor_fields = fields_.child("tremor")
    amplitude = tremor_fields.number("amplitude", d.tremor.amplitude, 0.0, 2.0)
    tremor_fields.known.add("band")
    band = tremor_fields.node.get("band", list(d.tremor.band))
    if (not isinstance(band, list) or len(band) != 2
            or not all(isinstance(b, int | float) and not isinstance(b, bool) for b in band)
            or not 0.0 < band[0] <= band[1] <= 50.0):
        tremor_fields.fail("band", f"expected [low, high] Hz with 0 < low ≤ high ≤ 50, got {band!r}")
    tremor_fields.reject_unknown()
    hand = HandModel(
        cruise_speed=fields_.number("cruise_speed", d.cruise_speed, 0.001, 0.05),
        cruise_spread=fields_.number("cruise_spread", d.cruise_spread, 0.0, 0.5),
        approach_time=fields_.number("approach_time", d.approach_time, 0.05, 5.0),
        force_rate=fields_.number("force_rate", d.force_rate, 0.1, 20.0),
        force_approach_time=fields_.number("force_approach_time", d.force_approach_time, 0.05, 5.0),
        anticipation_shortfall=fields_.number("anticipation_shortfall", d.anticipation_shortfall,
                                              0.0, 2.0),
        threshold_margin=fields_.number("threshold_margin", d.threshold_margin, 0.0, 2.0),
        learning_rate=fields_.number("learning_rate", d.learning_rate, 0.0, 50.0),
        stall_force_rate=fields_.number("stall_force_rate", d.stall_force_rate, 0.0, 20.0),
        push_force=fields_.number("push_force", d.push_force, 0.0, 20.0),
        press_force=fields_.number("press_force", d.press_force, 0.0, 30.0),
        lateral_fraction=fields_.number("lateral_fraction", d.lateral_fraction, 0.0, 2.0),
        twist_per_newton=fields_.number("twist_per_newton", d.twist_per_newton, 0.0, 0.1),
        rise_time=fields_.number("rise_time", d.rise_time, 0.05, 5.0),
        reaction_delay=fields_.number("reaction_delay", d.reaction_delay, 0.0, 1.0),
        site_tolerance=fields_.number("site_tolerance", d.site_tolerance, 0.0002, 0.05),
        force_tolerance=fields_.number("force_tolerance", d.force_tolerance, 0.01, 5.0),
        dwell=fields_.number("dwell", d.dwell, 0.0, 30.0),
        pedal_delay=fields_.number("pedal_delay", d.pedal_delay, 0.0, 5.0),
        give_up_after=fields_.number("give_up_after", d.give_up_after, 1.0, 600.0),
        tremor=Tremor(amplitude, (float(band[0]), float(band[1]))),
    )
    fields_.reject_unknown()
    return hand


def check_hand(hand: HandModel, fixture: _core.VirtualFixtureParams, fail) -> None:
    """`fail(field, problem)` unless the hand can clear the fixture's dead zones with room to
    move: its most force along each axis is above the dead zone plus its first push's margin."""
    for key, limit, dead_zone in (("push_force", hand.push_force, fixture.path_dead_zone),
                                  ("press_force", hand.press_force, fixture.force_dead_zone)):
        if limit <= dead_zone + hand.threshold_margin:
            fail(f"hand.{key}", f"must exceed the fixture's dead zone ({dead_zone:g} N) plus "
                 f"hand.threshold_margin ({hand.threshold_margin:g} N)")


def parse_scenario(document: object, source: str,
                   fixture: _core.VirtualFixtureParams | None = None) -> Scenario:
    """A Scenario from a parsed YAML document, checked against the controller's virtual fixture
    (`fixture`, default config/controller.yaml's): the hand can clear its dead zones and every
    target force lies within [f_min, f_max]."""
    fixture = fixture or _core.virtual_fixture_params()
    root = _Fields(document, source, "")
    root.known.add("name")
    name = root.node.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        root.fail("name", f"expected a name, got {name!r}")
    seed = root.integer("seed", 0, 0, 2**31 - 1)
    root.known.add("style")
    style = root.node.get("style", "expert")
    if style not in STYLES:
        root.fail("style", f"expected one of {', '.join(STYLES)}, got {style!r}")
    start = root.child("start")
    start_s = start.number("s", None, 0.0, 1.0)
    start_force = start.number("force", None, fixture.f_min, fixture.f_max)
    start.reject_unknown()
    hand = _hand(root.child("hand"))
    for candidate in STYLES:
        check_hand(styled(hand, candidate), fixture, root.fail)
    root.known.add("steps")
    raw_steps = root.node.get("steps")
    if not isinstance(raw_steps, list) or not raw_steps:
        root.fail("steps", "expected a non-empty list of 'move: S' or 'compress: {...}'")
    steps: list[Move | Compress] = []
    for i, raw in enumerate(raw_steps):
        step = _Fields(raw, source, f"steps[{i}]")
        if set(step.node) == {"move"}:
            steps.append(Move(step.number("move", None, 0.0, 1.0)))
        elif set(step.node) == {"compress"}:
            c = step.child("compress")
            compress = Compress(at=c.number("at", None, 0.0, 1.0),
                                peak=c.number("peak", None, fixture.f_min, fixture.f_max),
                                rest=c.number("rest", None, fixture.f_min, fixture.f_max),
                                cycles=c.integer("cycles", 2, 1, 20),
                                until_closed=c.boolean("until_closed", False))
            if compress.peak <= compress.rest + hand.force_tolerance:
                c.fail("peak", f"must be above rest + hand.force_tolerance ({compress.rest:g} + "
                       f"{hand.force_tolerance:g} N)")
            c.reject_unknown()
            steps.append(compress)
        else:
            step.fail("", f"expected one key, 'move' or 'compress', got {sorted(step.node)}")
    root.reject_unknown()
    return Scenario(name, seed, start_s, start_force, hand, tuple(steps), style)


def load_scenario(path: Path, fixture: _core.VirtualFixtureParams | None = None) -> Scenario:
    """Reads and checks a scenario YAML file (ScenarioError naming the file and field)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: scenario not found")
    try:
        document = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ScenarioError(f"{path}: not valid YAML: {error}") from error
    return parse_scenario(document, str(path), fixture)


def scenario_document(scenario: Scenario) -> dict:
    """The YAML document of `scenario` (parse_scenario gives it back)."""
    hand = dataclasses.asdict(scenario.base_hand)
    hand["tremor"]["band"] = list(scenario.base_hand.tremor.band)
    steps = [{"move": step.to} if isinstance(step, Move) else {"compress": dataclasses.asdict(step)}
             for step in scenario.steps]
    return {"name": scenario.name, "seed": scenario.seed, "style": scenario.style,
            "start": {"s": scenario.start_s, "force": scenario.start_force}, "hand": hand,
            "steps": steps}


@dataclass(frozen=True)
class Observation:
    """What the clinician sees of the robot at robot time t (s)."""

    t: float
    s: float                          # path parameter (CONTROLLER_STATUS.s)
    f_d: float                        # N, the desired force (CONTROLLER_STATUS.f_d)
    orientation: np.ndarray           # probe orientation in B, w x y z
    lumen_closed: bool | None = False  # the image shows the vein's lumen closed (None: the image
                                       # is not judged yet — a press with until_closed waits)


@dataclass(frozen=True)
class Hand:
    """The clinician's output at one instant."""

    force: np.ndarray                 # N on the handle, B
    torque: np.ndarray                # N·m about the handle site, B
    pedal: bool
    phase: str                        # one of PHASES: what the clinician is doing


# A critically damped second-order response rises 10–90 % in 3.357/ω.
RISE_TIME_OMEGA = 3.357
STALL_MARGIN = 0.02      # N: a push this close to d̂ that moves nothing ...
STALL_TIME = 0.3         # s: ... for this long (beyond the delay) says the threshold is higher
# Letting go, the hand's force falls below the fixture's threshold after about this share of its
# rise time (the push's excess over the threshold is a small part of the push).
LET_GO_SHARE = 0.25


@dataclass(frozen=True)
class Axis:
    """One axis of the clinician's loop: the fixture's law along it as the clinician has learned
    it, and how it wants to drive the quantity (units of the quantity: m or N; of its rate: per s)."""

    dead_zone: float                  # N, the fixture's dead zone along the axis
    gain: float                       # rate per N beyond the dead zone
    limit: float                      # N, the most the hand pushes along it
    cruise: float                     # rate wanted far from the target
    approach_time: float              # s
    tolerance: float                  # close enough to the target
    still_rate: float                 # a rate below this is no motion


class HandServo:
    """The clinician's hand along one Axis (module docstring): each step(), from the error and
    rate it sees, the force it applies (signed, N), smoothed as the hand responds.

    The learned threshold d̂ is judged from what the hand did `delay` s ago (the reaction delay
    and the fixture's lag) and the rate seen now: moving at rate r, the threshold was
    F_then − |r| / gain, and d̂ follows that at learning_rate; not moving for STALL_TIME while it
    pushed with F_then near d̂ (or above), the threshold is higher, and d̂ rises at
    stall_force_rate. Within [0, limit]."""

    def __init__(self, axis: Axis, hand: HandModel, loop_delay: float, delay: float) -> None:
        self.axis = axis
        self.cruise = axis.cruise          # this action's (Clinician draws its spread)
        self.anticipation = max(0.0, loop_delay - hand.anticipation_shortfall)
        self.learning_rate = hand.learning_rate
        self.stall_force_rate = hand.stall_force_rate
        self.learned = axis.dead_zone + hand.threshold_margin
        self.omega = RISE_TIME_OMEGA / hand.rise_time
        self.delay = delay
        self.force = 0.0                   # N, the hand's force along the axis (signed)
        self._force_rate = 0.0             # N/s
        self._past: deque[tuple[float, float]] = deque()  # (t, |force|) for the inference
        self.intent = 0.0                  # N, what the hand is moving towards
        self._stalled_for = 0.0            # s a push near d̂ has moved nothing

    def wanted_rate(self, error: float, rate: float) -> float:
        """The rate the clinician wants for the error and rate it sees (0: let go)."""
        axis = self.axis
        if abs(error) <= axis.tolerance and abs(rate) < axis.still_rate:
            return 0.0  # still within its tolerance: no further nudge
        predicted = error - rate * self.anticipation
        excess = abs(predicted) - 0.5 * axis.tolerance
        if excess <= 0.0 or predicted * error < 0.0:
            return 0.0  # there, or about to be: let go (a push back only once past it)
        slowest = axis.tolerance / axis.approach_time
        return math.copysign(min(self.cruise, max(slowest, excess / axis.approach_time)), predicted)

    def _learn(self, t: float, wanted: float, rate: float, dt: float) -> None:
        while len(self._past) > 1 and self._past[1][0] <= t - self.delay:
            self._past.popleft()
        if not self._past or self._past[0][0] > t - self.delay or wanted == 0.0:
            return
        pushed = self._past[0][1]
        if abs(rate) < self.axis.still_rate and pushed >= self.learned - STALL_MARGIN:
            self._stalled_for += dt
            if self._stalled_for >= STALL_TIME:
                self.learned += self.stall_force_rate * dt  # nothing moves: push harder
            return
        self._stalled_for = 0.0
        if abs(rate) >= self.axis.still_rate and rate * wanted > 0.0:
            inferred = pushed - abs(rate) / self.axis.gain
            self.learned += min(1.0, self.learning_rate * dt) * (inferred - self.learned)
        self.learned = min(max(self.learned, 0.0), self.axis.limit)

    def step(self, t: float, error: float, rate: float, dt: float) -> float:
        wanted = self.wanted_rate(error, rate)
        self._learn(t, wanted, rate, dt)
        if wanted == 0.0:
            self.intent = 0.0
        else:
            magnitude = min(self.axis.limit, self.learned + abs(wanted) / self.axis.gain)
            self.intent = math.copysign(magnitude, wanted)
        # The hand: x'' = ω² (intent − x) − 2ω x', semi-implicit Euler in steps of ≤ 1 ms.
        steps = max(1, math.ceil(dt / 0.001))
        h = dt / steps
        for _ in range(steps):
            self._force_rate += h * (self.omega ** 2 * (self.intent - self.force)
                                     - 2.0 * self.omega * self._force_rate)
            self.force += h * self._force_rate
        self._past.append((t, abs(self.force)))
        return self.force

    def settled(self) -> bool:
        """The hand has let go (no intent, its force nearly gone)."""
        return self.intent == 0.0 and abs(self.force) < 0.05


class _Action(NamedTuple):
    kind: str                         # move | press | lift | pedal | dwell
    value: float                      # s, N, pedal held (1/0) or seconds
    step: int                         # index of its scenario step
    until_closed: bool = False        # a press that ends when the lumen is seen closed


class Clinician:
    """The scenario's hand and pedal, driven by what the clinician sees. Call step() with the
    newest observation at increasing robot times; done once the last step has finished."""

    def __init__(self, scenario: Scenario, path: _core.PathModel, run_seed: int = 0,
                 fixture: _core.VirtualFixtureParams | None = None) -> None:
        self.scenario = scenario
        self.hand = scenario.hand
        self.path = path
        self.fixture = fixture or _core.virtual_fixture_params()
        self.rng = np.random.default_rng([scenario.seed, run_seed])
        tremor = self.hand.tremor
        self.tremor_frequency = self.rng.uniform(*tremor.band, size=3)
        self.tremor_phase = self.rng.uniform(0.0, 2.0 * math.pi, size=3)
        self.actions = deque(self._plan())
        self.seen: deque[Observation] = deque()
        self._history: deque[Observation] = deque()  # the delayed view's recent past
        self.pedal = False
        self.done = False
        self.started_at: float | None = None
        self._last_t: float | None = None
        self._action_start: float | None = None
        self._action_new = True
        self._servos: dict[str, HandServo] = {}  # per axis: "path" or "probe"
        self._still_since: float | None = None
        self._lateral_sign = 1.0
        self._pushing = False
        self.waiting_for_image = False  # a press waits for the image to be judged at rest
        self._looking_since: float | None = None

    def _plan(self) -> list[_Action]:
        """The scenario as primitive actions."""
        hand = self.hand
        actions: list[_Action] = []
        for index, step in enumerate(self.scenario.steps):
            if isinstance(step, Move):
                actions += [_Action("move", step.to, index), _Action("dwell", hand.dwell, index)]
                continue
            actions += [_Action("move", step.at, index), _Action("dwell", hand.dwell, index),
                        _Action("pedal", 1.0, index), _Action("dwell", hand.pedal_delay, index)]
            for _ in range(step.cycles):
                actions += [_Action("press", step.peak, index, step.until_closed),
                            _Action("dwell", hand.dwell, index),
                            _Action("lift", step.rest, index), _Action("dwell", hand.dwell, index)]
            actions += [_Action("pedal", 0.0, index), _Action("dwell", hand.pedal_delay, index)]
        return actions

    @property
    def step_index(self) -> int:
        """The scenario step being carried out (len(steps) once done)."""
        return self.actions[0].step if self.actions else len(self.scenario.steps)

    @property
    def loop_delay(self) -> float:
        """s from what the clinician sees to the fixture's response to its hand letting go: the
        reaction, the hand's force falling below the threshold and the fixture's filter of f_i."""
        return (self.hand.reaction_delay + LET_GO_SHARE * self.hand.rise_time
                + 1.0 / (2.0 * math.pi * self.fixture.interaction_bandwidth))

    # -- what the clinician sees ------------------------------------------------------------
    def _observe(self, observation: Observation) -> Observation:
        """Remembers `observation`; returns the newest one at least reaction_delay old."""
        self.seen.append(observation)
        cutoff = observation.t - self.hand.reaction_delay
        while len(self.seen) > 1 and self.seen[1].t <= cutoff:
            self.seen.popleft()
        return self.seen[0]

    def _rate(self, attribute: str) -> float:
        """d(attribute)/dt of the delayed view over the last ~RATE_WINDOW s (0 with too little)."""
        history = self._history
        newest = history[-1]
        while len(history) > 1 and newest.t - history[0].t > RATE_WINDOW:
            history.popleft()
        span = newest.t - history[0].t
        if span < 0.5 * RATE_WINDOW:
            return 0.0
        return (getattr(newest, attribute) - getattr(history[0], attribute)) / span

    # -- the hand ---------------------------------------------------------------------------
    def _frame(self, seen: Observation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(tangent, probe axis, across) in B at the s the clinician sees."""
        tangent = np.asarray(self.path.position_ds(seen.s), dtype=float)
        tangent /= np.linalg.norm(tangent)
        w, x, y, z = seen.orientation
        axis = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
        across = np.cross(axis, tangent)
        return tangent, axis, across / np.linalg.norm(across)

    def _axis(self, name: str) -> Axis:
        hand, fixture = self.hand, self.fixture
        if name == "path":
            return Axis(fixture.path_dead_zone, fixture.path_gain, hand.push_force,
                        hand.cruise_speed, hand.approach_time, hand.site_tolerance, STILL_SPEED)
        return Axis(fixture.force_dead_zone, fixture.force_gain, hand.press_force, hand.force_rate,
                    hand.force_approach_time, hand.force_tolerance, STILL_FORCE_RATE)

    def _servo(self, name: str) -> HandServo:
        """The hand along axis `name` ("path" or "probe"); a new action along it draws its cruise
        spread."""
        servo = self._servos.get(name)
        if servo is None:
            fixture_lag = 1.0 / (2.0 * math.pi * self.fixture.interaction_bandwidth)
            servo = HandServo(self._axis(name), self.hand, self.loop_delay,
                              self.hand.reaction_delay + fixture_lag)
            self._servos[name] = servo
        if self._action_new:
            spread = self.hand.cruise_spread
            servo.cruise = servo.axis.cruise * (1.0 + float(self.rng.uniform(-spread, spread)))
            self._action_new = False
        return servo

    def _finish_action(self, t: float) -> None:
        self.actions.popleft()
        self._action_start, self._still_since, self._action_new = t, None, True
        if not self.actions:
            self.done = True
        else:  # a press that waits for the image waits from its start (until its step says)
            self.waiting_for_image = self.actions[0].kind == "press" and self.actions[0].until_closed

    def _drive(self, t: float, action: _Action, servo: HandServo, error: float, rate: float,
               dt: float) -> None:
        """One step of the hand along `servo`'s axis towards the action's target; finishes the
        action once the target is reached (as seen) and still."""
        servo.step(t, error, rate, dt)
        if servo.intent != 0.0 and not self._pushing and abs(servo.force) < 0.05:
            self._lateral_sign = float(self.rng.choice([-1.0, 1.0]))  # a push from rest
        self._pushing = servo.intent != 0.0
        still = abs(rate) < servo.axis.still_rate
        if abs(error) <= servo.axis.tolerance and still and servo.intent == 0.0:
            self._still_since = self._still_since if self._still_since is not None else t
            if t - self._still_since >= self.hand.reaction_delay and servo.settled():
                self._finish_action(t)
        else:
            self._still_since = None
        if self._action_start is not None and t - self._action_start > self.hand.give_up_after:
            raise ClinicianStuck(f"simulated clinician: {action.kind} to {action.value:g} not done "
                                 f"after {self.hand.give_up_after:g} s (error {error:.4g} as seen)")

    def step(self, observation: Observation) -> Hand:
        """The hand and pedal at observation.t (robot time, s)."""
        t = observation.t
        if self.started_at is None:
            self.started_at = self._action_start = t
        dt = 0.0 if self._last_t is None else max(0.0, t - self._last_t)
        self._last_t = t
        seen = self._observe(observation)
        self._history.append(seen)
        tangent, axis, across = self._frame(seen)
        phase = "still"
        acting = None
        if self.actions:
            action = self.actions[0]
            if action.kind == "move":
                length = self.path.path_length
                acting = self._servo("path")
                self._drive(t, action, acting, (action.value - seen.s) * length,
                            self._rate("s") * length, dt)
                phase = "moving"
            elif action.kind in ("press", "lift"):
                looking = action.until_closed and observation.lumen_closed is None
                if looking:  # not judged yet: hold still until it is (give_up_after applies)
                    self._looking_since = self._looking_since if self.waiting_for_image \
                        and self._looking_since is not None else t
                    self.waiting_for_image = True
                    self._action_start = t  # the press's own time starts once it can press
                    if t - self._looking_since > self.hand.give_up_after:
                        raise ClinicianStuck(f"simulated clinician: the image was not judged "
                                             f"within {self.hand.give_up_after:g} s")
                else:
                    self.waiting_for_image = False
                    closed = action.until_closed and bool(seen.lumen_closed)
                    error = 0.0 if closed else action.value - seen.f_d  # seen closed: stop
                    acting = self._servo("probe")
                    self._drive(t, action, acting, error, self._rate("f_d"), dt)
                    phase = "compression" if action.kind == "press" else "release"
            elif action.kind == "pedal":
                self.pedal = bool(action.value)
                self._finish_action(t)
            elif t - self._action_start >= action.value:  # dwell
                self._finish_action(t)
        for servo in self._servos.values():
            if servo is not acting:
                servo.step(t, 0.0, 0.0, dt)  # a hand not acting along it lets go
        along = self._servos["path"].force if "path" in self._servos else 0.0
        press = self._servos["probe"].force if "probe" in self._servos else 0.0
        push = abs(along) + abs(press)
        force = along * tangent + press * axis + self.hand.lateral_fraction * push * self._lateral_sign * across
        force = force + self.hand.tremor.amplitude * np.sin(
            2.0 * math.pi * self.tremor_frequency * t + self.tremor_phase)
        torque = self.hand.twist_per_newton * along * self._lateral_sign * axis
        return Hand(force, torque, self.pedal, phase)

    def let_go(self) -> Hand:
        """The hand off the handle and the pedal released (end of the scenario, or an abort)."""
        self.pedal = False
        return Hand(np.zeros(3), np.zeros(3), False, "still")
