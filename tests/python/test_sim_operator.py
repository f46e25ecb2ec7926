"""The simulated clinician (robdvt.sim.operator): scenario validation, the hand's minimum-jerk
pushes, tremor, lateral share and reaction delay on known answers, and the closed loop against the
controller's own virtual fixture laws (_core.VirtualFixture) with a probe that follows them."""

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
    minimum_jerk,
    parse_scenario,
)
from robdvt.sim.oracle import oracle_path_model

PAPER_SCENARIO = REPO_ROOT / "scenarios" / "paper-phri.yaml"
DT = 0.001


@pytest.fixture(scope="module")
def path() -> _core.PathModel:
    return oracle_path_model(DEFAULT_PHANTOM)


def scenario_document(**changes) -> dict:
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
    ({"hand": {"push_force": 1.05}}, "field 'hand.push_force': pushes must exceed the path dead zone"),
    ({"hand": {"press_force": 1.2}}, "field 'hand.press_force': must exceed the force dead zone"),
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
        parse_scenario(scenario_document(**changes), str(PAPER_SCENARIO))


def test_minimum_jerk_goes_from_zero_to_one_with_zero_velocity_at_both_ends():
    assert minimum_jerk(-1.0) == 0.0 and minimum_jerk(0.0) == 0.0
    assert minimum_jerk(0.5) == pytest.approx(0.5)
    assert minimum_jerk(1.0) == 1.0 and minimum_jerk(2.0) == 1.0
    h = 1e-4  # one-sided slopes there are 30 h² (3e-7): zero velocity at the ends
    assert (minimum_jerk(h) - minimum_jerk(0.0)) / h == pytest.approx(0.0, abs=1e-6)
    assert (minimum_jerk(1.0) - minimum_jerk(1.0 - h)) / h == pytest.approx(0.0, abs=1e-6)
    assert (minimum_jerk(0.5 + h) - minimum_jerk(0.5 - h)) / (2 * h) == pytest.approx(1.875)


class IdealProbe:
    """The controller's virtual fixture laws with a probe that is exactly where they say and
    presses exactly f_d: what the clinician would see of a perfect controller."""

    def __init__(self, path: _core.PathModel, s: float, f_d: float) -> None:
        self.path = path
        self.fixture = _core.VirtualFixture(_core.virtual_fixture_params())
        self.fixture.reset(s, f_d, np.zeros(3))
        self.t = 0.0

    def observation(self) -> Observation:
        return Observation(self.t, self.fixture.s, self.fixture.desired_force,
                           np.asarray(self.path.orientation(self.fixture.s)))

    def step(self, force: np.ndarray, pedal: bool) -> None:
        s = self.fixture.s
        tangent = np.asarray(self.path.position_ds(s))
        orientation = np.asarray(self.path.orientation(s))
        w, x, y, z = orientation
        axis = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
        self.fixture.update(force, tangent / np.linalg.norm(tangent), axis, pedal,
                            self.path.path_length, 1.0, DT)
        self.t += DT


def drive(clinician: Clinician, probe: IdealProbe, limit: float = 300.0) -> list:
    """Runs the clinician against the probe every tick until done; returns (t, hand, s, f_d)."""
    record = []
    while not clinician.done and probe.t < limit:
        hand = clinician.step(probe.observation())
        record.append((probe.t, hand, probe.fixture.s, probe.fixture.desired_force))
        probe.step(hand.force, hand.pedal)
    assert clinician.done, "the clinician did not finish the scenario"
    return record


def test_on_the_fixtures_own_laws_the_clinician_reaches_every_site_and_force(path):
    scenario = load_scenario(PAPER_SCENARIO)
    probe = IdealProbe(path, scenario.start_s, scenario.start_force)
    record = drive(Clinician(scenario, path, run_seed=0), probe)
    t = np.array([r[0] for r in record])
    s = np.array([r[2] for r in record])
    f_d = np.array([r[3] for r in record])
    pedal = np.array([r[1].pedal for r in record])
    tolerance = scenario.hand.site_tolerance / path.path_length
    # Every site is reached (within the clinician's tolerance plus one correction's overshoot).
    for step in scenario.steps:
        site = step.to if isinstance(step, Move) else step.at
        assert np.min(np.abs(s - site)) < 2 * tolerance, f"site {site:g} never reached"
    # Each compression reaches its peak and comes back to rest, twice per site, pedal held.
    sites = [step for step in scenario.steps if isinstance(step, Compress)]
    pressed = np.flatnonzero(np.diff(pedal.astype(int)) == 1) + 1
    released = np.flatnonzero(np.diff(pedal.astype(int)) == -1) + 1
    assert len(pressed) == len(released) == len(sites)
    for site, start, end in zip(sites, pressed, released, strict=True):
        assert abs(s[start] - site.at) < 2 * tolerance
        assert np.ptp(s[start:end]) < 1e-3  # s stays put while the pedal is held
        peaks = f_d[start:end]
        above = peaks > 0.5 * (site.peak + site.rest)
        rising_edges = np.count_nonzero(np.diff(above.astype(int)) == 1)
        assert rising_edges == site.cycles
        assert peaks.max() == pytest.approx(site.peak, abs=2 * scenario.hand.force_tolerance)
        assert f_d[end - 1] == pytest.approx(site.rest, abs=2 * scenario.hand.force_tolerance)
    assert t[-1] < 200.0


class LaggingProbe(IdealProbe):
    """An IdealProbe whose fixture feels the hand `lag` s late (on the real robot: the estimate's
    filter and the arm's response), so f_d keeps moving after the clinician lets go."""

    def __init__(self, path: _core.PathModel, s: float, f_d: float, lag: float) -> None:
        super().__init__(path, s, f_d)
        self.felt = deque([np.zeros(3)] * round(lag / DT))

    def step(self, force: np.ndarray, pedal: bool) -> None:
        self.felt.append(force)
        super().step(self.felt.popleft(), pedal)


def test_the_clinician_corrects_a_force_that_coasted_past_its_target(path):
    # Felt 0.2 s late, a press coasts to 6.6 N and a lift to 2.4 N, past the clinician's 0.3 N
    # tolerance of the 6 N peak and the 3 N rest: it must lift (or press) back within it.
    document = {"name": "lagging", "seed": 2, "start": {"s": 0.3, "force": 3.0},
                "steps": [{"compress": {"at": 0.3, "peak": 6.0, "rest": 3.0, "cycles": 1}}]}
    scenario = parse_scenario(document, "lagging.yaml")
    probe = LaggingProbe(path, scenario.start_s, scenario.start_force, lag=0.2)
    record = drive(Clinician(scenario, path, run_seed=0), probe)
    f_d = np.array([r[3] for r in record])
    phase = np.array([r[1].phase for r in record])
    tolerance = scenario.hand.force_tolerance
    # f_d where the press ends (the first release tick) and at the end of the scenario.
    held_peak = f_d[np.flatnonzero(phase == "release")[0]]
    assert held_peak == pytest.approx(6.0, abs=tolerance)
    assert f_d[-1] == pytest.approx(3.0, abs=tolerance)


class StickyProbe(IdealProbe):
    """An IdealProbe whose fixture feels a push along the path `loss` N weaker (an estimate bias
    against it): a correction push softer than the dead zone plus the loss moves nothing."""

    def __init__(self, path: _core.PathModel, s: float, f_d: float, loss: float) -> None:
        super().__init__(path, s, f_d)
        self.loss = loss

    def step(self, force: np.ndarray, pedal: bool) -> None:
        tangent = np.asarray(self.path.position_ds(self.fixture.s))
        tangent /= np.linalg.norm(tangent)
        along = float(force @ tangent)
        felt = math.copysign(max(abs(along) - self.loss, 0.0), along)
        super().step(force + (felt - along) * tangent, pedal)


def test_a_push_that_moves_nothing_is_let_go_and_repeated_at_full_force(path):
    # With 0.7 N lost, the 1.2 N correction pushes (0.6 of the 2 N push) are felt as 0.5 N,
    # inside the 1 N dead zone: without the stall rule the clinician held one for ever.
    scenario = load_scenario(PAPER_SCENARIO)
    probe = StickyProbe(path, scenario.start_s, scenario.start_force, loss=0.7)
    clinician = Clinician(scenario, path, run_seed=1)
    record = drive(clinician, probe, limit=200.0)
    s = np.array([r[2] for r in record])
    tolerance = scenario.hand.site_tolerance / path.path_length
    for step in scenario.steps:
        site = step.to if isinstance(step, Move) else step.at
        assert np.min(np.abs(s - site)) < 2 * tolerance, f"site {site:g} never reached"


def test_pushes_are_smooth_with_the_stated_lateral_share_and_tremor(path):
    scenario = load_scenario(PAPER_SCENARIO)
    probe = IdealProbe(path, scenario.start_s, scenario.start_force)
    clinician = Clinician(scenario, path, run_seed=3)
    record = drive(clinician, probe)
    force = np.array([r[1].force for r in record])
    phase = np.array([r[1].phase for r in record])
    # No steps: the largest change per tick is the tremor's plus a minimum-jerk ramp's
    # (peak 1.875 · F / rise_time).
    hand = scenario.hand
    tremor_slope = hand.tremor.amplitude * 2 * np.pi * hand.tremor.band[1]
    ramp_slope = 1.875 * max(hand.push_force, hand.press_force) * (1 + hand.push_spread) / hand.rise_time
    assert np.abs(np.diff(force, axis=0)).max() <= (tremor_slope * np.sqrt(3) + ramp_slope * 1.2) * DT
    # While still, the hand is tremor alone: per axis a sinusoid of the stated amplitude at a
    # frequency in the stated band.
    still = force[phase == "still"]
    assert np.abs(still).max() <= hand.tremor.amplitude * (1 + 1e-9)
    longest = max(np.split(np.flatnonzero(phase == "still"),
                           np.flatnonzero(np.diff(np.flatnonzero(phase == "still")) > 1) + 1), key=len)
    window = force[longest]
    spectrum = np.abs(np.fft.rfft(window - window.mean(axis=0), axis=0))
    frequencies = np.fft.rfftfreq(len(window), DT)
    peak = frequencies[np.argmax(spectrum, axis=0)]
    assert np.all((peak >= hand.tremor.band[0] - 1.0) & (peak <= hand.tremor.band[1] + 1.0))
    assert np.allclose(peak, clinician.tremor_frequency, atol=1.0 / (len(window) * DT) + 1e-9)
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


def test_load_scenario_refuses_a_missing_file_and_bad_yaml(tmp_path: Path):
    with pytest.raises(FileNotFoundError, match="nope.yaml: scenario not found"):
        load_scenario(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("steps: [move: 0.3\n")
    with pytest.raises(ScenarioError, match="bad.yaml: not valid YAML"):
        load_scenario(bad)
