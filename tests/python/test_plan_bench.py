"""robdvt bench plan's pieces with known answers: the table row of a run's metrics and the target
check, and its phantoms (a stream of their own, reproducible, none a UNet training seed)."""

from __future__ import annotations

from robdvt.bench import plan as bench


def metrics(fine_max: float = 1.2, to_vein: float = 0.6, outcome: str = "completed") -> dict:
    return {
        "outcome": outcome, "fault": None,
        "deviation": {"coarse": {"mean_mm": 2.5, "std_mm": 1.0, "max_mm": 4.0},
                      "fine": {"mean_mm": 0.4, "std_mm": 0.3, "max_mm": fine_max}},
        "path_to_vein": {"coarse": {"max_mm": 3.0},
                         "fine": {"max_mm": to_vein, "vertical": {"max_mm": 4.0},
                                  "axis": {"max_mm": 0.3}}},
        "timing": {"total_s": 240.0},
        "controller": {"late_ticks": 2, "ticks": 240000},
        "planning_sweeps": [{"lost_mm": [[90.0, 150.0]]}, {"lost_mm": []}],
    }


def test_a_row_has_the_figures_and_meets_the_targets():
    row = bench.phantom_row("default", metrics())
    assert row["deviation_coarse_mean_mm"] == 2.5 and row["deviation_fine_max_mm"] == 1.2
    assert row["path_to_vein_fine_max_mm"] == 0.6 and row["path_to_vein_coarse_max_mm"] == 3.0
    assert row["path_to_vein_fine_axis_max_mm"] == 0.3
    assert row["path_to_vein_fine_vertical_max_mm"] == 4.0
    assert row["path_to_vein_coarse_axis_max_mm"] is None
    assert row["late_ticks"] == 2 and row["wall_s"] == 240.0 and row["planning_sweeps"] == 2
    assert row["meets_targets"] and row["missed_targets"] == []


def test_a_row_over_a_bound_or_without_a_figure_misses_the_targets():
    row = bench.phantom_row("random_00", metrics(fine_max=1.71, to_vein=1.0))
    assert row["missed_targets"] == ["deviation.fine.max_mm"] and not row["meets_targets"]
    failed = {"outcome": "bad_input", "fault": {"message": "no red (start) sticker"}}
    row = bench.phantom_row("random_01", failed)
    assert row["fault"] == "no red (start) sticker" and row["deviation_fine_mean_mm"] is None
    assert row["planning_sweeps"] == 0
    assert len(row["missed_targets"]) == len(bench.TARGETS) and not row["meets_targets"]
