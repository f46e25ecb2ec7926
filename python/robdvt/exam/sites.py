"""Compression-test sites along the exam path and their observation series.

    site_parameters(path_length, spacing)   s of the sites: every `spacing` m of arc length,
                                            centred on the path, half a spacing from each end
    site_series(observations, events, i)    (rest, compress, release) observations of site i,
                                            split by the exam's own events (robot time of the
                                            frames): the one split the live exam and
                                            `robdvt report` share
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from robdvt.exam.verdict import Observation

PHASES = ("rest", "compress", "release")


def site_parameters(path_length: float, spacing: float) -> np.ndarray:
    """Normalised arc lengths of the sites (at least one, at mid-path for a short path)."""
    if not (path_length > 0 and spacing > 0):
        raise ValueError(f"site spacing {spacing:g} m on a path of {path_length:g} m: both must "
                         "be positive")
    count = max(1, int(np.floor(path_length / spacing)))
    first = 0.5 * (path_length - (count - 1) * spacing)
    return (first + spacing * np.arange(count)) / path_length


def site_series(observations: Sequence[Observation], events: Sequence, site: int,
                ) -> tuple[list[Observation], list[Observation], list[Observation]]:
    """The observations of `site` in each phase: those of the site's (last) run whose frame time
    lies between that phase's event and the next event of the site (rest → compress → release →
    site_end); a site tried again counts its last attempt."""
    mine = [e for e in events if e.site == site and e.event in (*PHASES, "site_end")]
    if not mine:
        return [], [], []
    run = mine[-1].run
    marks = {e.event: e.t for e in mine if e.run == run}
    series = []
    for phase, following in zip(PHASES, (*PHASES[1:], "site_end"), strict=True):
        start, end = marks.get(phase), marks.get(following)
        if start is None or end is None:
            series.append([])
            continue
        series.append([o for o in observations
                       if getattr(o, "run", 0) == run and start <= o.t < end])
    return series[0], series[1], series[2]
