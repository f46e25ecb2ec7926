"""Benchmark: offscreen MuJoCo render (OSMesa) of a 640x480 RGB + metric depth frame.

Times MjcfRenderer.render (scene update, render, read-back, row flip, depth conversion and the
copy into numpy) after a warm-up, for an exam-like scene seen by a wrist-style camera, or for any
MJCF file given with --mjcf/--camera. Writes JSON to --json and prints one docs/results.md table line.

    .venv/bin/python bench/bench_render.py --json out/bench/render.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from robdvt import _core

# Table, a tapered arm lying on it with two stickers, a capsule robot link reaching over it, a
# wrist-style camera 0.43 m above the arm; one shadow-casting light (MuJoCo's default
# 4096^2 shadow map unless --shadowsize is given).
EXAM_SCENE = """
<mujoco model="render_bench">
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality {quality}/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.8 0.8 0.8" rgb2="0.6 0.6 0.6"
             width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light pos="0.3 -0.3 1.6" dir="0 0.2 -1" directional="false" castshadow="true"/>
    <light pos="0 0 3" dir="0 0 -1" directional="true" castshadow="false" diffuse="0.3 0.3 0.3"/>
    <geom type="plane" size="2 2 0.01" material="floor"/>
    <geom name="table" type="box" pos="0.5 0 0.35" size="0.3 0.4 0.35" rgba="0.45 0.5 0.6 1"/>
    <geom name="arm_proximal" type="ellipsoid" pos="0.5 -0.1 0.735" size="0.045 0.12 0.038"
          rgba="0.9 0.75 0.65 1"/>
    <geom name="arm_distal" type="ellipsoid" pos="0.5 0.1 0.732" size="0.038 0.12 0.032"
          rgba="0.9 0.75 0.65 1"/>
    <geom name="sticker_start" type="cylinder" pos="0.5 -0.15 0.775" size="0.008 0.001"
          rgba="1 0 0 1"/>
    <geom name="sticker_end" type="cylinder" pos="0.5 0.15 0.766" size="0.008 0.001"
          rgba="0 1 0 1"/>
    <geom name="robot_base" type="capsule" fromto="0 0 0.7 0 0 1.0" size="0.07"
          rgba="0.93 0.93 0.92 1"/>
    <geom name="robot_link" type="capsule" fromto="0 0 1.0 0.4 0 1.2" size="0.055"
          rgba="0.93 0.93 0.92 1"/>
    <camera name="wrist" pos="0.5 0 1.2" fovy="42.6"/>
  </worldbody>
</mujoco>
"""


def time_renders(renderer: _core.MjcfRenderer, camera: str, warmup: int, frames: int) -> list:
    for _ in range(warmup):
        renderer.render(camera=camera)
    times = []
    for _ in range(frames):
        start = time.perf_counter()
        renderer.render(camera=camera)
        times.append(time.perf_counter() - start)
    return times


def summary(times_s: list) -> dict:
    ms = np.asarray(times_s) * 1e3
    return {
        "p50_ms": round(float(np.percentile(ms, 50)), 3),
        "p99_ms": round(float(np.percentile(ms, 99)), 3),
        "mean_ms": round(float(ms.mean()), 3),
        "max_ms": round(float(ms.max()), 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="output JSON path")
    parser.add_argument("--mjcf", type=Path, help="MJCF file to render instead of the exam scene")
    parser.add_argument("--camera", default="wrist", help="MJCF camera name")
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument(
        "--shadowsize", type=int, help="exam scene shadow map size (default MuJoCo's 4096)"
    )
    args = parser.parse_args()

    if args.mjcf is not None:
        xml = args.mjcf.read_text()
        scene = str(args.mjcf)
    else:
        quality = f'shadowsize="{args.shadowsize}"' if args.shadowsize is not None else ""
        xml = EXAM_SCENE.format(quality=quality)
        scene = "exam-like table/arm/robot scene" + (
            f", shadowsize {args.shadowsize}" if args.shadowsize is not None else ""
        )

    renderer = _core.MjcfRenderer(xml, args.width, args.height)
    result = {
        "benchmark": "render_rgbd",
        "what": "MjcfRenderer.render: RGB + metric depth, pixel-centre sampling, OSMesa",
        "scene": scene,
        "camera": args.camera,
        "width": args.width,
        "height": args.height,
        "frames": args.frames,
        "warmup": args.warmup,
        **summary(time_renders(renderer, args.camera, args.warmup, args.frames)),
        "machine": {
            "cpu_count": os.cpu_count(),
            "platform": platform.platform(),
            "llvmpipe_threads": os.environ.get("LP_NUM_THREADS", "default"),
        },
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n")
    print(
        f"| offscreen render {args.width}x{args.height} RGB+depth (OSMesa, {scene}) "
        f"| p50 {result['p50_ms']:.1f} ms | p99 {result['p99_ms']:.1f} ms |"
    )


if __name__ == "__main__":
    main()
