"""The live ultrasound servo: keeps the target vein in the middle of the image while the
controller holds the probe on the skin (issue 22.2), from VESSEL_OBS to PATH_OFFSET.

The plant. The controller shifts its contact modes' path by the offset u (m along y_P of the
path frame, the image's lateral axis; PATH_OFFSET), through its own limiter (config path_offset:
≤ 10 mm/s, ≤ 25 mm, cleared by a new PATH_MODEL or a RETRACT). The vein's lateral position in
the image is e = d − u with d where the vein lies relative to the unshifted path: a pure gain and
a delay (the frame's acquisition, segmentation, the message, the impedance's lag), so the law
only has to integrate.

The law (ServoLaw, pure): on each observation of the target vein,
    e = y_P of the vein's centroid (m; 0 at the image's centre column),
    u̇ = k · dz(e)      with k = gain (1/s) and dz the deadband (|e| ≤ deadband counts 0,
                        beyond it e − deadband·sign(e): no step at its edge),
limited to max_rate and max_total (the controller's defaults, so that u never runs ahead of what
the controller applies: no wind-up), integrated over the robot time between observations (at
most max_gap of it after a pause). Closed loop: a first-order lag of time constant 1/k, the
bandwidth k/2π = 0.48 Hz at k = 3 /s, a sixtieth of the 30 Hz observation rate, so the delay
(~0.1 s: phase 17° at crossover) leaves a 73° margin. A 10 mm step: 10 mm/s (the rate limit)
until e = max_rate/k = 3.3 mm, then e^{−kt}: within 1 mm ~1.1 s after it; a 2 mm/s ramp is
followed with a lag of 2/k = 0.67 mm. The vein is the segmenter's target vein with an open
lumen (or a sliver); when it is lost (not found, closed under the probe's force, no contact) the
offset holds.

Depth: the offset's depth component stays 0. Along z_P the force law owns the probe: the vein's
depth in the image follows the force (the compression), not where the arm is, so an image-depth
servo would fight the compression; the controller's depth offset is there for a commander that
knows the skin moved (re-registration).

VeinServo runs the law on a ControllerClient's LCM: while active, each VESSEL_OBS of the
client's own controller (it owns it, a contact mode holds the probe) gives a PATH_OFFSET, signed
as every command; the controller's clear (path_offset_clears) resets the law to zero.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import asdict, dataclass
from typing import Self

import numpy as np
from robdvt_lcm import path_offset_t, vessel_obs_t

from robdvt import _core
from robdvt.geometry import quaternion_to_matrix
from robdvt.runtime.lcm_client import ControllerClient
from robdvt.runtime.session_key import publish_signed

VESSEL_OBS = _core.channels.VESSEL_OBS
PATH_OFFSET = _core.channels.PATH_OFFSET
CONTACT_MODES = ("LAND", "SWEEP", "INTERACT")
TRACKED_STATES = ("open", "sliver")  # a target vein whose lumen centroid the servo follows


@dataclass(frozen=True)
class ServoSettings:
    gain: float = 3.0          # 1/s: u̇ per m of the vein's offset (bandwidth gain / 2π Hz)
    deadband: float = 0.0002   # m: the segmentation's jitter at rest is ~0.1 mm
    max_rate: float = 0.010    # m/s: the controller's path_offset.max_rate
    max_total: float = 0.025   # m: the controller's path_offset.max_total
    max_gap: float = 0.1       # s of robot time integrated at most between two observations

    def __post_init__(self) -> None:
        for name in ("gain", "max_rate", "max_total", "max_gap"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"servo {name}: expected a positive number, got {value!r}")
        if not (math.isfinite(self.deadband) and self.deadband >= 0.0):
            raise ValueError(f"servo deadband: expected ≥ 0 m, got {self.deadband!r}")

    @property
    def bandwidth_hz(self) -> float:
        return self.gain / (2.0 * math.pi)


class ServoLaw:
    """The lateral offset u (m) from the vein's lateral image offsets e (module docstring)."""

    def __init__(self, settings: ServoSettings = ServoSettings()) -> None:
        self.settings = settings
        self.offset = 0.0
        self._last_t: float | None = None

    def reset(self) -> None:
        """Back to zero (the controller cleared its offset)."""
        self.offset = 0.0
        self._last_t = None

    def update(self, t: float, error: float | None) -> float:
        """The offset after the observation at robot time t (s) of the vein at e = `error` m
        along y_P from the image centre (None: lost, the offset holds)."""
        s = self.settings
        dt = 0.0 if self._last_t is None else min(max(t - self._last_t, 0.0), s.max_gap)
        self._last_t = t
        if error is None or not math.isfinite(error):
            return self.offset
        beyond = max(abs(error) - s.deadband, 0.0)
        rate = min(s.gain * beyond, s.max_rate) * math.copysign(1.0, error)
        self.offset = min(max(self.offset + rate * dt, -s.max_total), s.max_total)
        return self.offset


def lateral_image_offset(observation: vessel_obs_t) -> float | None:
    """The target vein's lumen centroid along y_P of the frame's probe pose (m, + towards the
    image's last column), None unless the segmenter found it open (or a sliver): a closed vein's
    centroid, its coapted walls', is not followed (it wandered ~1 mm from the vein's centre in a
    6 N sweep of the default phantom, and the servo chased it)."""
    if not observation.found or observation.lumen_state not in TRACKED_STATES:
        return None
    rotation = quaternion_to_matrix(np.asarray(observation.orientation, dtype=float))
    in_probe = rotation.T @ (np.asarray(observation.centroid_b, dtype=float)
                             - np.asarray(observation.position, dtype=float))
    return float(in_probe[1]) if np.isfinite(in_probe[1]) else None


class VeinServo:
    """The law on `client`'s LCM (module docstring): start() / stop(), or as a context manager.
    Keeps every correction it sent (t, e, u) in `corrections`."""

    def __init__(self, client: ControllerClient, settings: ServoSettings = ServoSettings()) -> None:
        self.client = client
        self.law = ServoLaw(settings)
        self.active = False
        self.corrections: list[tuple[float, float | None, float]] = []
        self.undecodable = 0
        self._clears: int | None = None
        self._subscription = None

    def start(self) -> None:
        if self._subscription is None:
            self._subscription = self.client.lcm.subscribe(VESSEL_OBS, self._on_observation)
        self.active = True

    def stop(self) -> None:
        self.active = False
        if self._subscription is not None:
            self.client.lcm.unsubscribe(self._subscription)
            self._subscription = None

    def __enter__(self) -> Self:
        self.start()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.stop()

    def record(self) -> dict:
        """Its settings and what it did: observations it answered, of them with the vein lost,
        the largest |offset| it asked for (m)."""
        offsets = [abs(u) for _, _, u in self.corrections]
        return {"settings": asdict(self.law.settings),
                "bandwidth_hz": self.law.settings.bandwidth_hz,
                "corrections": len(self.corrections),
                "vein_lost": sum(1 for _, e, _ in self.corrections if e is None),
                "max_offset_m": max(offsets, default=0.0),
                "undecodable": self.undecodable}

    def _on_observation(self, channel: str, data: bytes) -> None:
        status = self.client.status
        if not self.active or status is None or status.owner_id != self.client.owner_id:
            return
        if status.path_offset_clears != self._clears:
            self._clears = status.path_offset_clears
            self.law.reset()
        if status.mode not in CONTACT_MODES:
            return
        try:
            observation = vessel_obs_t.decode(data)
        except Exception:  # noqa: BLE001 (generated decoders raise ValueError, struct.error, ...)
            self.undecodable += 1
            return
        t = observation.utime * 1e-6
        error = lateral_image_offset(observation)
        offset = self.law.update(t, error)
        self.corrections.append((t, error, offset))
        message = path_offset_t()
        message.utime = observation.utime
        message.owner_id = self.client.owner_id
        message.clears = self._clears
        message.lateral = offset
        message.depth = 0.0
        publish_signed(self.client.lcm, PATH_OFFSET, message.encode())


def add_servo_argument(parser: argparse.ArgumentParser, default: bool, why: str) -> None:
    """--servo / --no-servo: the ultrasound servo in the command's contact phases."""
    parser.add_argument("--servo", action=argparse.BooleanOptionalAction, default=default,
                        help="the live ultrasound servo keeps the vein in the middle of the "
                        f"image (VESSEL_OBS → PATH_OFFSET; default {why})")
