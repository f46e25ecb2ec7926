"""Benchmark: the simulated sensors — one B-mode frame, one RGBD capture, and the controller's
late ticks in --realtime while its sensor thread publishes at its default rates (probe pressed
on the arm, so every US frame is a full simulation; a CAMERA_REQUEST every REQUEST_PERIOD_S on
top of the periodic RGBD).

Runs in a private network namespace (LCM). Writes JSON to --json and prints one docs/results.md
table line per benchmark. The realtime figure is the controller's own count of ticks that missed
their 1 ms deadline over the pressed window, from CONTROLLER_STATUS, and over the whole run from
its exit summary; `--baseline` repeats the run with --no-sensors on the same machine.

    .venv/bin/python bench/bench_sensors.py --json out/bench/sensors.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
from robdvt._core import channels
from robdvt_lcm import camera_request_t, us_frame_t

from robdvt import _core
from robdvt.runtime import phases
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT, ControllerProcess
from robdvt.runtime.lcm_client import ControllerClient
from robdvt.runtime.netns import enter_network
from robdvt.sim.oracle import oracle_path_model

URDF = REPO_ROOT / "models" / "panda" / "panda.urdf"
LCM_URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
PRESS_FORCE = 4.5  # N (≈ 3 mm into the default arm) for the realtime window
REQUEST_PERIOD_S = 5.0  # a planner asking for a fresh RGBD frame now and then


def stats_ms(times_s: list[float]) -> dict:
    ms = np.asarray(times_s) * 1e3
    return {"p50_ms": round(float(np.percentile(ms, 50)), 3),
            "p99_ms": round(float(np.percentile(ms, 99)), 3),
            "mean_ms": round(float(ms.mean()), 3), "max_ms": round(float(ms.max()), 3)}


def bench_ultrasound(phantom: _core.Phantom, frames: int) -> dict:
    simulator = _core.UltrasoundSimulator(phantom)
    poses = [simulator.place_on_oracle_path(s, 3.0) for s in np.linspace(0.05, 0.95, 25)]
    for position, quaternion in poses:
        simulator.simulate(position, quaternion)
    times = []
    for k in range(frames):
        position, quaternion = poses[k % len(poses)]
        start = time.perf_counter()
        simulator.simulate(position, quaternion)
        times.append(time.perf_counter() - start)
    return {"frames": frames, "what": "UltrasoundSimulator.simulate from Python (contact + B-mode + "
            "numpy copies), 256x256, probe at 3 N on the oracle path", **stats_ms(times)}


def bench_rgbd(phantom: _core.Phantom, frames: int) -> dict:
    camera = _core.RgbdCamera(phantom)
    q = _core.camera_survey_configuration(phantom, str(URDF))
    for _ in range(3):
        camera.capture(q)
    times = []
    for _ in range(frames):
        start = time.perf_counter()
        camera.capture(q)
        times.append(time.perf_counter() - start)
    return {"frames": frames, "what": "RgbdCamera.capture from Python (render RGB + depth via "
            "OSMesa, noise, quantisation, numpy copies), 640x480, survey pose", **stats_ms(times)}


def realtime_run(seconds: float, sensors: bool, rgbd_rate: float | None = None) -> dict:
    extra = ("--rgbd-rate", f"{rgbd_rate:g}") if sensors and rgbd_rate is not None else ()
    controller = ControllerProcess(DEFAULT_PHANTOM, duration=seconds + 40.0, sensors=sensors,
                                   extra=extra)
    with controller:
        client = ControllerClient(LCM_URL)
        client.wait_for_controller(timeout=30.0)
        phases.path(client, oracle_path_model(DEFAULT_PHANTOM))
        phases.press(client, 0.5, PRESS_FORCE)
        client.handle(0.5)
        frame_times: list[int] = []  # robot time of each US frame in the window, µs
        client.lcm.subscribe(
            channels.US_FRAME, lambda channel, data: frame_times.append(us_frame_t.decode(data).utime))
        late0, tick0 = client.status.late_ticks, client.status.tick
        request = camera_request_t()
        for k in range(int(seconds / REQUEST_PERIOD_S)):
            request.utime = int(time.time() * 1e6)
            request.request_id = k
            client.lcm.publish(channels.CAMERA_REQUEST, request.encode())
            client.handle(REQUEST_PERIOD_S)
        late1, tick1 = client.status.late_ticks, client.status.tick
        summary = controller.stop()
    window_ticks = tick1 - tick0
    spacing_ms = np.diff(frame_times) * 1e-3
    return {
        "sensors": sensors,
        "rgbd_rate_hz": rgbd_rate if sensors else None,
        "window_s": seconds,
        "window_ticks": window_ticks,
        "window_late_ticks": late1 - late0,
        "window_late_fraction": (late1 - late0) / window_ticks if window_ticks else None,
        "run_ticks": summary["ticks"],
        "run_late_ticks": summary["late_ticks"],
        "run_late_fraction": summary["late_ticks"] / summary["ticks"],
        "tick_compute_us": summary["tick_compute_us"],
        "sensor_thread": summary.get("sensors"),
        "us_frames": len(frame_times),
        "us_spacing_ms": {"median": float(np.median(spacing_ms)), "max": float(spacing_ms.max()),
                          "min": float(spacing_ms.min())} if spacing_ms.size else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="output JSON path")
    parser.add_argument("--us-frames", type=int, default=300)
    parser.add_argument("--rgbd-frames", type=int, default=30)
    parser.add_argument("--realtime-seconds", type=float, default=25.0,
                        help="pressed window of the --realtime run (≥ 20 s)")
    parser.add_argument("--rgbd-rate", type=float,
                        help="periodic CAMERA_RGBD rate of the realtime run, Hz (default: the "
                        "controller's)")
    parser.add_argument("--baseline", action=argparse.BooleanOptionalAction, default=True,
                        help="also run the controller with --no-sensors for comparison")
    args = parser.parse_args()
    enter_network(owns_run=True)
    phantom = _core.Phantom.from_file(str(DEFAULT_PHANTOM))
    result = {
        "benchmark": "sensors",
        "ultrasound": bench_ultrasound(phantom, args.us_frames),
        "rgbd": bench_rgbd(phantom, args.rgbd_frames),
        "realtime": realtime_run(args.realtime_seconds, sensors=True, rgbd_rate=args.rgbd_rate),
        "machine": {"cpu_count": os.cpu_count(), "platform": platform.platform(),
                    "load_average": os.getloadavg()},
    }
    if args.baseline:
        result["realtime_baseline"] = realtime_run(args.realtime_seconds, sensors=False)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n")

    us, rgbd, rt = result["ultrasound"], result["rgbd"], result["realtime"]
    thread = rt["sensor_thread"]
    print(f"| US B-mode frame 256×256 (`bench/bench_sensors.py`) | p50 {us['p50_ms']:.2f} ms, "
          f"p99 {us['p99_ms']:.2f} ms (sensor thread incl. LCM: mean "
          f"{thread['us_compute_ms']['mean']:.2f} ms) | ≤ 5 ms |")
    print(f"| RGBD frame 640×480 through OSMesa (`bench/bench_sensors.py`) | p50 {rgbd['p50_ms']:.1f} ms, "
          f"p99 {rgbd['p99_ms']:.1f} ms | ≤ 100 ms |")
    baseline = result.get("realtime_baseline")
    base_text = (f"; without sensors {100 * baseline['window_late_fraction']:.3f} %"
                 if baseline else "")
    if rt["us_spacing_ms"] is not None:
        spacing = rt["us_spacing_ms"]
        print(f"| US frame spacing in robot time, `--realtime`, sensor thread beside the loop "
              f"(`bench/bench_sensors.py`) | median {spacing['median']:.1f} ms, min "
              f"{spacing['min']:.1f}, max {spacing['max']:.1f} ({rt['us_frames']} frames) | "
              f"33.3 ms |")
    print(f"| late ticks, `--realtime` with sensors publishing, {args.realtime_seconds:g} s pressed "
          f"(`bench/bench_sensors.py`) | {100 * rt['window_late_fraction']:.3f} % "
          f"({rt['window_late_ticks']} of {rt['window_ticks']}){base_text} | < 0.1 % |")


if __name__ == "__main__":
    main()
