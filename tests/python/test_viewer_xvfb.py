"""build/robdvt_viewer, the window a person can push, under Xvfb against a real-time controller in
INTERACT (private network): its screenshot shows the scene with the controller's figures, the
live B-mode image and the vein outline; a scripted mouse drag on the handle moves s along the
path; the space bar is the pedal; a drag down the window with the pedal held presses into the
skin, raising f_d without reaching the force ceiling."""

import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import scenario_result
from robdvt.runtime.controller_process import controller_binary

# Real processes paced by the wall clock (the markers: conftest.py).
pytestmark = [pytest.mark.process, pytest.mark.realtime]

WIDTH, HEIGHT = 800, 600  # the scenario's window


@pytest.fixture(scope="module")
def result():
    missing = [name for name, present in (
        ("build/robdvt_viewer (built when libglfw3-dev is installed)",
         (controller_binary().parent / "robdvt_viewer").is_file()),
        ("Xvfb", shutil.which("Xvfb") is not None),
        ("xdotool", shutil.which("xdotool") is not None)) if not present]
    assert not missing, f"the viewer test needs {', '.join(missing)} (Makefile APT_PACKAGES)"
    return scenario_result("viewer_xvfb", timeout=600.0)


def read_ppm(path: str) -> np.ndarray:
    data = Path(path).read_bytes()
    magic, size, depth, pixels = data.split(b"\n", 3)
    assert magic == b"P6" and depth == b"255"
    width, height = map(int, size.split())
    return np.frombuffer(pixels, np.uint8).reshape(height, width, 3)


def test_the_viewer_ran_decoded_everything_and_wrote_its_screenshot(result):
    assert result["viewer_returncode"] == 0, result["viewer_stderr"]
    viewer = result["viewer"]
    assert viewer["screenshot"] and viewer["dropped"] == 0 and viewer["received"] > 1000
    assert result["controller"]["dropped_operator_wrenches"] == 0
    assert result["controller"]["dropped_pedal_messages"] == 0
    assert result["controller"]["operator_wrenches"] == viewer["wrenches"] > 100


def test_the_screenshot_shows_the_scene_the_figures_the_b_mode_image_and_the_vein(result):
    image = read_ppm(result["screenshot"]).astype(int)
    assert image.shape == (HEIGHT, WIDTH, 3)
    grey = image.mean(axis=2)
    # The scene: lit geometry over most of the window, not a blank clear colour.
    assert grey.std() > 20 and (grey > 60).mean() > 0.2
    # The figures (top left): white text on MuJoCo's dark overlay box.
    text = grey[:200, :200]
    assert (text > 200).mean() > 0.02 and (text < 60).mean() > 0.3
    # The B-mode image (bottom right, 256 × 256 from its lower-right corner, 10 px in): speckle.
    bmode = image[HEIGHT - 10 - 256:HEIGHT - 10, WIDTH - 10 - 256:WIDTH - 10]
    assert bmode.mean(axis=2).std() > 30
    # The vein outline drawn over it in green.
    green = (bmode[..., 1] > 200) & (bmode[..., 0] < 80) & (bmode[..., 2] < 80)
    assert green.sum() > 50


def test_a_scripted_drag_on_the_handle_moves_s_along_the_path(result):
    moved = result["after_drag"]["s"] - result["before"]["s"]
    assert abs(moved) > 0.02  # several mm along the path (the path is ~0.3 m)
    assert result["interaction_force_max_n"] > 2.0  # the controller felt the hand
    assert result["after_drag"]["f_d"] == pytest.approx(result["before"]["f_d"])  # pedal up


def test_the_space_bar_is_the_pedal(result):
    assert result["pedal_seen"] and result["pedal_released_at_end"]
    assert result["after_pedal"]["s"] == result["after_drag"]["s"]  # held: s does not move


def test_a_press_into_the_skin_with_the_pedal_held_raises_f_d_below_the_ceiling(result):
    press = result["press"]
    # Pedal held, the drag presses along the probe axis: the controller felt it and f_d rose
    # (at up to 5 N/s for 3 s, within [f_min, f_max] = [2, 12] N from 3 N).
    assert press["hand_along_axis_max_n"] > 2.0
    assert result["after_press"]["f_d"] > result["after_pedal"]["f_d"] + 3.0
    # The tissue force never reached the ceiling (the watch would have raised on a retract).
    assert press["contact_force_max_n"] < result["max_contact_force"]
    # The pedal held, s stayed where the press began.
    assert press["s_range"][1] - press["s_range"][0] < 1e-6
