"""Planning's sweeps without a robot (robdvt.planning.recorded_sweep, fine_sweeps): the vein
centre each VESSEL_OBS gives (its lumen's, or a closed vein's coapted walls'), and when seg
serve has answered every frame of a sweep."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from robdvt_lcm import us_frame_t, vein_obs_t, vessel_obs_t

from robdvt.planning.fine_sweeps import sweep_observations, vein_centroid
from robdvt.planning.recorded_sweep import SweepRecorder
from test_plan_fine import straight_path


def observation(index: int, state: str, across: float = 0.0) -> vessel_obs_t:
    """seg serve's message for frame `index` whose target vein is `state` ("open", "closed",
    "absent"), 12 mm below the straight path at y = index mm, `across` m to its left (−x)."""
    message = vessel_obs_t()
    message.frame_index = index
    centre_b = [0.5 - across, -0.1 + 1e-3 * index, 0.038]
    centre_px = [80.0, 128.0 + across / (0.0375 / 256)]
    if state != "absent":
        vein = vein_obs_t()
        vein.centroid_px, vein.centroid_b, vein.state = centre_px, centre_b, state
        message.veins, message.vein_count, message.target_vein = [vein], 1, 0
    if state == "open":
        message.found, message.centroid_px, message.centroid_b = True, centre_px, centre_b
    message.lumen_state = state
    return message


def test_a_closed_target_vein_gives_its_walls_centre_and_an_absent_one_none():
    assert vein_centroid(observation(3, "open", 0.002)) == ([80.0, 128.0 + 0.002 / (0.0375 / 256)],
                                                          [0.498, -0.097, 0.038])
    walls = vein_centroid(observation(4, "closed", -0.001))
    np.testing.assert_allclose(walls[1], [0.501, -0.096, 0.038])
    assert vein_centroid(observation(5, "absent")) is None


def test_a_sweep_over_a_vein_closed_under_the_probe_keeps_its_centre_line():
    """A soft vein open in the first frames and closed under the planning force in the others
    (the 2 N contact floor): every frame still places it, at its true offset across the path."""
    states = ["open"] * 20 + ["closed"] * 150 + ["absent"] * 10
    record = SimpleNamespace(observations=[observation(k, state, 0.003)
                                           for k, state in enumerate(states)])
    observed = sweep_observations(record, straight_path())
    assert len(observed) == 170
    np.testing.assert_allclose(observed.across, 0.003, atol=1e-6)
    np.testing.assert_allclose(np.diff(observed.along), 1e-3, atol=1e-6)


class Subscriber:
    def __init__(self) -> None:
        self.handlers = {}

    def subscribe(self, channel, handler):
        self.handlers[channel] = handler


def test_a_sweep_is_answered_once_a_frame_after_its_end_has_its_observation():
    lcm = Subscriber()
    recorder = SweepRecorder(SimpleNamespace(lcm=lcm))
    on_frame, on_observation = lcm.handlers.values()
    for index in range(10):
        frame = us_frame_t()
        frame.index, frame.utime = index, 1000 * index
        frame.width, frame.height, frame.footprint, frame.depth = 256, 256, 0.0375, 0.055
        frame.image = b""
        on_frame("US_FRAME", frame.encode())
    for index in range(6):
        on_observation("VESSEL_OBS", observation(index, "open").encode())
    assert not recorder.answered_after(5000)   # the sweep ended at frame 5: its answer is in, ...
    on_observation("VESSEL_OBS", observation(6, "open").encode())
    assert recorder.answered_after(5000)       # ... but only a later one shows none is pending
