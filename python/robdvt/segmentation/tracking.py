"""Vessels followed from frame to frame: the target vein kept, and the artery told from a vein by
its pulse where one frame is not enough.

VesselTracker.update(segmentation, t, force) matches each vessel of the frame to the track whose
last centroid is nearest (within MATCH_DISTANCE_PX, each track once), starting new tracks for the
rest and dropping tracks unseen for LOST_AFTER_S. Each track keeps its (time, area, force) over
the last PULSE_WINDOW_S. Its pulsatility is the spread of its area about a straight-line fit in
force and time (what compression and drift explain), over its mean area: an artery pulsing by
± 5–10 % in radius pulses by ± 10–20 % in area, a vein under a steady force by little more than
the segmentation's own noise.

A vessel whose artery share (segmenter.py) lies within AMBIGUOUS_SHARE of one half is judged by
its track: an artery when its pulsatility is at least PULSATILE and the track has spanned at
least MIN_PULSE_SPAN_S, else a vein. When that moves the frame's artery, the segmentation's
veins and artery are rebuilt accordingly.

The target vein is the vein of the track the tracker followed last (nearest to it), else the
vein nearest the image's centre column.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robdvt.segmentation.segmenter import ARTERY_SHARE, Segmentation, VesselSegment

MATCH_DISTANCE_PX = 14.0   # px between a vessel and its track's last centroid
LOST_AFTER_S = 1.0         # s without a match: the track ends
PULSE_WINDOW_S = 2.0       # s of history per track
MIN_PULSE_SPAN_S = 0.8     # s a track must span before its pulse counts (≥ one beat at 75 bpm)
MIN_PULSE_SAMPLES = 6
AMBIGUOUS_SHARE = 0.2      # |artery share − ½| below this: the pulse decides
PULSATILE = 0.05           # relative area spread from which a vessel pulses


@dataclass
class Track:
    identity: int
    centroid_px: np.ndarray
    last_seen: float
    samples: list[tuple[float, float, float]] = field(default_factory=list)  # (t, area, force)

    def add(self, t: float, area: float, force: float) -> None:
        self.samples.append((t, area, force))
        while self.samples and self.samples[0][0] < t - PULSE_WINDOW_S:
            self.samples.pop(0)

    def pulsatility(self) -> float | None:
        """Relative spread of the area about its fit in force and time (None: too short)."""
        if len(self.samples) < MIN_PULSE_SAMPLES:
            return None
        t, area, force = (np.asarray(v, dtype=float) for v in zip(*self.samples))
        if t[-1] - t[0] < MIN_PULSE_SPAN_S or area.mean() <= 0:
            return None
        design = np.column_stack([np.ones_like(t), force - force.mean(), t - t.mean()])
        coefficients, *_ = np.linalg.lstsq(design, area, rcond=None)
        residual = area - design @ coefficients
        return float(residual.std() / area.mean())


class VesselTracker:
    """Tracks of one image stream (module docstring)."""

    def __init__(self) -> None:
        self.tracks: list[Track] = []
        self.target_track: int | None = None
        self._next_identity = 0
        self._last: dict[int, Track] = {}  # id() of the last update's vessels → their tracks

    def _match(self, vessels: list[VesselSegment], t: float) -> list[Track]:
        free = [track for track in self.tracks if t - track.last_seen <= LOST_AFTER_S]
        pairs = sorted((float(np.linalg.norm(v.centroid_px - track.centroid_px)), i, j)
                       for i, v in enumerate(vessels) for j, track in enumerate(free))
        matched: dict[int, Track] = {}
        used: set[int] = set()
        for distance, i, j in pairs:
            if distance > MATCH_DISTANCE_PX or i in matched or j in used:
                continue
            matched[i] = free[j]
            used.add(j)
        tracks = []
        for i, vessel in enumerate(vessels):
            track = matched.get(i)
            if track is None:
                track = Track(self._next_identity, vessel.centroid_px, t)
                self._next_identity += 1
                free.append(track)
            track.centroid_px = vessel.centroid_px
            track.last_seen = t
            tracks.append(track)
        self.tracks = [track for track in free if t - track.last_seen <= LOST_AFTER_S]
        return tracks

    def update(self, segmentation: Segmentation, t: float, force: float) -> Segmentation:
        """Follows the frame's vessels, settles ambiguous ones by their pulse and picks the
        target vein; returns the segmentation (changed in place)."""
        vessels = segmentation.vessels
        tracks = self._match(vessels, t)
        for vessel, track in zip(vessels, tracks):
            track.add(t, float(max(vessel.area_px, 0)), force)
        changed = False
        for vessel, track in zip(vessels, tracks):
            if abs(vessel.artery_share - ARTERY_SHARE) >= AMBIGUOUS_SHARE:
                continue
            pulse = track.pulsatility()
            pulsing = pulse is not None and pulse >= PULSATILE
            if pulsing and vessel.state != "artery":
                vessel.state = "artery"
                changed = True
            elif not pulsing and vessel.state == "artery" and pulse is not None:
                vessel.state = "open"
                changed = True
        if changed:
            arteries = [v for v in vessels if v.state == "artery"]
            segmentation.artery = max(arteries, key=lambda v: v.artery_share) if arteries else None
            segmentation.veins = [v for v in vessels if v.state != "artery"]
        by_vessel = {id(v): track for v, track in zip(vessels, tracks)}
        self._last = by_vessel
        segmentation.target = -1
        followed = [i for i, v in enumerate(segmentation.veins)
                    if by_vessel[id(v)].identity == self.target_track]
        if followed:
            segmentation.target = followed[0]
        else:
            segmentation.choose_target((segmentation.frame_shape[1] - 1) / 2.0)
        if segmentation.target >= 0:
            self.target_track = by_vessel[id(segmentation.veins[segmentation.target])].identity
        return segmentation

    def pulsatility_of(self, vessel: VesselSegment) -> float | None:
        """The pulsatility of the track `vessel` was matched to in the last update."""
        track = self._last.get(id(vessel))
        return None if track is None else track.pulsatility()

    def track_of(self, vessel: VesselSegment) -> int:
        """The id of the track `vessel` was matched to in the last update (−1: none)."""
        track = self._last.get(id(vessel))
        return -1 if track is None else track.identity
