"""The survey: the wrist camera's RGBD frame of the arm from above, and the arm point cloud
planning keeps from it.

    survey_frame(client, phantom)   MOVE the camera to its survey pose over the arm, CAMERA_REQUEST,
                                    the answering CAMERA_RGBD frame, MOVE back
    requested_frame(client, id)     CAMERA_REQUEST, sent again until a CAMERA_RGBD frame answers
    save_cloud / load_cloud         DIR/arm_cloud.npz of `robdvt plan coarse`
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from robdvt_lcm import camera_request_t, rgbd_frame_t

from robdvt import _core
from robdvt.planning.coarse import CoarsePlan
from robdvt.runtime import phases
from robdvt.runtime.controller_process import REPO_ROOT
from robdvt.runtime.lcm_client import ControllerClient, ControllerTimeout
from robdvt.runtime.recovery import repeat_after_lapse
from robdvt.runtime.sensors import RgbdFrame

URDF = REPO_ROOT / "models" / "panda" / "panda.urdf"
SURVEY_HEIGHT = 0.42          # m, camera above the arm's ridge (the camera_survey_configuration default)
CAMERA_TIMEOUT = 20.0         # s of wall clock for an answered CAMERA_REQUEST
CAMERA_RETRY = 3.0            # s before a request is re-sent (a 1.5 MB datagram train may drop)


def survey_frame(client: ControllerClient, phantom: _core.Phantom, request_id: int = 1) -> RgbdFrame:
    """MOVEs the camera to the survey pose, returns the frame answering a CAMERA_REQUEST, and
    MOVEs the probe back to where it was (from the survey configuration, with the camera 0.42 m
    up and the wrist turned, a LAND's transit to the arm ran joint 7 into its limit)."""
    q = _core.camera_survey_configuration(phantom, str(URDF), SURVEY_HEIGHT)
    position, orientation = _core.KdlModel(str(URDF)).pose(q)
    home = np.array(client.state.position), np.array(client.state.orientation)
    repeat_after_lapse(client, lambda _: client.command_and_wait(
        "MOVE", phases.PHASE_TIMEOUT, position=position, orientation=orientation))
    answer = requested_frame(client, request_id)
    repeat_after_lapse(client, lambda _: client.command_and_wait(
        "MOVE", phases.PHASE_TIMEOUT, position=home[0], orientation=home[1]))
    return RgbdFrame.from_lcm(answer)


def requested_frame(client: ControllerClient, request_id: int) -> rgbd_frame_t:
    """The CAMERA_RGBD frame answering CAMERA_REQUEST `request_id`, the request sent again every
    CAMERA_RETRY s (a request, or the 1.5 MB datagram train of its answer, can be lost);
    ControllerTimeout after CAMERA_TIMEOUT s."""
    answers: list[rgbd_frame_t] = []

    def keep(channel: str, data: bytes) -> None:
        message = rgbd_frame_t.decode(data)
        if message.request_id == request_id:
            answers.append(message)

    subscription = client.lcm.subscribe(_core.channels.CAMERA_RGBD, keep)
    deadline = time.monotonic() + CAMERA_TIMEOUT
    try:
        while not answers:
            if time.monotonic() > deadline:
                raise ControllerTimeout(f"no CAMERA_RGBD frame answered CAMERA_REQUEST "
                                        f"{request_id} within {CAMERA_TIMEOUT:g} s")
            request = camera_request_t()
            request.utime = int(time.time() * 1e6)
            request.request_id = request_id
            client.lcm.publish(_core.channels.CAMERA_REQUEST, request.encode())
            try:
                client.wait_for(lambda c: bool(answers), CAMERA_RETRY, "CAMERA_RGBD answer")
            except ControllerTimeout:
                continue  # the request or its answer was lost: ask again
    finally:
        client.lcm.unsubscribe(subscription)
    return answers[0]


def save_cloud(path: Path, plan: CoarsePlan, frame: RgbdFrame) -> None:
    np.savez_compressed(path, cloud=plan.segmentation.cloud, normals=plan.segmentation.normals,
                        T_B_C=frame.T_B_C, plane=plan.segmentation.plane)


def load_cloud(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(cloud N×3, normals N×3) of an arm_cloud.npz written by `robdvt plan coarse`."""
    if not Path(path).is_file():
        raise FileNotFoundError(f"{path}: arm point cloud not found (written by robdvt plan "
                                "coarse beside coarse.json; give it with --cloud)")
    with np.load(path) as data:
        for key in ("cloud", "normals"):
            if key not in data or data[key].ndim != 2 or data[key].shape[1] != 3:
                raise ValueError(f"{path}: field '{key}' must be an N×3 array")
        cloud, normals = data["cloud"], data["normals"]
    if len(cloud) != len(normals) or not len(cloud):
        raise ValueError(f"{path}: field 'normals' has {len(normals)} rows for {len(cloud)} points")
    if not (np.isfinite(cloud).all() and np.isfinite(normals).all()):
        raise ValueError(f"{path}: field 'cloud' or 'normals' is not finite")
    return cloud, normals
