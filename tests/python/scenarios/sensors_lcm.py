"""Scenario (run in a private network namespace): the controller's simulated sensors over LCM.

Starts the controller in --realtime with its sensor thread, lands the probe from the air on the
middle of the vein's oracle path at PRESS_FORCE (≈ 2 mm into the skin), and records US_FRAME (rate, contact, pose at acquisition
against ROBOT_STATE of the same utime, force against the trace's true contact force of that tick)
and CAMERA_RGBD (periodic and on CAMERA_REQUEST). Prints one JSON object.
"""

from __future__ import annotations

import itertools
import json
import tempfile
import time
from pathlib import Path

import numpy as np
from robdvt._core import channels
from robdvt_lcm import camera_request_t, rgbd_frame_t, robot_state_t, us_frame_t

from robdvt import _core
from robdvt.geometry import quaternion_to_matrix
from robdvt.runtime import phases
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT, ControllerProcess
from robdvt.runtime.lcm_client import ControllerClient
from robdvt.runtime.trace import load_trace
from robdvt.sim.oracle import oracle_path_model

WINDOW_S = 4.0
AIR_FRAMES = 20  # US frames recorded in the air before landing
PRESS_FORCE = 3.0  # N: 2 mm into the default arm's 1500 N/m
# LCM's default provider with a receive buffer that holds a whole RGBD frame (1.5 MB).
LCM_URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"


class SensorRecorder:
    def __init__(self, client: ControllerClient) -> None:
        self.us: list[tuple[float, us_frame_t]] = []
        self.rgbd: list[rgbd_frame_t] = []
        self.states: dict[int, np.ndarray] = {}
        client.lcm.subscribe(channels.US_FRAME, self._on_us)
        client.lcm.subscribe(channels.CAMERA_RGBD, self._on_rgbd)
        client.lcm.subscribe(channels.ROBOT_STATE, self._on_state)

    def _on_us(self, channel: str, data: bytes) -> None:
        self.us.append((time.monotonic(), us_frame_t.decode(data)))

    def _on_rgbd(self, channel: str, data: bytes) -> None:
        self.rgbd.append(rgbd_frame_t.decode(data))

    def _on_state(self, channel: str, data: bytes) -> None:
        state = robot_state_t.decode(data)
        self.states[state.utime] = np.array([*state.position, *state.orientation, *state.q])


def main() -> None:
    trace_path = Path(tempfile.mkdtemp(prefix="robdvt-sensors-")) / "trace.csv"
    controller = ControllerProcess(duration=60.0, trace=trace_path, extra=("--rgbd-rate", "1"))
    with controller:
        client = ControllerClient(LCM_URL)
        recorder = SensorRecorder(client)
        client.wait_for_controller(timeout=30.0)
        client.wait_for(lambda c: len(recorder.us) >= AIR_FRAMES, timeout=30.0,
                        what=f"{AIR_FRAMES} US frames in the air")
        air_frames = [frame for _, frame in recorder.us]
        phases.path(client, oracle_path_model(DEFAULT_PHANTOM))
        phases.press(client, 0.5, PRESS_FORCE)
        client.handle(1.0)
        recorder.us.clear()
        recorder.rgbd.clear()
        start = time.monotonic()
        request = camera_request_t()
        request.utime = int(time.time() * 1e6)
        request.request_id = 4242
        client.lcm.publish(channels.CAMERA_REQUEST, request.encode())
        state_count = client.state_count
        client.handle(WINDOW_S)
        wall = time.monotonic() - start
        state_rate = (client.state_count - state_count) / wall
        summary = controller.stop()

    frames = [frame for _, frame in recorder.us]
    robot_span = (frames[-1].utime - frames[0].utime) * 1e-6 if len(frames) > 1 else 0.0
    index_span = frames[-1].index - frames[0].index + 1 if frames else 0
    pose_errors = []
    for frame in frames:
        state = recorder.states.get(frame.utime)
        if state is not None:
            pose_errors.append(float(np.linalg.norm(np.array(frame.position) - state[:3])))
    trace = load_trace(trace_path)
    true_force = dict(zip(np.round(trace["t"] * 1e6).astype(np.int64).tolist(), trace["true_f"]))
    force_errors = [abs(frame.force - true_force[frame.utime]) for frame in frames
                    if frame.utime in true_force]
    images = [np.frombuffer(bytes(frame.image), dtype=np.uint8) for frame in frames]
    answered = [frame for frame in recorder.rgbd if frame.request_id == 4242]
    periodic = [frame for frame in recorder.rgbd if frame.request_id == -1]
    kdl = _core.KdlModel(str(REPO_ROOT / "models" / "panda" / "panda.urdf"))
    T_F_C = kdl.flange_to_frame("camera_optical")
    camera_offsets = []
    depth_ranges = []
    for frame in recorder.rgbd:
        state = recorder.states.get(frame.utime)
        depth = np.array(frame.depth, dtype=np.int16).reshape(frame.height, frame.width)
        depth_ranges.append([int(depth[depth > 0].min()), int(depth.max())])
        if state is None:
            continue
        position, quaternion = kdl.flange_pose(state[7:])
        T_B_F = np.eye(4)
        T_B_F[:3, :3] = quaternion_to_matrix(np.asarray(quaternion))
        T_B_F[:3, 3] = position
        camera = (T_B_F @ T_F_C)[:3, 3]
        camera_offsets.append(float(np.linalg.norm(np.array(frame.position) - camera)))
    print(json.dumps({
        "air_frames": len(air_frames),
        "air_in_contact": sum(frame.in_contact for frame in air_frames),
        "air_max_pixel": max((max(frame.image) if frame.image else 0) for frame in air_frames),
        "frames": len(frames),
        "us_rate_hz": len(frames) / wall,
        "us_robot_rate_hz": (len(frames) - 1) / robot_span if robot_span > 0 else 0.0,
        "us_received_fraction": len(frames) / index_span if index_span else 0.0,
        "in_contact": sum(frame.in_contact for frame in frames),
        "mean_force": float(np.mean([frame.force for frame in frames])) if frames else 0.0,
        "force_matches": len(force_errors),
        "max_force_vs_truth_n": max(force_errors) if force_errors else None,
        "mean_pixel": float(np.mean([image.mean() for image in images])) if images else 0.0,
        "indices_increasing": all(b.index > a.index for a, b in itertools.pairwise(frames)),
        "image_shape_ok": all(f.image_size == f.width * f.height == 256 * 256 for f in frames),
        "geometry": [frames[0].footprint, frames[0].depth] if frames else None,
        "pose_matches": len(pose_errors),
        "max_pose_error_m": max(pose_errors) if pose_errors else None,
        "rgbd_answered": len(answered),
        "rgbd_periodic": len(periodic),
        "rgbd_depth_ranges_mm": depth_ranges,
        "camera_calibration_offsets_m": camera_offsets,
        "state_rate_hz": state_rate,
        "summary": summary,
    }))


if __name__ == "__main__":
    main()
