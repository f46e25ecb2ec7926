"""The site verdict, per vein, on synthetic lumen/force series with known answers: one vein (the
target vein alone, as the segmenter's top-level fields give it), paired healthy veins, one of a
pair thrombosed, partial compression, coupling lost mid-ramp, only the artery, a patient who
moves."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from robdvt.exam.verdict import (
    COMPRESSIBLE,
    INCONCLUSIVE,
    NON_COMPRESSIBLE,
    PARTIALLY_COMPRESSIBLE,
    Observation,
    SiteVerdict,
    VeinSighting,
    all_closed,
    site_verdict,
)

REST_FORCE, MAX_FORCE, REST_AREA = 1.5, 12.0, 20.0  # N, N, mm²


def observations(forces, areas, t0=0.0, states=None, found=None) -> list[Observation]:
    """One observation per (force, area); area 0 → not found and 'closed' unless told."""
    result = []
    for k, (force, area) in enumerate(zip(forces, areas, strict=True)):
        is_found = area > 0 if found is None else found[k]
        state = states[k] if states else ("open" if is_found else "closed")
        result.append(Observation(t0 + 0.1 * k, force, is_found, area if is_found else 0.0,
                                  state))
    return result


def rest(n=8, area=REST_AREA):
    return observations([REST_FORCE] * n, [area] * n)


def ramp(n=20, top=MAX_FORCE):
    return np.linspace(REST_FORCE, top, n)


def test_healthy_vein_that_closes_at_4_n_is_compressible():
    forces = ramp()
    areas = REST_AREA * np.clip(1 - forces / 4.0, 0, 1)  # collapse c = f / 4 N (the default)
    result = site_verdict(rest(), observations(forces, areas), rest(), MAX_FORCE)
    assert result.verdict == COMPRESSIBLE
    first_closed = forces[np.flatnonzero(areas <= 0.1 * REST_AREA)[0]]  # CLOSED_AREA_FRACTION
    assert result.closing_force_n == pytest.approx(first_closed)
    assert result.compression_ratio == pytest.approx(1.0)
    assert result.rest_area_mm2 == pytest.approx(REST_AREA)


def test_thrombosed_vein_keeping_80_percent_is_non_compressible():
    forces = ramp()
    areas = REST_AREA * np.maximum(1 - forces / 4.0, 0.8)
    result = site_verdict(rest(), observations(forces, areas), rest(), MAX_FORCE)
    assert result.verdict == NON_COMPRESSIBLE
    assert result.compression_ratio == pytest.approx(0.2)
    assert result.closing_force_n is None
    assert "kept 80 %" in result.reason


def test_a_vein_that_shrinks_part_way_is_partially_compressible_with_its_ratio():
    forces = ramp()
    areas = REST_AREA * np.maximum(1 - forces / 4.0, 0.3)  # a thrombus leaving 30 % open
    result = site_verdict(rest(), observations(forces, areas), rest(), MAX_FORCE)
    assert result.verdict == PARTIALLY_COMPRESSIBLE
    assert result.compression_ratio == pytest.approx(0.7)
    assert "kept 30 %" in result.reason
    # 0.35 is the least ratio that is partial: 66 % kept is non-compressible.
    areas = REST_AREA * np.maximum(1 - forces / 4.0, 0.66)
    assert site_verdict(rest(), observations(forces, areas), rest(), MAX_FORCE).verdict == NON_COMPRESSIBLE


def test_one_closed_frame_alone_does_not_close_the_vein():
    forces = ramp()
    areas = np.full(forces.size, 0.8 * REST_AREA)
    areas[7] = 0.0  # a single segmentation miss
    result = site_verdict(rest(), observations(forces, areas), rest(), MAX_FORCE)
    assert result.verdict == NON_COMPRESSIBLE


def test_vein_not_seen_at_rest_is_inconclusive():
    at_rest = observations([REST_FORCE] * 8, [REST_AREA, 0, 0, 0, 0, REST_AREA, 0, 0],
                           states=["open"] + ["absent"] * 4 + ["open", "absent", "absent"])
    result = site_verdict(at_rest, observations(ramp(), [REST_AREA] * 20), rest(), MAX_FORCE)
    assert result.verdict == INCONCLUSIVE
    assert result.reason == "vein not seen at rest"


def test_vein_lost_under_compression_is_inconclusive():
    forces = ramp()
    areas = np.full(forces.size, REST_AREA)
    areas[5:] = 0.0
    states = ["open"] * 5 + ["absent"] * 15  # out of view, not closed
    result = site_verdict(rest(), observations(forces, areas, states=states), rest(), MAX_FORCE)
    assert result.verdict == INCONCLUSIVE
    assert "vein lost under compression" in result.reason


def test_contact_lost_is_inconclusive():
    forces = ramp()
    forces[10] = 0.1
    result = site_verdict(rest(), observations(forces, [REST_AREA] * 20), rest(), MAX_FORCE)
    assert result.verdict == INCONCLUSIVE
    assert "contact lost" in result.reason


def test_maximum_force_not_reached_without_closing_is_inconclusive():
    forces = ramp(top=7.0)
    result = site_verdict(rest(), observations(forces, [0.9 * REST_AREA] * 20), rest(), MAX_FORCE)
    assert result.verdict == INCONCLUSIVE
    assert "maximum force not reached (7.0 of 12.0 N)" in result.reason


def test_too_few_frames_is_inconclusive():
    result = site_verdict(rest(n=2), observations(ramp(), [REST_AREA] * 20), rest(), MAX_FORCE)
    assert result.verdict == INCONCLUSIVE
    assert "too few frames at rest" in result.reason


# ------------------------------------------------------------------------- several veins
LEFT, RIGHT, ARTERY_COLUMN = 70.0, 190.0, 130.0  # image columns


def frames(forces, areas_by_column: dict[float, np.ndarray], t0=0.0, artery=ARTERY_COLUMN,
           coupled=None, shift=0.0) -> list[Observation]:
    """One observation per force with a vein at each column (area 0: its walls coapted,
    state closed; NaN: not seen), the artery at `artery` (None: not seen), `coupled(k)` the
    per-column coupling of frame k, every vessel shifted `shift` columns."""
    result = []
    for k, force in enumerate(forces):
        veins = []
        for column, areas in areas_by_column.items():
            area = areas[k]
            if np.isnan(area):
                continue
            state = "closed" if area <= 0 else "open"
            veins.append(VeinSighting((60.0, column + shift), max(area, 0.0), state))
        coupling = tuple(coupled(k)) if coupled else tuple([True] * 256)
        artery_px = None if artery is None else (70.0, artery + shift)
        target = min(veins, key=lambda v: abs(v.centroid_px[1] - 127.5), default=None)
        result.append(Observation(t0 + 0.1 * k, float(force), target is not None and target.state != "closed",
                                  target.area_mm2 if target else 0.0, target.state if target else "absent",
                                  tuple(veins), artery_px, coupling))
    return result


def paired_rest(n=8):
    return frames([REST_FORCE] * n, {LEFT: np.full(n, REST_AREA), RIGHT: np.full(n, 12.0)})


def healthy(forces, collapse_force, rest_area=REST_AREA):
    return rest_area * np.clip(1 - forces / collapse_force, 0, 1)


def test_paired_healthy_veins_are_each_compressible_and_the_site_too():
    forces = ramp()
    compress = frames(forces, {LEFT: healthy(forces, 4.0), RIGHT: healthy(forces, 6.0, 12.0)})
    result = site_verdict(paired_rest(), compress, paired_rest(), MAX_FORCE)
    assert [v.vein for v in result.veins] == ["v1", "v2"]
    assert [v.verdict for v in result.veins] == [COMPRESSIBLE, COMPRESSIBLE]
    assert result.verdict == COMPRESSIBLE
    left, right = result.veins
    assert left.closing_force_n < right.closing_force_n  # each closes by its own force
    assert left.centroid_px[1] == LEFT and right.rest_area_mm2 == pytest.approx(12.0)
    assert all_closed(paired_rest(), compress)


def test_one_of_a_pair_thrombosed_makes_the_site_non_compressible():
    forces = ramp()
    compress = frames(forces, {LEFT: healthy(forces, 4.0), RIGHT: np.full(forces.size, 11.0)})
    result = site_verdict(paired_rest(), compress, paired_rest(), MAX_FORCE)
    assert [v.verdict for v in result.veins] == [COMPRESSIBLE, NON_COMPRESSIBLE]
    assert result.verdict == NON_COMPRESSIBLE and result.reason.startswith("v2: lumen kept 92 %")
    assert not all_closed(paired_rest(), compress)


def test_coupling_lost_over_a_vein_mid_ramp_is_never_judged_compressible():
    forces = ramp()
    # From frame 8 the right vein's columns are in shadow: the vein vanishes there.
    right = np.where(np.arange(forces.size) < 8, 12.0 * np.clip(1 - forces / 40.0, 0, 1), np.nan)

    def coupled(k):
        columns = np.ones(256, bool)
        if k >= 8:
            columns[170:215] = False
        return columns
    compress = frames(forces, {LEFT: healthy(forces, 4.0), RIGHT: right}, coupled=coupled)
    result = site_verdict(paired_rest(), compress, paired_rest(), MAX_FORCE)
    left, right_verdict = result.veins
    assert left.verdict == COMPRESSIBLE
    assert right_verdict.verdict == INCONCLUSIVE and "poor coupling" in right_verdict.reason
    assert result.verdict == INCONCLUSIVE
    # Even a vein that had shrunk to a sliver before the shadow came is not called closed.
    sliver = np.where(np.arange(forces.size) < 8, 2.0, np.nan)
    compress = frames(forces, {LEFT: healthy(forces, 4.0), RIGHT: sliver}, coupled=coupled)
    assert site_verdict(paired_rest(), compress, paired_rest(), MAX_FORCE).veins[1].verdict != COMPRESSIBLE


def test_a_vein_in_shadow_at_rest_is_inconclusive_poor_coupling():
    def coupled(k):
        columns = np.ones(256, bool)
        columns[60:85] = False
        return columns
    at_rest = frames([REST_FORCE] * 8, {LEFT: np.full(8, REST_AREA), RIGHT: np.full(8, 12.0)},
                     coupled=coupled)
    forces = ramp()
    compress = frames(forces, {LEFT: healthy(forces, 4.0), RIGHT: healthy(forces, 6.0, 12.0)},
                      coupled=coupled)
    result = site_verdict(at_rest, compress, at_rest, MAX_FORCE)
    assert result.veins[0].verdict == INCONCLUSIVE and "poor coupling" in result.veins[0].reason
    assert result.veins[1].verdict == COMPRESSIBLE


def test_a_vein_that_shrinks_to_a_sliver_and_vanishes_in_good_view_has_closed():
    forces = ramp()
    areas = healthy(forces, 4.0)
    vanishing = np.where(areas > 0.15 * REST_AREA, areas, np.nan)  # never reported closed
    compress = frames(forces, {LEFT: vanishing, RIGHT: healthy(forces, 6.0, 12.0)})
    result = site_verdict(paired_rest(), compress, paired_rest(), MAX_FORCE)
    assert result.veins[0].verdict == COMPRESSIBLE
    # ... but one that vanishes while still large was lost, not closed.
    lost = np.where(np.arange(forces.size) < 4, REST_AREA, np.nan)
    compress = frames(forces, {LEFT: lost, RIGHT: healthy(forces, 6.0, 12.0)})
    assert site_verdict(paired_rest(), compress, paired_rest(), MAX_FORCE).veins[0].verdict == INCONCLUSIVE


def test_only_the_artery_seen_is_inconclusive():
    at_rest = frames([REST_FORCE] * 8, {})
    result = site_verdict(at_rest, frames(ramp(), {}), at_rest, MAX_FORCE)
    assert result.verdict == INCONCLUSIVE and result.reason.startswith("only the artery seen")
    no_artery = frames([REST_FORCE] * 8, {}, artery=None)
    assert site_verdict(no_artery, frames(ramp(), {}, artery=None), no_artery,
                        MAX_FORCE).reason == "vein not seen at rest"


def test_a_patient_who_moves_under_the_probe_makes_the_site_inconclusive():
    forces = ramp()
    # Mid-ramp every vessel slides 20 columns (2.9 mm) across the image: the veins seem to close.
    shifted = frames(forces, {LEFT: healthy(forces, 4.0), RIGHT: healthy(forces, 6.0, 12.0)},
                     shift=20.0)
    result = site_verdict(paired_rest(), shifted, paired_rest(), MAX_FORCE)
    assert result.verdict == INCONCLUSIVE and "patient moved" in result.reason
    assert all(v.verdict == INCONCLUSIVE for v in result.veins)


def test_veins_that_stay_shifted_without_an_artery_in_view_make_the_site_inconclusive():
    forces = ramp()
    at_rest = frames([REST_FORCE] * 8, {LEFT: np.full(8, REST_AREA), RIGHT: np.full(8, 12.0)},
                     artery=None)
    shifted = frames(forces, {LEFT: np.full(forces.size, REST_AREA), RIGHT: np.full(forces.size, 12.0)},
                     artery=None, shift=20.0)
    result = site_verdict(at_rest, shifted, at_rest, MAX_FORCE)
    assert result.verdict == INCONCLUSIVE
    assert result.reason.startswith("patient moved (every vein moved across the image")


def test_one_stray_sliver_as_the_lumen_closes_is_not_a_patient_who_moved():
    """The short exam's healthy site (a log of 2026-12-24): as the vein closed at 3.9 N the
    segmenter saw, for one frame, only a 1.8 mm² sliver 18.5 columns (2.7 mm) to the side and
    16 rows deeper; the site was judged 'patient moved' instead of compressible."""
    forces = ramp()
    centre = 127.5
    at_rest = frames([REST_FORCE] * 8, {centre: np.full(8, REST_AREA)}, artery=None)
    compress = frames(forces, {centre: healthy(forces, 4.0)}, artery=None)
    first_closed = next(k for k, o in enumerate(compress) if o.state == "closed")
    stray = VeinSighting((76.0, centre + 18.5), 1.8, "sliver")
    compress[first_closed + 1] = dataclasses.replace(
        compress[first_closed + 1], found=True, area_mm2=1.8, state="sliver", veins=(stray,))
    result = site_verdict(at_rest, compress, at_rest, MAX_FORCE)
    assert result.verdict == COMPRESSIBLE, result.reason
    # The same stray seen as an open vein in three frames in a row is a motion.
    moved = list(compress)
    for k in range(first_closed + 1, first_closed + 4):
        moved[k] = dataclasses.replace(moved[k], found=True, area_mm2=12.0, state="open",
                                       veins=(VeinSighting((60.0, centre + 18.5), 12.0, "open"),))
    assert site_verdict(at_rest, moved, at_rest, MAX_FORCE).reason.startswith("patient moved")


def test_the_site_figures_are_those_of_the_vein_that_set_the_verdict_held_once():
    """SiteVerdict holds no copy of a vein's lumen figures: they are read from the vein that set
    its verdict (before, site_verdict copied them into fields of its own: VeinVerdict's
    duplicates)."""
    forces = ramp()
    compress = frames(forces, {LEFT: healthy(forces, 4.0), RIGHT: np.full(forces.size, 11.0)})
    result = site_verdict(paired_rest(), compress, paired_rest(), MAX_FORCE)
    assert result.veins[result.deciding].vein == "v2"
    record = result.to_dict()
    for name in SiteVerdict.FIGURES:
        assert record[name] == record["veins"][1][name] == getattr(result, name)
        assert name not in {f.name for f in dataclasses.fields(SiteVerdict)}
    assert list(record) == ["verdict", "reason", "rest_area_mm2", "min_area_mm2",
                            "compression_ratio", "closing_force_n", "max_force_n", "frames_found",
                            "frames", "veins"]
    # A verdict of the site as a whole (too few frames under compression) has no such figures.
    whole = site_verdict(paired_rest(), compress[:2], paired_rest(), MAX_FORCE)
    assert whole.verdict == INCONCLUSIVE and whole.deciding is None
    assert whole.to_dict()["compression_ratio"] is None and len(whole.veins) == 2
