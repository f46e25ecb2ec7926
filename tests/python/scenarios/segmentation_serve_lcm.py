"""Scenario (run in a private network namespace): `robdvt seg serve` on the controller's US_FRAME.

Starts the controller in --realtime with its sensor thread and `robdvt seg serve` (the shipped
model) as a separate process, lands the probe on the middle of the vein's oracle path (shifted
across it for the off-centre holds) at each of HOLDS (lateral offset along y_P, contact force),
and records US_FRAME and VESSEL_OBS.
Afterwards every observation is checked against the ground truth of its own frame (found,
centroid, and whether its lumen state says a lumen is there): the
simulator's vein mask for the pose the frame carries (same phantom, same default appearance as
the controller's sensor thread). Prints one JSON object.
"""

from __future__ import annotations

import itertools
import json
import subprocess
import sys

import numpy as np
from robdvt._core import channels
from robdvt_lcm import us_frame_t, vessel_obs_t

from robdvt import _core
from robdvt.runtime import phases
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT, ControllerProcess
from robdvt.runtime.lcm_client import ControllerClient
from robdvt.sim.oracle import oracle_path_model

LCM_URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
HOLDS = ((0.0, 2.0), (0.004, 3.0), (-0.004, 2.25), (0.0, 5.0))  # (lateral m, force N)
HOLD_S = 3.0
S_MIDDLE = 0.5


def main() -> None:
    frames: dict[int, us_frame_t] = {}
    observations: list[vessel_obs_t] = []
    with ControllerProcess(duration=120.0) as controller:
        client = ControllerClient(LCM_URL)
        client.lcm.subscribe(channels.US_FRAME, lambda c, d: _keep(frames, us_frame_t.decode(d)))
        client.lcm.subscribe(channels.VESSEL_OBS, lambda c, d: observations.append(vessel_obs_t.decode(d)))
        server = subprocess.Popen(
            [sys.executable, "-m", "robdvt.cli", "seg", "serve", "--lcm-url", LCM_URL, "--quiet"],
            cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            client.wait_for_controller(timeout=30.0)
            holds = []
            for index, (lateral, force) in enumerate(HOLDS, start=1):
                if index > 1:
                    phases.retract(client)  # a new path model is taken once off the skin
                model = oracle_path_model(DEFAULT_PHANTOM, lateral=lateral, model_id=index)
                phases.path(client, model)
                phases.press(client, S_MIDDLE, force)
                start = len(observations)
                client.handle(HOLD_S)
                holds.append((lateral, force, start, len(observations)))
            phases.retract(client)
        finally:
            server.send_signal(2)
            stdout, stderr = server.communicate(timeout=30.0)
        controller_summary = controller.stop()
    lines = [line for line in stdout.splitlines() if line.startswith("{")]
    if server.returncode != 0 or not lines:
        raise RuntimeError(f"seg serve failed ({server.returncode}): {stderr}")
    serve_summary = json.loads(lines[-1])["seg_serve"]

    simulator = _core.UltrasoundSimulator(_core.Phantom.from_file(str(DEFAULT_PHANTOM)))
    per_hold = []
    for lateral, force, start, end in holds:
        errors, present, found_present, found_absent, absent, unmatched = [], 0, 0, 0, 0, 0
        state_mismatch = 0
        for obs in observations[start:end]:
            frame = frames.get(obs.frame_index)
            if frame is None or frame.utime != obs.utime or not frame.in_contact:
                unmatched += 1
                continue
            truth = simulator.simulate(np.array(frame.position), np.array(frame.orientation))
            in_lumen_state = obs.lumen_state in ("open", "sliver")
            state_mismatch += in_lumen_state != (truth["mask_pixels"] > 0)
            if truth["mask_pixels"] > 0:
                present += 1
                if obs.found:
                    found_present += 1
                    errors.append(float(np.linalg.norm(np.array(obs.centroid_b)
                                                       - truth["mask_centroid_b"])))
            else:
                absent += 1
                found_absent += obs.found
        per_hold.append({
            "lateral_m": lateral, "force_n": force, "observations": end - start,
            "unmatched": unmatched, "present": present, "found_present": found_present,
            "absent": absent, "found_absent": found_absent, "state_mismatch": state_mismatch,
            "max_centroid_error_m": max(errors) if errors else None,
            "mean_centroid_error_m": float(np.mean(errors)) if errors else None,
        })
    indices = [obs.frame_index for obs in observations]
    print(json.dumps({
        "frames": len(frames),
        "observations": len(observations),
        "indices_increasing": all(b > a for a, b in itertools.pairwise(indices)),
        "max_dropped_field": max((obs.dropped for obs in observations), default=0),
        "lumen_states": sorted({obs.lumen_state for obs in observations}),
        "rate_divisors": sorted({obs.rate_divisor for obs in observations}),
        "max_cpu_share_field": max((obs.cpu_share for obs in observations), default=0.0),
        "holds": per_hold,
        "serve": serve_summary,
        "controller_us_frames": controller_summary["sensors"]["us_frames"],
    }))


def _keep(frames: dict[int, us_frame_t], frame: us_frame_t) -> None:
    frames[frame.index] = frame


if __name__ == "__main__":
    main()
