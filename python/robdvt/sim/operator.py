"""The simulated clinician: human-like hand forces on the probe's handle and a foot pedal, for
INTERACT (the 6D path virtual fixture, paper Sec. IV-B). A library (the benchmark, the exam
workflow) and, through robdvt.sim.operator_lcm, the process `robdvt sim operator`.

The hand (all forces on the handle, in B; frames from the path model at the s the clinician sees):
  * pushes are minimum-jerk ramps up to a peak force, held, and ramped back down, never steps;
  * a push along the path tangent (Eq. 7) carries a lateral component across the path,
    `lateral_fraction` of the push with a random sign per push, and a twist about the probe axis,
    `twist_per_newton` N·m per N of push; a press along the probe axis (Eq. 8) carries the same
    lateral fraction;
  * physiological tremor on every axis throughout: a sinusoid of `tremor.amplitude` N per axis
    at a frequency drawn in `tremor.band` (8–12 Hz) with a random phase;
  * a reaction delay: the clinician acts on what the robot was doing `reaction_delay` s ago;
  * closed-loop intent: a push along the path is let go once the probe (as seen, plus what it
    covers in the delay and `anticipation` of the ramp down) reaches the target site, and
    repeated, `correction_scale` softer, if it stopped further than `site_tolerance` from it; a
    press is let go once f_d (as seen, plus its rise in the delay and the ramp down) reaches the
    target force within `force_tolerance`, and repeated likewise, the other way (a lift) if f_d
    coasted past the target;
  * a push that moves nothing (the probe, or f_d, still for `stall_time` s after the push
    peaked: a soft correction inside the fixture's dead zone) is let go and repeated at full
    force; after MAX_ATTEMPTS pushes towards one target the clinician gives up (ClinicianStuck).
At a compression site: move there, hold the pedal, press along the probe axis to raise f_d to
`peak`, let go and dwell, lift to lower f_d to `rest`, dwell, `cycles` times, release the pedal.

Scenarios are YAML (scenarios/paper-phri.yaml; every field below, validated, unknown fields are
errors naming the file and field):

    name: paper-phri
    seed: 1                       # tremor, lateral signs, push spread; a run seed is added
    start: {s: 0.1, force: 3.0}   # where the exam lands and INTERACT's starting f_d, N
    hand: {push_force: 2.0, ...}  # HandModel's fields, below
    steps:
      - move: 0.35                # push the probe along the path to s = 0.35
      - compress: {at: 0.3, peak: 8.0, rest: 3.0, cycles: 2}

Units SI (N, N·m, s, m); s is normalised arc length on the path.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from robdvt import _core

PHASES = ("moving", "compression", "release", "still")
STILL_SPEED = 1e-4       # m/s along the path (as seen): the probe is not moving
STILL_FORCE_RATE = 0.05  # N/s of f_d (as seen): f_d is not moving


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message names the file and the field."""


class ClinicianStuck(RuntimeError):
    """The clinician pushed towards a site or a force MAX_ATTEMPTS times without reaching it."""


@dataclass(frozen=True)
class Tremor:
    amplitude: float = 0.15           # N per axis (sinusoid amplitude)
    band: tuple[float, float] = (8.0, 12.0)  # Hz


@dataclass(frozen=True)
class HandModel:
    push_force: float = 2.0           # N, peak of a push along the path
    push_spread: float = 0.1          # each push's peak is push_force · (1 ± spread), uniform
    lateral_fraction: float = 0.15    # of every push, across the path
    twist_per_newton: float = 0.01    # N·m about the probe axis per N of a push along the path
    press_force: float = 3.5          # N along the probe axis into the skin (raises f_d)
    lift_force: float = 3.5           # N along the probe axis out of the skin (lowers f_d)
    rise_time: float = 0.4            # s of each minimum-jerk ramp up or down
    anticipation: float = 0.3         # the probe (or f_d) keeps going this fraction of rise_time
                                      # after the clinician begins to let go, as they expect
    correction_scale: float = 0.6     # a further push towards the same target is this much softer
    reaction_delay: float = 0.15      # s
    site_tolerance: float = 0.002     # m along the path: close enough to a site
    force_tolerance: float = 0.3      # N: close enough to a target f_d
    dwell: float = 1.0                # s of stillness after reaching a site or a force
    stall_time: float = 0.5           # s a push may peak with nothing moving before it is let go
    pedal_delay: float = 0.3          # s between the foot and the hand
    tremor: Tremor = field(default_factory=Tremor)


@dataclass(frozen=True)
class Move:
    to: float                         # s


@dataclass(frozen=True)
class Compress:
    at: float                         # s of the site
    peak: float                       # N, f_d to press up to
    rest: float                       # N, f_d to lift back to
    cycles: int = 2


@dataclass(frozen=True)
class Scenario:
    name: str
    seed: int
    start_s: float
    start_force: float
    hand: HandModel
    steps: tuple[Move | Compress, ...]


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
        push_force=fields_.number("push_force", d.push_force, 0.0, 20.0),
        push_spread=fields_.number("push_spread", d.push_spread, 0.0, 0.5),
        lateral_fraction=fields_.number("lateral_fraction", d.lateral_fraction, 0.0, 2.0),
        twist_per_newton=fields_.number("twist_per_newton", d.twist_per_newton, 0.0, 0.1),
        press_force=fields_.number("press_force", d.press_force, 0.0, 30.0),
        lift_force=fields_.number("lift_force", d.lift_force, 0.0, 30.0),
        rise_time=fields_.number("rise_time", d.rise_time, 0.05, 5.0),
        anticipation=fields_.number("anticipation", d.anticipation, 0.0, 2.0),
        correction_scale=fields_.number("correction_scale", d.correction_scale, 0.1, 1.0),
        reaction_delay=fields_.number("reaction_delay", d.reaction_delay, 0.0, 1.0),
        site_tolerance=fields_.number("site_tolerance", d.site_tolerance, 0.0002, 0.05),
        force_tolerance=fields_.number("force_tolerance", d.force_tolerance, 0.01, 5.0),
        dwell=fields_.number("dwell", d.dwell, 0.0, 30.0),
        stall_time=fields_.number("stall_time", d.stall_time, 0.05, 10.0),
        pedal_delay=fields_.number("pedal_delay", d.pedal_delay, 0.0, 5.0),
        tremor=Tremor(amplitude, (float(band[0]), float(band[1]))),
    )
    fields_.reject_unknown()
    return hand


def parse_scenario(document: object, source: str,
                   fixture: _core.VirtualFixtureParams | None = None) -> Scenario:
    """A Scenario from a parsed YAML document, checked against the controller's virtual fixture
    (`fixture`, default config/controller.yaml's): every push must pass its dead zones and every
    target force lie within [f_min, f_max]."""
    fixture = fixture or _core.virtual_fixture_params()
    root = _Fields(document, source, "")
    root.known.add("name")
    name = root.node.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        root.fail("name", f"expected a name, got {name!r}")
    seed = root.integer("seed", 0, 0, 2**31 - 1)
    start = root.child("start")
    start_s = start.number("s", None, 0.0, 1.0)
    start_force = start.number("force", None, fixture.f_min, fixture.f_max)
    start.reject_unknown()
    hand = _hand(root.child("hand"))
    if hand.push_force * (1.0 - hand.push_spread) <= fixture.path_dead_zone:
        root.fail("hand.push_force", f"pushes must exceed the path dead zone "
                  f"({fixture.path_dead_zone:g} N) even at the low end of push_spread")
    for key, value in (("press_force", hand.press_force), ("lift_force", hand.lift_force)):
        if value <= fixture.force_dead_zone:
            root.fail(f"hand.{key}", f"must exceed the force dead zone ({fixture.force_dead_zone:g} N)")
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
                                cycles=c.integer("cycles", 2, 1, 20))
            if compress.peak <= compress.rest + hand.force_tolerance:
                c.fail("peak", f"must be above rest + hand.force_tolerance ({compress.rest:g} + "
                       f"{hand.force_tolerance:g} N)")
            c.reject_unknown()
            steps.append(compress)
        else:
            step.fail("", f"expected one key, 'move' or 'compress', got {sorted(step.node)}")
    root.reject_unknown()
    return Scenario(name, seed, start_s, start_force, hand, tuple(steps))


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


def minimum_jerk(x: float) -> float:
    """The minimum-jerk blend 10x³ − 15x⁴ + 6x⁵ of x clamped to [0, 1]: 0 → 1 with zero
    velocity and acceleration at both ends."""
    x = min(max(x, 0.0), 1.0)
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


@dataclass(frozen=True)
class Observation:
    """What the clinician sees of the robot at robot time t (s)."""

    t: float
    s: float                          # path parameter (CONTROLLER_STATUS.s)
    f_d: float                        # N, the desired force (CONTROLLER_STATUS.f_d)
    orientation: np.ndarray           # probe orientation in B, w x y z


@dataclass(frozen=True)
class Hand:
    """The clinician's output at one instant."""

    force: np.ndarray                 # N on the handle, B
    torque: np.ndarray                # N·m about the handle site, B
    pedal: bool
    phase: str                        # one of PHASES: what the clinician is doing


class _Ramp:
    """A force magnitude that follows minimum-jerk ramps: up to a peak, then down to zero."""

    def __init__(self, peak: float, start: float, duration: float) -> None:
        self.peak, self.start, self.duration = peak, start, duration
        self.release_at: float | None = None

    def value(self, t: float) -> float:
        up = self.peak * minimum_jerk((t - self.start) / self.duration)
        if self.release_at is None:
            return up
        held = self.peak * minimum_jerk((self.release_at - self.start) / self.duration)
        return held * (1.0 - minimum_jerk((t - self.release_at) / self.duration))

    def release(self, t: float) -> None:
        if self.release_at is None:
            self.release_at = t

    def finished(self, t: float) -> bool:
        return self.release_at is not None and t >= self.release_at + self.duration


class Clinician:
    """The scenario's hand and pedal, driven by what the clinician sees. Call step() with the
    newest observation at increasing robot times; done once the last step has finished."""

    MAX_ATTEMPTS = 6  # pushes towards one target before the clinician gives up (ClinicianStuck)

    def __init__(self, scenario: Scenario, path: _core.PathModel, run_seed: int = 0) -> None:
        self.scenario = scenario
        self.hand = scenario.hand
        self.path = path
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
        self._action_start: float | None = None
        self._ramp: _Ramp | None = None
        self._direction_sign = 1.0
        self._lateral_sign = 1.0
        self._attempts = 0
        self._stalled = False            # the last push moved nothing: the next is at full force
        self._settle_since: float | None = None
        self._still_since: float | None = None  # robot time the pushed quantity stopped moving

    def _plan(self) -> list[tuple[str, float, int]]:
        """The scenario as primitive actions: (kind, argument, index of its scenario step)."""
        actions: list[tuple[str, float, int]] = []
        for index, step in enumerate(self.scenario.steps):
            if isinstance(step, Move):
                kinds = [("move", step.to), ("dwell", self.hand.dwell)]
            else:
                kinds = [("move", step.at), ("dwell", self.hand.dwell), ("pedal", True),
                         ("dwell", self.hand.pedal_delay)]
                for _ in range(step.cycles):
                    kinds += [("press", step.peak), ("dwell", self.hand.dwell),
                              ("lift", step.rest), ("dwell", self.hand.dwell)]
                kinds += [("pedal", False), ("dwell", self.hand.pedal_delay)]
            actions += [(kind, argument, index) for kind, argument in kinds]
        return actions

    @property
    def step_index(self) -> int:
        """The scenario step being carried out (len(steps) once done)."""
        return self.actions[0][2] if self.actions else len(self.scenario.steps)

    # -- what the clinician sees ------------------------------------------------------------
    def _observe(self, observation: Observation) -> Observation:
        """Remembers `observation`; returns the newest one at least reaction_delay old."""
        self.seen.append(observation)
        cutoff = observation.t - self.hand.reaction_delay
        while len(self.seen) > 1 and self.seen[1].t <= cutoff:
            self.seen.popleft()
        return self.seen[0]

    def _rate(self, attribute: str, window: float = 0.05) -> float:
        """d(attribute)/dt of the delayed view over the last ~window s (0 with too little)."""
        history = self._history
        newest = history[-1]
        while len(history) > 1 and newest.t - history[0].t > window:
            history.popleft()
        span = newest.t - history[0].t
        if span < 0.5 * window:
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

    def _new_push(self, t: float, peak: float) -> None:
        spread = self.hand.push_spread
        if self._attempts and not self._stalled:
            peak *= self.hand.correction_scale
        self._stalled = False
        self._still_since = None
        self._ramp = _Ramp(peak * (1.0 + self.rng.uniform(-spread, spread)), t, self.hand.rise_time)
        self._lateral_sign = float(self.rng.choice([-1.0, 1.0]))
        self._attempts += 1
        if self._attempts > self.MAX_ATTEMPTS:
            raise ClinicianStuck(f"simulated clinician: no progress after {self.MAX_ATTEMPTS} pushes "
                               f"({self.actions[0][0]} {self.actions[0][1]:g})")

    @property
    def _coast_time(self) -> float:
        """How long what the clinician sees keeps going once they begin to let go, s."""
        return self.hand.reaction_delay + self.hand.anticipation * self.hand.rise_time

    def _let_go_if_stalled(self, t: float, ramp: _Ramp, moving: bool) -> None:
        """Lets go of a push that has peaked while what it pushes (as seen) does not move."""
        if ramp.release_at is not None or t < ramp.start + ramp.duration or moving:
            self._still_since = None
            return
        self._still_since = self._still_since if self._still_since is not None else t
        if t - self._still_since >= self.hand.stall_time:
            ramp.release(t)
            self._stalled = True

    def _finish_action(self, t: float) -> None:
        self.actions.popleft()
        self._action_start, self._ramp, self._attempts, self._settle_since = t, None, 0, None
        if not self.actions:
            self.done = True

    def _move(self, t: float, target: float, seen: Observation) -> tuple[float, str]:
        """Push magnitude (signed along the tangent) towards path parameter `target`."""
        # The direction of each push is set when it starts: an overshoot is a new push back.
        length = self.path.path_length
        remaining = (target - seen.s) * length                  # m, as seen
        speed = self._rate("s") * length                        # m/s, as seen
        if self._ramp is None:
            if abs(remaining) <= self.hand.site_tolerance:
                self._finish_action(t)
                return 0.0, "still"
            self._direction_sign = math.copysign(1.0, remaining)
            self._new_push(t, self.hand.push_force)
            self._settle_since = None
        ramp = self._ramp
        # Let go once the probe will coast to the site: what it covers in the delay and the ramp.
        ahead = abs(speed) * self._coast_time
        if self._direction_sign * remaining - ahead <= self.hand.site_tolerance:
            ramp.release(t)
        self._let_go_if_stalled(t, ramp, abs(speed) >= STILL_SPEED)
        if ramp.finished(t):
            if abs(speed) < STILL_SPEED:
                self._settle_since = self._settle_since if self._settle_since is not None else t
                if t - self._settle_since >= self.hand.reaction_delay:
                    self._ramp = None  # stopped: at the site, or push again
            return 0.0, "moving"
        return self._direction_sign * ramp.value(t), "moving"

    def _press(self, t: float, target: float, seen: Observation, raise_force: bool) -> tuple[float, str]:
        """Press magnitude (signed along the probe axis) towards desired force `target`."""
        # As for a move, the direction of each push is set when it starts: a coast past the
        # target is corrected by a softer push the other way.
        if self._ramp is None:
            if abs(target - seen.f_d) <= self.hand.force_tolerance:
                self._finish_action(t)
                return 0.0, "still"
            self._direction_sign = math.copysign(1.0, target - seen.f_d)
            pressing = self._direction_sign > 0.0
            self._new_push(t, self.hand.press_force if pressing else self.hand.lift_force)
            self._settle_since = None
        ramp = self._ramp
        remaining = self._direction_sign * (target - seen.f_d)  # N still to go, as seen
        rate = self._rate("f_d")
        ahead = abs(rate) * self._coast_time
        if remaining - ahead <= self.hand.force_tolerance:
            ramp.release(t)
        self._let_go_if_stalled(t, ramp, abs(rate) >= STILL_FORCE_RATE)
        phase = "compression" if raise_force else "release"
        if ramp.finished(t):
            self._settle_since = self._settle_since if self._settle_since is not None else t
            if t - self._settle_since >= self.hand.reaction_delay:
                self._ramp = None
            return 0.0, phase
        return self._direction_sign * ramp.value(t), phase

    def step(self, observation: Observation) -> Hand:
        """The hand and pedal at observation.t (robot time, s)."""
        t = observation.t
        if self.started_at is None:
            self.started_at = self._action_start = t
        seen = self._observe(observation)
        self._history.append(seen)
        tangent, axis, across = self._frame(seen)
        along = press = 0.0
        phase = "still"
        if self.actions:
            kind, argument, _ = self.actions[0]
            if kind == "move":
                along, phase = self._move(t, argument, seen)
            elif kind in ("press", "lift"):
                press, phase = self._press(t, argument, seen, kind == "press")
            elif kind == "pedal":
                self.pedal = bool(argument)
                self._finish_action(t)
            elif t - self._action_start >= argument:  # dwell
                self._finish_action(t)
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
