"""Offscreen MuJoCo rendering through robdvt._core (OSMesa): metric depth, intrinsics, errors."""

from __future__ import annotations

import ctypes.util
import math
import subprocess
import sys

import numpy as np
import pytest

from robdvt import _core

# Plane z = 0; box top face x in [0.01, 0.09], y in [0.01, 0.07] at z = 0.10; camera "down" at
# 0.5 m looking straight down; "oblique" looks forward and down at 45 degrees.
SCENE = """
<mujoco model="render_test">
  <visual><global fovy="50"/></visual>
  <worldbody>
    <light pos="0 0 2" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="1 1 0.01" rgba="0.3 0.3 0.8 1"/>
    <geom name="box" type="box" pos="0.05 0.04 0.05" size="0.04 0.03 0.05" rgba="1 0 0 1"/>
    <camera name="down" pos="0 0 0.5" fovy="45"/>
    <camera name="oblique" pos="0 -0.4 0.45" xyaxes="1 0 0 0 0.7071068 0.7071068" fovy="60"/>
  </worldbody>
</mujoco>
"""

# A green cube on a slide joint along world x, seen by the same downward camera.
SLIDER = """
<mujoco model="slider">
  <worldbody>
    <light pos="0 0 2" dir="0 0 -1" directional="true"/>
    <geom type="plane" size="1 1 0.01" rgba="0.3 0.3 0.8 1"/>
    <camera name="down" pos="0 0 0.5"/>
    <body name="cart" pos="0 0 0.05">
      <joint name="x" type="slide" axis="1 0 0"/>
      <geom type="box" size="0.02 0.02 0.02" rgba="0 1 0 1"/>
    </body>
  </worldbody>
</mujoco>
"""

HEIGHT = 0.5
BOX_TOP = 0.1


def dominated_by(pixel: np.ndarray, channel: int) -> bool:
    """The colour is clearly that primary (allowing for a white specular highlight)."""
    values = [int(v) for v in pixel]
    others = max(v for i, v in enumerate(values) if i != channel)
    return values[channel] > 100 and values[channel] > 1.5 * others


def is_red(pixel: np.ndarray) -> bool:
    return dominated_by(pixel, 0)


def project_down(k: dict, x: float, y: float, z_world: float) -> tuple[float, float]:
    """(row, col) of a world point seen by camera "down" (optical x = world x, y = -world y)."""
    z = HEIGHT - z_world
    return k["cy"] - k["fy"] * y / z, k["cx"] + k["fx"] * x / z


@pytest.fixture(scope="module")
def down() -> tuple[np.ndarray, np.ndarray]:
    return _core.render_mjcf(SCENE, "down")


def test_images_have_the_requested_shape_and_types(down):
    rgb, depth = down
    assert rgb.shape == (480, 640, 3) and rgb.dtype == np.uint8
    assert depth.shape == (480, 640) and depth.dtype == np.float32
    assert rgb.max() > 100, "image is black"


def test_centre_depth_is_the_camera_height_within_a_millimetre(down):
    _, depth = down
    assert abs(depth[240, 320] - HEIGHT) < 1e-3
    # Depth is along the optical axis, so the floor reads 0.5 m into the corners too.
    assert abs(depth[5, 5] - HEIGHT) < 1e-3
    assert abs(depth[474, 634] - HEIGHT) < 1e-3


def test_box_appears_where_the_intrinsics_project_it(down):
    rgb, depth = down
    k = _core.MjcfRenderer(SCENE).intrinsics("down")
    assert k["fy"] == pytest.approx(240.0 / math.tan(math.radians(22.5)))
    assert (k["cx"], k["cy"]) == (319.5, 239.5)
    row, col = (round(v) for v in project_down(k, 0.05, 0.04, BOX_TOP))
    assert is_red(rgb[row, col])
    assert abs(depth[row, col] - (HEIGHT - BOX_TOP)) < 1e-3
    # Right edge of the top face (x = 0.09) along that row, within one pixel.
    red_cols = [c for c in range(col, 640) if is_red(rgb[row, c])]
    assert abs(max(red_cols) - project_down(k, 0.09, 0.04, BOX_TOP)[1]) <= 1.0
    # Far edge (y = 0.07, towards the image top) along that column.
    red_rows = [r for r in range(row + 1) if is_red(rgb[r, col])]
    assert abs(min(red_rows) - project_down(k, 0.05, 0.07, BOX_TOP)[0]) <= 1.0
    assert not is_red(rgb[min(red_rows) - 3, col])


def test_oblique_floor_depth_follows_the_plane():
    # Camera at height 0.45 pitched 45 degrees down: per unit of optical depth, the ray through
    # row v descends cos45 * (1 + (v - cy) / fy), so it meets the floor at that optical depth.
    renderer = _core.MjcfRenderer(SCENE)
    _, depth = renderer.render(camera="oblique")
    k = renderer.intrinsics("oblique")
    c45 = math.sqrt(0.5)
    for row in (300, 400, 470):
        t = (row - k["cy"]) / k["fy"]
        expected = 0.45 / (c45 * (1.0 + t))
        assert abs(depth[row, 100] - expected) < 1e-3, row


def test_rendering_twice_is_identical():
    renderer = _core.MjcfRenderer(SCENE)
    rgb_a, depth_a = renderer.render(camera="oblique")
    rgb_b, depth_b = renderer.render(camera="oblique")
    np.testing.assert_array_equal(rgb_a, rgb_b)
    np.testing.assert_array_equal(depth_a, depth_b)


def test_antialiasing_blends_edges_and_keeps_flat_depth(down):
    rgb, _ = down
    smooth, depth = _core.render_mjcf(SCENE, "down", antialias=True)
    assert abs(depth[240, 320] - HEIGHT) < 1e-3
    # Pixel-centre sampling gives each edge pixel one of few colours; 4x multisampling blends.
    edge = slice(140, 230), slice(440, 460)
    assert len(np.unique(smooth[edge].reshape(-1, 3), axis=0)) > len(
        np.unique(rgb[edge].reshape(-1, 3), axis=0)
    )


def test_qpos_moves_the_body_before_rendering():
    k = _core.MjcfRenderer(SLIDER).intrinsics("down")
    for x in (0.0, 0.1):
        rgb, depth = _core.render_mjcf(SLIDER, "down", qpos=np.array([x]))
        row, col = (round(v) for v in project_down(k, x, 0.0, 0.07))
        assert dominated_by(rgb[row, col], 1), (x, rgb[row, col])
        assert abs(depth[row, col] - (HEIGHT - 0.07)) < 1e-3


def test_free_camera_centres_its_target_and_returns_no_depth_in_the_sky():
    _, depth = _core.render_mjcf(
        SCENE, None, lookat=[-0.2, -0.1, 0.0], distance=0.6, azimuth=90.0, elevation=-60.0
    )
    assert abs(depth[239:241, 319:321].mean() - 0.6) < 1e-3
    _, depth = _core.render_mjcf(
        SCENE, None, lookat=[-0.2, -0.1, 0.3], distance=0.6, azimuth=90.0, elevation=10.0
    )
    assert depth[0, 320] == 0.0
    assert depth[479, 320] > 0.1


def test_smaller_images_and_the_size_limit():
    rgb, depth = _core.render_mjcf(SCENE, "down", width=320, height=240)
    assert rgb.shape == (240, 320, 3)
    assert abs(depth[120, 160] - HEIGHT) < 1e-3
    with pytest.raises(ValueError, match=r"641x480.*640x480"):
        _core.render_mjcf(SCENE, "down", width=641, height=480)
    wide = SCENE.replace(
        '<global fovy="50"/>', '<global fovy="50" offwidth="800" offheight="600"/>'
    )
    rgb, _ = _core.render_mjcf(wide, "down", width=800, height=600)
    assert rgb.shape == (600, 800, 3)


def test_clear_errors():
    with pytest.raises(ValueError, match="no camera named 'wrist'"):
        _core.render_mjcf(SCENE, "wrist")
    with pytest.raises(ValueError, match="free camera"):
        _core.render_mjcf(SCENE, "down", distance=1.0)
    with pytest.raises(ValueError, match="MJCF did not load"):
        _core.render_mjcf("<mujoco><worldbody><geom type='nonsense'/></worldbody></mujoco>")
    with pytest.raises(ValueError, match="nq = 1"):
        _core.render_mjcf(SLIDER, "down", qpos=[0.0, 1.0])


def test_image_round_trips_through_a_png(tmp_path, down):
    import matplotlib.pyplot as plt
    rgb, _ = down
    path = tmp_path / "down.png"
    plt.imsave(path, rgb)
    back = (plt.imread(path)[..., :3] * 255.0 + 0.5).astype(np.uint8)
    np.testing.assert_array_equal(back, rgb)


def test_renders_when_libgl_was_loaded_first(tmp_path):
    assert ctypes.util.find_library("GL") is not None, "libGL missing (Makefile APT_PACKAGES: libgl-dev)"
    # An earlier module that loads libGL (e.g. an OpenCV with highgui) must not make MuJoCo bind
    # GLX entry points; a MuJoCo error here would exit the interpreter, hence the subprocess.
    code = (
        "import ctypes; ctypes.CDLL('libGL.so.1')\n"
        "from robdvt import _core\n"
        f"rgb, depth = _core.render_mjcf({SCENE!r}, 'down')\n"
        "print(float(depth[240, 320]), int(rgb.max()))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        check=False,
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    centre, brightest = result.stdout.split()
    assert abs(float(centre) - HEIGHT) < 1e-3 and int(brightest) > 100
