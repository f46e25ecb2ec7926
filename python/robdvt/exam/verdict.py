"""The compression-test verdict of one exam site, per vein, from what the segmenter saw (pure, no
I/O).

Compression ultrasound: a healthy vein closes completely under the probe, a thrombosed one does
not (a non-occlusive thrombus lets it shrink part-way), and the artery beside it barely changes.
A site's test is three series of segmenter observations (VESSEL_OBS), each with the contact
force of its frame and every vessel the frame showed:

    rest      the probe resting at the light rest force: the veins' open lumens
    compress  the force rising to the maximum (or until every vein closed)
    release   back at the rest force: the veins open again

Veins are told apart by their place in the image (the probe holds still at a site): the veins
seen at rest in at least MIN_REST_FOUND_FRACTION of the rest frames, clustered by column within
TRACK_COLUMNS, are the site's veins, named v1, v2, … left to right; every later observation's
veins are matched to them by column (each sighting once, nearest first, within TRACK_COLUMNS).

Each vein's verdict (sim/compressibility.py names the categories and the thresholds):

    compressible            its lumen closed: CLOSED_CONFIRMATIONS coupled observations in a row
                            say "closed" or keep at most CLOSED_AREA_FRACTION of its rest area, or
                            no longer show it where it shrank to a sliver (VANISHED_AREA_FRACTION)
                            while its columns stay coupled and the artery stays in place
    partially compressible  the lumen shrank but did not close, up to the maximum force (within
                            FORCE_REACHED_TOLERANCE) with the vein in view: compression ratio
                            1 − min/rest area at least PARTIAL_RATIO_MIN (the ratio is reported;
                            min: the smallest area held over CLOSED_CONFIRMATIONS frames)
    non-compressible        it kept its section up to the maximum force (ratio below that)
    inconclusive            `reason` says why: poor coupling (its columns in shadow at rest, or
                            while it would otherwise be judged), vein not seen (no vein at rest),
                            only the artery seen (the artery but no vein at rest), patient moved
                            (the artery, or every vein seen open, moved across the image by more
                            than PATIENT_MOVED_MM in MOVED_CONFIRMATIONS frames in a row while
                            the probe held still), contact lost, the vein lost under
                            compression without closing, the maximum force not reached, too few
                            observations

A poorly coupled vein is never judged compressible: a vein hidden by a shadow looks closed. The
site's verdict is the worst of its veins' (compressibility.worst). Areas in mm², forces in N,
positions in image pixels (row, col) and B (m).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from robdvt.sim.compressibility import (
    CLOSED_AREA_FRACTION,
    COMPRESSIBLE,
    INCONCLUSIVE,
    NON_COMPRESSIBLE,
    PARTIAL_RATIO_MIN,
    PARTIALLY_COMPRESSIBLE,
    VERDICTS,
    category_of_ratio,
    worst,
)

__all__ = [
    "CLOSED_AREA_FRACTION",
    "COMPRESSIBLE",
    "INCONCLUSIVE",
    "NON_COMPRESSIBLE",
    "PARTIALLY_COMPRESSIBLE",
    "PARTIAL_RATIO_MIN",
    "VERDICTS",
]

CLOSED_CONFIRMATIONS = 2        # observations in a row that must agree the lumen closed
VANISHED_AREA_FRACTION = 0.25   # a vein last seen this small that is no longer seen has closed
MIN_REST_OBSERVATIONS = 3       # at rest, at least this many ...
MIN_REST_FOUND_FRACTION = 0.6   # ... and this share of them with the vein found
MIN_COMPRESS_OBSERVATIONS = 4   # during the compression ramp
MIN_COMPRESS_FOUND_FRACTION = 0.6
CONTACT_FORCE = 0.5             # N: an observation below it has lost contact
FORCE_REACHED_TOLERANCE = 0.5   # N below the maximum still counts as reached
TRACK_COLUMNS = 14.0            # px (~2 mm): one vein's column from frame to frame
MIN_COUPLING = 0.75             # share of a vein's columns that must be coupled to judge it
PATIENT_MOVED_MM = 2.0          # mm across the image: the patient moved under a still probe
MOVED_CONFIRMATIONS = 3         # observations in a row (0.1 s at 30 Hz) that must see the shift
CENTRE_COLUMN = 127.5           # the image's centre column (256 columns)


@dataclass(frozen=True)
class VeinSighting:
    """One vein of one observation (the fields of vein_obs_t the verdict uses)."""

    centroid_px: tuple[float, float]        # (row, col)
    area_mm2: float                         # lumen area (0 when closed)
    state: str                              # open | sliver | closed
    centroid_b: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, in B


@dataclass(frozen=True)
class Observation:
    """One segmented frame at a site (the fields of vessel_obs_t the verdict uses)."""

    t: float               # s, robot time of the frame
    force: float           # N, contact force along +z_P of the frame
    found: bool            # the target vein was segmented
    area_mm2: float        # the target vein's lumen area (0 when not found)
    state: str             # the target vein's lumen_state: open | sliver | closed | absent | no_contact
    veins: tuple[VeinSighting, ...] = ()     # every vein of the frame, left to right
    artery_px: tuple[float, float] | None = None  # the artery's centroid (row, col) when found
    column_coupled: tuple[bool, ...] = ()    # per image column; () when not known
    col_spacing_mm: float = 0.146            # mm per image column

    @property
    def sightings(self) -> tuple[VeinSighting, ...]:
        """Its veins; an observation of the target vein alone (no `veins`) is one vein in the
        image's centre column."""
        if self.veins:
            return self.veins
        if self.found or self.state == "closed":
            return (VeinSighting((0.0, CENTRE_COLUMN), self.area_mm2 if self.found else 0.0,
                                 self.state if self.found else "closed"),)
        return ()


@dataclass(frozen=True)
class VeinVerdict:
    vein: str                       # v1, v2, … left to right at rest
    verdict: str
    reason: str
    rest_area_mm2: float | None
    min_area_mm2: float | None
    compression_ratio: float | None
    closing_force_n: float | None
    max_force_n: float | None
    frames_found: int
    frames: int
    centroid_px: tuple[float, float] | None = None       # at rest, median
    position_b: tuple[float, float, float] | None = None  # at rest, median, m in B
    coupling: float | None = None                        # its columns' coupled share at rest

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class SiteVerdict:
    """The site's verdict: the worst of its veins' (compressibility.worst). Its lumen figures are
    those of the vein that set it, veins[deciding], and are not stored twice; a verdict of the
    site as a whole (no vein at rest, contact lost, the patient moved, …) has none."""

    verdict: str
    reason: str
    max_force_n: float | None       # the largest force of the compression ramp
    frames_found: int               # frames that showed a vein
    frames: int
    veins: tuple[VeinVerdict, ...] = field(default_factory=tuple)
    deciding: int | None = None     # index in veins of the vein that set the verdict

    FIGURES = ("rest_area_mm2", "min_area_mm2", "compression_ratio", "closing_force_n")

    def _figure(self, name: str) -> float | None:
        return None if self.deciding is None else getattr(self.veins[self.deciding], name)

    @property
    def rest_area_mm2(self) -> float | None:
        return self._figure("rest_area_mm2")

    @property
    def min_area_mm2(self) -> float | None:
        return self._figure("min_area_mm2")

    @property
    def compression_ratio(self) -> float | None:
        return self._figure("compression_ratio")

    @property
    def closing_force_n(self) -> float | None:
        return self._figure("closing_force_n")

    def to_dict(self) -> dict:
        """report.json's site fields: verdict, reason, the deciding vein's figures, max_force_n,
        frames_found, frames and every vein's record."""
        return {"verdict": self.verdict, "reason": self.reason,
                **{name: self._figure(name) for name in self.FIGURES},
                "max_force_n": self.max_force_n, "frames_found": self.frames_found,
                "frames": self.frames, "veins": [vein.to_dict() for vein in self.veins]}


# ------------------------------------------------------------------------------------- tracks
@dataclass
class VeinTrack:
    name: str
    column: float
    rest_area: float
    centroid_px: tuple[float, float]
    position_b: tuple[float, float, float]


def _coupling_at(observation: Observation, column: float, half_width: float) -> float | None:
    """Share of the coupled columns within half_width of `column` (None when not known)."""
    if not observation.column_coupled:
        return None
    columns = np.asarray(observation.column_coupled, dtype=bool)
    lo = max(0, round(column - half_width))
    hi = min(len(columns), round(column + half_width) + 1)
    return float(columns[lo:hi].mean()) if hi > lo else None


def in_contact(observations: Sequence[Observation]) -> list[Observation]:
    """The observations with the probe in contact (at least CONTACT_FORCE, not no_contact): the
    rest frames a site's veins are taken from."""
    return [o for o in observations if o.force >= CONTACT_FORCE and o.state != "no_contact"]


def rest_tracks(rest: Sequence[Observation]) -> list[VeinTrack]:
    """The site's veins: the columns where a vein is seen in at least MIN_REST_FOUND_FRACTION of
    the rest frames (module docstring), left to right."""
    sightings = [(o_index, v) for o_index, o in enumerate(rest) for v in o.sightings
                 if v.state != "closed"]
    columns = sorted(v.centroid_px[1] for _, v in sightings)
    clusters: list[list[float]] = []
    for column in columns:
        if clusters and column - clusters[-1][-1] <= TRACK_COLUMNS:
            clusters[-1].append(column)
        else:
            clusters.append([column])
    tracks = []
    for cluster in clusters:
        centre = float(np.median(cluster))
        members = [(i, v) for i, v in sightings if abs(v.centroid_px[1] - centre) <= TRACK_COLUMNS]
        frames = {i for i, _ in members}
        if len(frames) < max(MIN_REST_OBSERVATIONS, MIN_REST_FOUND_FRACTION * len(rest)):
            continue
        tracks.append(VeinTrack(
            f"v{len(tracks) + 1}", centre, float(np.median([v.area_mm2 for _, v in members])),
            tuple(float(x) for x in np.median([v.centroid_px for _, v in members], axis=0)),
            tuple(float(x) for x in np.median([v.centroid_b for _, v in members], axis=0))))
    return tracks


def match(observation: Observation, tracks: Sequence[VeinTrack]) -> list[VeinSighting | None]:
    """Per track, the observation's vein at its column (nearest first, each sighting once)."""
    pairs = sorted((abs(v.centroid_px[1] - track.column), i, j)
                   for i, v in enumerate(observation.sightings) for j, track in enumerate(tracks))
    out: list[VeinSighting | None] = [None] * len(tracks)
    used = set()
    for distance, i, j in pairs:
        if distance > TRACK_COLUMNS or i in used or out[j] is not None:
            continue
        out[j] = observation.sightings[i]
        used.add(i)
    return out


# ------------------------------------------------------------------------------------ verdicts
def _artery_column(observations: Sequence[Observation]) -> float | None:
    columns = [o.artery_px[1] for o in observations if o.artery_px is not None]
    return float(np.median(columns)) if len(columns) >= max(1, len(observations) // 2) else None


def _moved(rest: Sequence[Observation], later: Sequence[Observation], tracks: Sequence[VeinTrack],
           ) -> str | None:
    """Why the patient moved, or None: the artery, or every vein seen open, shifted across the
    image by more than PATIENT_MOVED_MM in MOVED_CONFIRMATIONS observations in a row. A closing
    vein's sliver is no reference (its centroid wanders as the walls meet), and one frame's stray
    blob is not a motion: a patient's shift lasts."""
    spacing = rest[0].col_spacing_mm if rest else 0.146
    artery = _artery_column(rest)

    def artery_shift(o: Observation) -> float | None:
        if artery is None or o.artery_px is None:
            return None
        shift = abs(o.artery_px[1] - artery) * spacing
        return shift if shift > PATIENT_MOVED_MM else None

    def veins_shifted(o: Observation) -> bool:
        shifts = [v.centroid_px[1] - track.column for track in tracks for v in o.sightings
                  if v.state == "open" and abs(v.centroid_px[1] - track.column) <= 3 * TRACK_COLUMNS]
        return bool(tracks) and len(shifts) >= len(tracks) and all(
            abs(s) * spacing > PATIENT_MOVED_MM for s in shifts)

    artery_run = vein_run = 0
    for o in later:
        shift = artery_shift(o)
        artery_run = artery_run + 1 if shift is not None else 0
        vein_run = vein_run + 1 if veins_shifted(o) else 0
        if artery_run == MOVED_CONFIRMATIONS:
            return f"patient moved (the artery moved {shift:.1f} mm across the image at t = {o.t:.2f} s)"
        if vein_run == MOVED_CONFIRMATIONS:
            return f"patient moved (every vein moved across the image at t = {o.t:.2f} s)"
    return None


def closed_run(series: Sequence[tuple[Observation, VeinSighting | None]], track: VeinTrack,
               artery_column: float | None) -> Observation | None:
    """The first observation of the first CLOSED_CONFIRMATIONS closed ones in a row (module
    docstring) for one vein's series of (observation, its sighting)."""
    run = 0
    last_area = track.rest_area
    half_width = TRACK_COLUMNS
    for index, (observation, sighting) in enumerate(series):
        coupling = _coupling_at(observation, track.column, half_width)
        coupled = coupling is None or coupling >= MIN_COUPLING
        artery_kept = artery_column is None or (
            observation.artery_px is not None
            and abs(observation.artery_px[1] - artery_column) <= TRACK_COLUMNS)
        if sighting is not None and sighting.state != "closed":
            closed = sighting.area_mm2 <= CLOSED_AREA_FRACTION * track.rest_area
            last_area = sighting.area_mm2
        elif sighting is not None:  # coapted walls where the vein was
            closed = True
        else:  # not seen: closed only if it shrank to a sliver before, in good view
            closed = last_area <= VANISHED_AREA_FRACTION * track.rest_area and artery_kept
        run = run + 1 if closed and coupled else 0
        if run == CLOSED_CONFIRMATIONS:
            return series[index - CLOSED_CONFIRMATIONS + 1][0]
    return None


def held_minimum(areas: Sequence[float]) -> float | None:
    """The smallest area held over CLOSED_CONFIRMATIONS sightings in a row (one frame's
    segmentation miss is not the vein's smallest section); the smallest area with fewer."""
    if not areas:
        return None
    if len(areas) < CLOSED_CONFIRMATIONS:
        return float(min(areas))
    return float(min(max(areas[i:i + CLOSED_CONFIRMATIONS])
                     for i in range(len(areas) - CLOSED_CONFIRMATIONS + 1)))


def vein_verdict(track: VeinTrack, rest: Sequence[Observation], compress: Sequence[Observation],
                 release: Sequence[Observation], max_force: float, artery_column: float | None,
                 ) -> VeinVerdict:
    """One vein's verdict (module docstring)."""
    everything = [*rest, *compress, *release]
    sightings = {id(o): match(o, [track])[0] for o in everything}
    frames_found = sum(sightings[id(o)] is not None and sightings[id(o)].state != "closed"
                       for o in everything)
    max_seen = max((o.force for o in compress), default=None)
    rest_coupling = [c for c in (_coupling_at(o, track.column, TRACK_COLUMNS) for o in rest)
                     if c is not None]
    coupling = float(np.median(rest_coupling)) if rest_coupling else None

    def result(verdict: str, reason: str, min_area=None, closing=None) -> VeinVerdict:
        ratio = None
        if min_area is not None and track.rest_area > 0:
            ratio = float(np.clip(1.0 - min_area / track.rest_area, 0.0, 1.0))
        return VeinVerdict(track.name, verdict, reason, track.rest_area, min_area, ratio, closing,
                           max_seen, frames_found, len(everything), track.centroid_px,
                           track.position_b, coupling)

    if coupling is not None and coupling < MIN_COUPLING:
        return result(INCONCLUSIVE, f"poor coupling (its columns {100 * coupling:.0f} % coupled at rest)")
    series = [(o, sightings[id(o)]) for o in compress]
    closing = closed_run(series, track, artery_column)
    min_area = held_minimum([0.0 if s.state == "closed" else s.area_mm2
                             for _, s in series if s is not None])
    if closing is not None:
        return result(COMPRESSIBLE, f"lumen closed at {closing.force:.1f} N",
                      0.0 if min_area is None else min(min_area, CLOSED_AREA_FRACTION * track.rest_area),
                      closing.force)
    poorly = [o for o in compress
              if (c := _coupling_at(o, track.column, TRACK_COLUMNS)) is not None and c < MIN_COUPLING]
    if poorly:
        return result(INCONCLUSIVE, f"poor coupling (its columns in shadow at {poorly[0].force:.1f} N "
                      "under compression)", min_area)
    seen = [s for _, s in series if s is not None and s.state != "closed"]
    if len(seen) < MIN_COMPRESS_FOUND_FRACTION * len(compress):
        return result(INCONCLUSIVE, f"vein lost under compression without closing ({len(seen)} of "
                      f"{len(compress)} frames found)", min_area)
    if max_seen < max_force - FORCE_REACHED_TOLERANCE:
        return result(INCONCLUSIVE, f"maximum force not reached ({max_seen:.1f} of {max_force:.1f} N) "
                      "and the lumen did not close", min_area)
    ratio = 1.0 - min_area / track.rest_area if track.rest_area > 0 else 0.0
    verdict = category_of_ratio(min(ratio, 1.0 - CLOSED_AREA_FRACTION - 1e-9))
    return result(verdict, f"lumen kept {100 * (1 - ratio):.0f} % of its rest area at "
                  f"{max_seen:.1f} N", min_area)


def site_verdict(rest: Sequence[Observation], compress: Sequence[Observation],
                 release: Sequence[Observation], max_force: float) -> SiteVerdict:
    """The verdict of one site's compression test, per vein (module docstring); `max_force` is
    the force the ramp aimed at."""
    everything = [*rest, *compress, *release]
    max_seen = max((o.force for o in compress), default=None)
    frames_found = sum(bool(o.sightings) for o in everything)

    def site(verdict: str, reason: str, veins: tuple[VeinVerdict, ...] = ()) -> SiteVerdict:
        return SiteVerdict(verdict, reason, max_seen, frames_found, len(everything), veins)

    if len(rest) < MIN_REST_OBSERVATIONS:
        return site(INCONCLUSIVE, f"too few frames at rest ({len(rest)}, need {MIN_REST_OBSERVATIONS})")
    rest = in_contact(rest)
    tracks = rest_tracks(rest)
    artery_column = _artery_column(rest)
    if not tracks:
        if artery_column is not None:
            return site(INCONCLUSIVE, "only the artery seen: no vein at rest")
        return site(INCONCLUSIVE, "vein not seen at rest")
    lost = [o for o in compress if o.force < CONTACT_FORCE or o.state == "no_contact"]
    moved = _moved(rest, [*compress, *release], tracks)
    common = None
    if moved:
        common = moved
    elif lost:
        common = f"contact lost during compression (at t = {lost[0].t:.2f} s)"
    elif len(compress) < MIN_COMPRESS_OBSERVATIONS:
        common = f"too few frames under compression ({len(compress)}, need {MIN_COMPRESS_OBSERVATIONS})"
    if common is not None:
        veins = tuple(VeinVerdict(t.name, INCONCLUSIVE, common, t.rest_area, None, None, None,
                                  max_seen, 0, len(everything), t.centroid_px, t.position_b)
                      for t in tracks)
        return site(INCONCLUSIVE, common, veins)
    veins = tuple(vein_verdict(t, rest, compress, release, max_force, artery_column) for t in tracks)
    overall = worst(v.verdict for v in veins)
    deciding = next(i for i, v in enumerate(veins) if v.verdict == overall)
    reason = veins[deciding].reason
    if len(veins) > 1:
        reason = f"{veins[deciding].vein}: {reason}"
    return SiteVerdict(overall, reason, max_seen, frames_found, len(everything), veins, deciding)


def all_closed(rest: Sequence[Observation], compress: Sequence[Observation]) -> bool:
    """Every vein of the site has closed (the ramp may stop): what site_verdict would see."""
    rest = in_contact(rest)
    tracks = rest_tracks(rest)
    if not tracks:
        return False
    artery_column = _artery_column(rest)
    return all(closed_run([(o, match(o, [t])[0]) for o in compress], t, artery_column) is not None
               for t in tracks)
