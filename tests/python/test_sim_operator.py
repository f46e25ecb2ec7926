"""The simulated clinician (robdvt.sim.operator): scenario validation, its styles, the hand's
smooth pushes, tremor, lateral share and reaction delay on known answers, and its closed loop
against the controller's own virtual fixture laws (_core.VirtualFixture) with a probe that
follows them: it converges on a site from either side without overshooting its tolerance, clears
the dead zone whatever the estimate's friction takes from a push, and stops pressing once it sees
the lumen closed."""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from pathlib import Path

import numpy as np
import pytest
import yaml

from robdvt import _core
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT
from robdvt.sim.operator import (
    Clinician,
    Compress,
    Move,
    Observation,
    ScenarioError,
    load_scenario,
    parse_scenario,
    scenario_document,
    styled,
)
from robdvt.sim.oracle import oracle_path_model

PAPER_SCENARIO = REPO_ROOT / "scenarios" / "paper-phri.yaml"
DT = 0.001       # s, the fixture's tick (the controller's)
ANSWER = 0.005   # s between the clinician's answers (robdvt.sim.operator_lcm's lockstep period)


@pytest.fixture(scope="module")
def path() -> _core.PathModel:
    return oracle_path_model(DEFAULT_PHANTOM)


def paper_document(**changes) -> dict:
    document = yaml.safe_load(PAPER_SCENARIO.read_text())
    document.update(changes)
    return document


def test_the_paper_scenario_moves_between_sections_then_compresses_three_sites_twice():
    scenario = load_scenario(PAPER_SCENARIO)
    moves = [step for step in scenario.steps if isinstance(step, Move)]
    sites = [step for step in scenario.steps if isinstance(step, Compress)]
    assert len(moves) == 4 and len(sites) == 3
    assert all(site.cycles == 2 for site in sites)
    assert scenario.steps.index(sites[0]) == len(moves)  # the moving part first, as in Fig. 9–10


@pytest.mark.parametrize(("changes", "message"), [
    ({"speed": 3}, "field 'speed': unknown field"),
    ({"start": {"s": 1.5, "force": 3.0}}, "field 'start.s': expected 0 to 1"),
    ({"start": {"s": 0.1}}, "field 'start.force': required"),
    ({"hand": {"push_force": 1.05}}, "field 'hand.push_force': must exceed the fixture's dead zone"),
    ({"hand": {"press_force": 1.2}}, "field 'hand.press_force': must exceed the fixture's dead zone"),
    ({"style": "sloppy"}, "field 'style': expected one of expert, novice, hurried"),
    ({"steps": [{"compress": {"at": 0.3, "peak": 8.0, "rest": 3.0, "until_closed": 1}}]},
     "field 'steps[0].compress.until_closed': expected true or false"),
    ({"hand": {"tremor": {"band": [12, 8]}}}, "field 'hand.tremor.band'"),
    ({"hand": {"grip": 1}}, "field 'hand.grip': unknown field"),
    ({"steps": [{"walk": 0.3}]}, "field 'steps[0]': expected one key"),
    ({"steps": [{"compress": {"at": 0.3, "peak": 14.0, "rest": 3.0}}]},
     "field 'steps[0].compress.peak': expected 2 to 12"),  # above the fixture's f_max
    ({"steps": [{"compress": {"at": 0.3, "peak": 3.1, "rest": 3.0}}]},
     "field 'steps[0].compress.peak': must be above rest"),
    ({"steps": []}, "field 'steps': expected a non-empty list"),
])
def test_a_bad_scenario_names_the_file_and_the_field(changes, message):
    with pytest.raises(ScenarioError, match="paper-phri.yaml: " + message.replace("(", r"\(").replace("[", r"\[")):
        parse_scenario(paper_document(**changes), str(PAPER_SCENARIO))


class IdealProbe:
    """The controller's virtual fixture laws with a probe that is exactly where they say and
    presses exactly f_d: what the clinician would see of a perfect controller. The lumen under
    it closes once f_d reaches `closing_force` (N; None: never)."""

    def __init__(self, path: _core.PathModel, s: float, f_d: float,
                 closing_force: float | None = None) -> None:
        self.path = path
        self.fixture = _core.VirtualFixture(_core.virtual_fixture_params())
        self.fixture.reset(s, f_d, np.zeros(3))
        self.closing_force = closing_force
        self.t = 0.0

    def observation(self) -> Observation:
        f_d = self.fixture.desired_force
        closed = self.closing_force is not None and f_d >= self.closing_force
        return Observation(self.t, self.fixture.s, f_d, np.asarray(self.path.orientation(self.fixture.s)),
                           lumen_closed=closed)

    def felt(self, force: np.ndarray) -> np.ndarray:
        """The hand's force as the fixture feels it."""
        return force

    def step(self, force: np.ndarray, pedal: bool, ticks: int = 1) -> None:
        """`ticks` fixture ticks with the hand's force held (the path's frame taken once)."""
        s = self.fixture.s
        tangent = np.asarray(self.path.position_ds(s))
        tangent /= np.linalg.norm(tangent)
        w, x, y, z = np.asarray(self.path.orientation(s))
        axis = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
        for _ in range(ticks):
            self.fixture.update(self.felt(force), tangent, axis, pedal, self.path.path_length, 1.0, DT)
            self.t += DT


class StickyProbe(IdealProbe):
    """An IdealProbe whose fixture feels a push along the path `loss` N weaker (the estimate's
    friction residual against the motion, up to 0.9 N on the default plant)."""

    def __init__(self, path: _core.PathModel, s: float, f_d: float, loss: float) -> None:
        super().__init__(path, s, f_d)
        self.loss = loss

    def felt(self, force: np.ndarray) -> np.ndarray:
        tangent = np.asarray(self.path.position_ds(self.fixture.s))
        tangent /= np.linalg.norm(tangent)
        along = float(force @ tangent)
        felt = math.copysign(max(abs(along) - self.loss, 0.0), along)
        return force + (felt - along) * tangent


class LaggingProbe(IdealProbe):
    """An IdealProbe whose fixture feels the hand `lag` s late (on the real robot: the estimate's
    filter and the arm's response), so f_d keeps moving after the clinician lets go."""

    def __init__(self, path: _core.PathModel, s: float, f_d: float, lag: float) -> None:
        super().__init__(path, s, f_d)
        self.queue = deque([np.zeros(3)] * round(lag / DT))

    def felt(self, force: np.ndarray) -> np.ndarray:
        self.queue.append(force)
        return self.queue.popleft()


def drive(clinician: Clinician, probe: IdealProbe, limit: float = 300.0) -> list:
    """Runs the clinician against the probe, an answer every ANSWER s held for the fixture's
    ticks in between (as over LCM), until done; returns (t, hand, s, f_d) per answer."""
    record = []
    ticks = round(ANSWER / DT)
    while not clinician.done and probe.t < limit:
        hand = clinician.step(probe.observation())
        record.append((probe.t, hand, probe.fixture.s, probe.fixture.desired_force))
        probe.step(hand.force, hand.pedal, ticks)
    assert clinician.done, "the clinician did not finish the scenario"
    return record


@pytest.fixture(scope="module")
def paper_run(path) -> tuple:
    """The paper scenario on the fixture's own laws: (scenario, clinician, record)."""
    scenario = load_scenario(PAPER_SCENARIO)
    clinician = Clinician(scenario, path, run_seed=3)
    return scenario, clinician, drive(clinician, IdealProbe(path, scenario.start_s, scenario.start_force))


def one_move(start: float, to: float, style: str = "expert", seed: int = 0) -> tuple:
    document = {"name": "move", "seed": seed, "style": style, "start": {"s": start, "force": 3.0},
                "steps": [{"move": to}]}
    return parse_scenario(document, "move.yaml")


def test_on_the_fixtures_own_laws_the_clinician_reaches_every_site_and_force(path, paper_run):
    scenario, _, record = paper_run
    t = np.array([r[0] for r in record])
    s = np.array([r[2] for r in record])
    f_d = np.array([r[3] for r in record])
    pedal = np.array([r[1].pedal for r in record])
    tolerance = scenario.hand.site_tolerance / path.path_length
    for step in scenario.steps:
        site = step.to if isinstance(step, Move) else step.at
        assert np.min(np.abs(s - site)) < tolerance, f"site {site:g} never reached"
    # Each compression reaches its peak and comes back to rest, twice per site, pedal held.
    sites = [step for step in scenario.steps if isinstance(step, Compress)]
    pressed = np.flatnonzero(np.diff(pedal.astype(int)) == 1) + 1
    released = np.flatnonzero(np.diff(pedal.astype(int)) == -1) + 1
    assert len(pressed) == len(released) == len(sites)
    for site, start, end in zip(sites, pressed, released, strict=True):
        assert abs(s[start] - site.at) < tolerance
        assert np.ptp(s[start:end]) < 1e-3  # s stays put while the pedal is held
        peaks = f_d[start:end]
        above = peaks > 0.5 * (site.peak + site.rest)
        rising_edges = np.count_nonzero(np.diff(above.astype(int)) == 1)
        assert rising_edges == site.cycles
        assert peaks.max() == pytest.approx(site.peak, abs=scenario.hand.force_tolerance)
        assert f_d[end - 1] == pytest.approx(site.rest, abs=scenario.hand.force_tolerance)
    assert t[-1] < 120.0


@pytest.mark.parametrize("loss", [0.0, 0.5, 0.9])
@pytest.mark.parametrize(("start", "to"), [(0.20, 0.25), (0.30, 0.25), (0.25, 0.26), (0.25, 0.24)])
def test_the_clinician_converges_on_a_site_from_either_side_within_its_tolerance(path, start, to, loss):
    # Closed loop on the site error: from below and above, far (15 mm) and near (3 mm), and with
    # the estimate taking up to 0.9 N from every push (the dead zone then needs 1.9 N): the probe
    # ends within the 2 mm tolerance and never goes further past the site than that.
    scenario = one_move(start, to)
    probe = StickyProbe(path, start, 3.0, loss)
    record = drive(Clinician(scenario, path, run_seed=1), probe, limit=60.0)
    error = (np.array([r[2] for r in record]) - to) * path.path_length  # m, + beyond the site
    beyond = error * math.copysign(1.0, to - start)
    tolerance = scenario.hand.site_tolerance
    assert abs(error[-1]) <= tolerance
    assert beyond.max() <= tolerance
    # Every push cleared the dead zone plus the loss: the probe moved from the start at once.
    assert record[-1][0] < 15.0


def test_a_push_that_moves_nothing_grows_until_it_moves(path):
    # 0.9 N lost: the first push (the dead zone plus its 0.15 N margin) moves nothing; the
    # clinician pushes harder until it does, past 1.9 N, and no harder than it needs.
    scenario = one_move(0.20, 0.25)
    probe = StickyProbe(path, 0.20, 3.0, loss=0.9)
    record = drive(Clinician(scenario, path, run_seed=2), probe, limit=60.0)
    tangent = np.asarray(path.position_ds(0.22))
    tangent /= np.linalg.norm(tangent)
    along = np.array([r[1].force @ tangent for r in record])
    assert along.max() > 1.9 + 0.05
    assert along.max() < scenario.hand.push_force
    assert abs(record[-1][2] - 0.25) * path.path_length <= scenario.hand.site_tolerance


def test_the_clinician_corrects_a_force_that_coasted_past_its_target(path):
    # Felt 0.2 s late, f_d keeps rising after the clinician lets go: it ends within its 0.3 N
    # tolerance of the 6 N peak and the 3 N rest all the same.
    document = {"name": "lagging", "seed": 2, "start": {"s": 0.3, "force": 3.0},
                "steps": [{"compress": {"at": 0.3, "peak": 6.0, "rest": 3.0, "cycles": 1}}]}
    scenario = parse_scenario(document, "lagging.yaml")
    probe = LaggingProbe(path, scenario.start_s, scenario.start_force, lag=0.2)
    record = drive(Clinician(scenario, path, run_seed=0), probe)
    f_d = np.array([r[3] for r in record])
    phase = np.array([r[1].phase for r in record])
    tolerance = scenario.hand.force_tolerance
    held_peak = f_d[np.flatnonzero(phase == "release")[0]]  # where the lift begins
    assert held_peak == pytest.approx(6.0, abs=tolerance)
    assert f_d[-1] == pytest.approx(3.0, abs=tolerance)


def test_a_press_until_closed_stops_once_the_lumen_is_seen_closed(path):
    # A healthy vein closing at 4.2 N under a press aimed at 12 N: the clinician stops pressing
    # once it sees the lumen closed (a reaction delay later), well short of 12 N, and lifts back.
    document = {"name": "closing", "seed": 3, "start": {"s": 0.3, "force": 2.0},
                "steps": [{"compress": {"at": 0.3, "peak": 12.0, "rest": 2.0, "cycles": 1,
                                        "until_closed": True}}]}
    scenario = parse_scenario(document, "closing.yaml")
    probe = IdealProbe(path, 0.3, 2.0, closing_force=4.2)
    record = drive(Clinician(scenario, path, run_seed=0), probe)
    f_d = np.array([r[3] for r in record])
    assert 4.2 <= f_d.max() < 4.2 + 3.0 * 1.0  # what f_d gains at 3 N/s in its loop, at most
    assert f_d[-1] == pytest.approx(2.0, abs=scenario.hand.force_tolerance)
    # Without the lumen closing it presses to the peak.
    open_probe = IdealProbe(path, 0.3, 2.0)
    record = drive(Clinician(scenario, path, run_seed=0), open_probe)
    assert max(r[3] for r in record) == pytest.approx(12.0, abs=scenario.hand.force_tolerance)


class UnjudgedProbe(IdealProbe):
    """An IdealProbe whose image is not judged (lumen_closed None) before robot time `judged_at`."""

    def __init__(self, path: _core.PathModel, s: float, f_d: float, judged_at: float) -> None:
        super().__init__(path, s, f_d)
        self.judged_at = judged_at

    def observation(self) -> Observation:
        seen = super().observation()
        return dataclasses.replace(seen, lumen_closed=None) if self.t < self.judged_at else seen


def test_a_press_until_closed_waits_until_the_image_at_rest_has_been_judged(path):
    # The exam's segmenter has not judged enough rest frames for 4 s: the clinician holds the
    # pedal and f_d at rest, looking, and presses only then.
    document = {"name": "looking", "seed": 3, "start": {"s": 0.3, "force": 2.0},
                "steps": [{"compress": {"at": 0.3, "peak": 6.0, "rest": 2.0, "cycles": 1,
                                        "until_closed": True}}]}
    scenario = parse_scenario(document, "looking.yaml")
    probe = UnjudgedProbe(path, 0.3, 2.0, judged_at=4.0)
    record = drive(Clinician(scenario, path, run_seed=0), probe)
    t = np.array([r[0] for r in record])
    f_d = np.array([r[3] for r in record])
    pedal = np.array([r[1].pedal for r in record])
    assert pedal[(t > 2.0) & (t < 4.0)].all()                 # the pedal held meanwhile ...
    assert np.abs(f_d[t < 4.0] - 2.0).max() < 0.05            # ... and f_d at rest
    assert f_d.max() == pytest.approx(6.0, abs=scenario.hand.force_tolerance)  # then the press


def test_the_styles_change_the_hand_as_stated():
    hand = load_scenario(PAPER_SCENARIO).base_hand
    assert styled(hand, "expert") == hand
    novice = styled(hand, "novice")
    assert novice.tremor.amplitude == pytest.approx(2.0 * hand.tremor.amplitude)
    assert novice.reaction_delay == pytest.approx(hand.reaction_delay + 0.3)
    assert novice.anticipation_shortfall == pytest.approx(hand.anticipation_shortfall + 0.3)
    hurried = styled(hand, "hurried")
    assert hurried.cruise_speed == pytest.approx(2.0 * hand.cruise_speed)
    assert hurried.force_rate == pytest.approx(2.0 * hand.force_rate)
    assert hurried.rise_time == pytest.approx(0.5 * hand.rise_time)
    assert hurried.dwell == pytest.approx(0.5 * hand.dwell)
    with pytest.raises(ValueError, match="style: expected one of expert, novice, hurried"):
        styled(hand, "sloppy")
    scenario = load_scenario(PAPER_SCENARIO)
    assert scenario.with_style("novice").hand == novice
    assert scenario.with_style("novice").base_hand == scenario.base_hand


def test_the_novice_overshoots_and_the_hurried_clinician_is_quicker_than_the_expert(path):
    excursion, duration = {}, {}
    for style in ("expert", "novice", "hurried"):
        scenario = one_move(0.20, 0.25, style)
        record = drive(Clinician(scenario, path, run_seed=4), IdealProbe(path, 0.20, 3.0), limit=60.0)
        s = np.array([r[2] for r in record])
        excursion[style] = (s.max() - 0.25) * path.path_length
        duration[style] = record[-1][0]
    assert excursion["expert"] <= one_move(0.2, 0.25).hand.site_tolerance
    assert excursion["novice"] > excursion["expert"] + 0.001  # pushes past the site, then back
    assert duration["hurried"] < 0.75 * duration["expert"]


def test_pushes_are_smooth_with_the_stated_lateral_share_and_tremor(path, paper_run):
    scenario, clinician, record = paper_run
    force = np.array([r[1].force for r in record])
    phase = np.array([r[1].phase for r in record])
    hand = scenario.hand
    # No steps: per answer the force changes by at most the tremor's slope plus the hand's, whose
    # critically damped response to an intent changing by ΔF rises at most ω ΔF / e.
    tremor_slope = hand.tremor.amplitude * 2 * np.pi * hand.tremor.band[1]
    omega = 3.357 / hand.rise_time
    hand_slope = omega * 2 * max(hand.push_force, hand.press_force) / np.e
    step = np.abs(np.diff(force, axis=0)).max()
    assert step <= (tremor_slope * np.sqrt(3) + hand_slope * (1 + hand.lateral_fraction)) * ANSWER
    # Long after a push, while still, the hand is tremor alone: per axis a sinusoid of the stated
    # amplitude at a frequency in the stated band.
    runs = np.split(np.flatnonzero(phase == "still"),
                    np.flatnonzero(np.diff(np.flatnonzero(phase == "still")) > 1) + 1)
    longest = max(runs, key=len)
    window = force[longest[len(longest) // 2:]]
    assert len(window) * ANSWER > 0.4
    assert np.abs(window).max() <= hand.tremor.amplitude * (1 + 1e-3) + 1e-3
    spectrum = np.abs(np.fft.rfft(window - window.mean(axis=0), axis=0))
    frequencies = np.fft.rfftfreq(len(window), ANSWER)
    peak = frequencies[np.argmax(spectrum, axis=0)]
    resolution = 1.0 / (len(window) * ANSWER)
    assert np.all((peak >= hand.tremor.band[0] - resolution) & (peak <= hand.tremor.band[1] + resolution))
    assert np.allclose(peak, clinician.tremor_frequency, atol=resolution + 1e-9)
    # During pushes along the path the lateral part is lateral_fraction of the push (± tremor).
    moving = phase == "moving"
    s = np.array([r[2] for r in record])[moving]
    tangent = np.asarray(path.position_ds(s))
    tangent /= np.linalg.norm(tangent, axis=1)[:, None]
    along = np.abs(np.sum(force[moving] * tangent, axis=1))
    strong = along > 1.0
    lateral = np.linalg.norm(force[moving][strong] - (along[strong] * np.sign(
        np.sum(force[moving][strong] * tangent[strong], axis=1)))[:, None] * tangent[strong], axis=1)
    ratio = lateral / along[strong]
    assert np.median(ratio) == pytest.approx(hand.lateral_fraction, abs=0.05)


def test_the_clinician_acts_only_on_what_it_saw_a_reaction_delay_ago(path):
    scenario = load_scenario(PAPER_SCENARIO)
    delay = scenario.hand.reaction_delay

    def outputs(jump_at: float) -> list[np.ndarray]:
        """The hand over 3 s of a push while the robot's s jumps by 5 cm at jump_at."""
        clinician = Clinician(scenario, path, run_seed=1)
        forces = []
        orientation = np.asarray(path.orientation(scenario.start_s))
        for k in range(3000):
            t = k * DT
            s = scenario.start_s + (0.05 / path.path_length if t >= jump_at else 0.0) + 0.01 * t
            forces.append(clinician.step(Observation(t, s, 3.0, orientation)).force)
        return forces

    jump = 1.0
    with_jump, without = outputs(jump), outputs(10.0)
    differs = [k for k in range(3000) if not np.allclose(with_jump[k], without[k])]
    assert differs, "the jump never mattered"
    assert differs[0] * DT >= jump + delay - DT


def test_scenario_seeds_change_the_hand_but_not_the_plan(path):
    scenario = load_scenario(PAPER_SCENARIO)
    a, b = Clinician(scenario, path, run_seed=0), Clinician(scenario, path, run_seed=1)
    assert not np.allclose(a.tremor_frequency, b.tremor_frequency)
    assert list(a.actions) == list(b.actions)
    again = Clinician(dataclasses.replace(scenario), path, run_seed=0)
    assert np.array_equal(a.tremor_frequency, again.tremor_frequency)


def test_a_scenario_document_reads_back_as_the_same_scenario():
    scenario = load_scenario(PAPER_SCENARIO).with_style("hurried")
    assert parse_scenario(scenario_document(scenario), "again.yaml") == scenario


def test_load_scenario_refuses_a_missing_file_and_bad_yaml(tmp_path: Path):
    with pytest.raises(FileNotFoundError, match="nope.yaml: scenario not found"):
        load_scenario(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("steps: [move: 0.3\n")
    with pytest.raises(ScenarioError, match="bad.yaml: not valid YAML"):
        load_scenario(bad)

