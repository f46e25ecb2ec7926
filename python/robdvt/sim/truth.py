"""Ground truth of an exam's sites on the phantom it examined: for every site and every vein in
its image, thrombosed or not and the compressibility to expect, matched to the veins the exam's
report lists (`robdvt phantom truth`; the benchmarks score against it).

Per site the probe is placed where the report says it rested (position_b, probe_quaternion: the
median of its rest frames) and pressed, quasi-statically, to the exam's rest force and to its
maximum force (robdvt._core.UltrasoundSimulator.place_probe). At rest every vessel whose centre
line crosses the image plane inside the image is in view; its expected compression ratio is
1 − (section area at the maximum force) / (section area at rest), its expected verdict that
ratio's category (sim/compressibility.py). A vessel is the report's vein whose rest centroid
(position_b) is nearest to its rest centre, within MATCH_DISTANCE, each matched once (nearest
pairs first): a report vein matched to the artery counts in artery_reported_as_vein, one matched
to nothing in false_veins; a phantom vein matched to none has vein None (missed).

Output (truth JSON): {"phantom", "report", "sites": [{"index", "s", "veins": [{"vein",
"phantom_vein", "thrombosed", "partial", "compliance", "residual_open", "expected_verdict",
"expected_compression_ratio", "coupled", "position_b", "match_distance_mm"}], "artery":
{"in_view", "position_b", "reported_as": vein id or None}, "false_veins": [ids]}],
"artery_reported_as_vein", "false_veins", "missed_veins"}.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from robdvt import _core
from robdvt.geometry import quaternion_to_matrix
from robdvt.sim.compressibility import PARTIALLY_COMPRESSIBLE, category_of_ratio

MATCH_DISTANCE = 0.005  # m between a report vein's rest centroid and a vessel's rest centre


def _pose(site: dict) -> tuple[np.ndarray, np.ndarray] | None:
    if site.get("position_b") is None or site.get("probe_quaternion") is None:
        return None
    return np.asarray(site["position_b"], dtype=float), np.asarray(site["probe_quaternion"], dtype=float)


def _frame_at(simulator: _core.UltrasoundSimulator, pose, force: float) -> dict:
    position, quaternion = pose
    rotation = quaternion_to_matrix(quaternion)
    placed = simulator.place_probe(position, rotation[:, 2], rotation[:, 0], force)
    return simulator.simulate(*placed)


def _in_view(vessel: dict, geometry: _core.UltrasoundGeometry) -> bool:
    row, col = vessel["center_px"]
    return bool(vessel["present"] and 0 <= row <= geometry.height - 1 and 0 <= col <= geometry.width - 1)


def site_truth(simulator: _core.UltrasoundSimulator, site: dict, rest_force: float,
               max_force: float) -> dict:
    """The truth of one report site (module docstring)."""
    record = {"index": site["index"], "s": site.get("s"), "veins": [], "artery": None,
              "false_veins": []}
    pose = _pose(site)
    if pose is None:
        record["false_veins"] = [v["vein"] for v in site.get("veins", [])]
        return record
    rest = _frame_at(simulator, pose, rest_force)
    pressed = _frame_at(simulator, pose, max_force)
    geometry = simulator.geometry
    vessels = []
    for k, vein in enumerate(rest["veins"]):
        if not _in_view(vein, geometry):
            continue
        squeezed = pressed["veins"][k]
        ratio = (float(np.clip(1.0 - squeezed["area"] / vein["rest_area"], 0.0, 1.0))
                 if vein["rest_area"] > 0 and squeezed["present"] else None)
        expected = category_of_ratio(ratio) if ratio is not None else None
        vessels.append(("vein", {
            "vein": None, "phantom_vein": vein["id"], "thrombosed": bool(vein["thrombosed"]),
            "partial": bool(vein["thrombosed"] and expected == PARTIALLY_COMPRESSIBLE),
            "compliance": vein["compliance"] if vein["thrombosed"] else None,
            "residual_open": vein["residual_open"] if vein["thrombosed"] else None,
            "expected_verdict": expected, "expected_compression_ratio": ratio,
            "coupled": vein["coupled"], "position_b": np.asarray(vein["center_b"]).tolist(),
            "match_distance_mm": None}))
    artery = rest["artery"]
    artery_record = {"in_view": _in_view(artery, geometry),
                     "position_b": np.asarray(artery["center_b"]).tolist(), "reported_as": None}
    if artery_record["in_view"]:
        vessels.append(("artery", artery_record))
    reported = [v for v in site.get("veins", []) if v.get("position_b") is not None]
    pairs = sorted((float(np.linalg.norm(np.subtract(v["position_b"], vessel["position_b"]))), i, j)
                   for i, v in enumerate(reported) for j, (_, vessel) in enumerate(vessels))
    used_report, used_vessel = set(), set()
    for distance, i, j in pairs:
        if distance > MATCH_DISTANCE or i in used_report or j in used_vessel:
            continue
        used_report.add(i)
        used_vessel.add(j)
        kind, vessel = vessels[j]
        if kind == "artery":
            vessel["reported_as"] = reported[i]["vein"]
        else:
            vessel["vein"] = reported[i]["vein"]
            vessel["match_distance_mm"] = distance * 1e3
    record["veins"] = [vessel for kind, vessel in vessels if kind == "vein"]
    record["artery"] = artery_record
    record["false_veins"] = [v["vein"] for i, v in enumerate(reported) if i not in used_report]
    return record


def exam_truth(phantom_path: Path, report: dict) -> dict:
    """The truth of every site of `report` (a report.json dict) on the phantom at phantom_path."""
    phantom = _core.Phantom.from_file(str(phantom_path))
    simulator = _core.UltrasoundSimulator(phantom)
    settings = report.get("compression") or {}
    rest_force = float(settings.get("rest_force", 2.0))
    max_force = float(settings.get("max_force", 12.0))
    sites = [site_truth(simulator, site, rest_force, max_force) for site in report["sites"]]
    return {
        "phantom": str(phantom_path),
        "report_phantom": report.get("phantom"),
        "sites": sites,
        "artery_reported_as_vein": sum(site["artery"] is not None
                                       and site["artery"]["reported_as"] is not None
                                       for site in sites),
        "false_veins": sum(len(site["false_veins"]) for site in sites),
        "missed_veins": sum(vein["vein"] is None for site in sites for vein in site["veins"]),
    }


def write_truth(phantom_path: Path, report_path: Path, out: Path) -> dict:
    """`robdvt phantom truth`: reads the report, writes the truth JSON; returns it."""
    if not Path(phantom_path).is_file():
        raise FileNotFoundError(f"--phantom {phantom_path}: phantom spec not found")
    if not Path(report_path).is_file():
        raise FileNotFoundError(f"--report {report_path}: report not found")
    try:
        report = json.loads(Path(report_path).read_text())
    except json.JSONDecodeError as error:
        raise ValueError(f"--report {report_path}: not JSON ({error})") from error
    if not isinstance(report, dict) or not isinstance(report.get("sites"), list):
        raise ValueError(  # noqa: TRY004 (bad input in a file: exit 2, as every ValueError)
            f"--report {report_path}: field 'sites': expected a list of sites "
            "(a report.json of robdvt exam or robdvt report)")
    for i, site in enumerate(report["sites"]):
        if not isinstance(site, dict) or "index" not in site or not isinstance(site.get("veins"), list):
            raise ValueError(f"--report {report_path}: field 'sites[{i}]': expected a site with "
                             "'index' and 'veins' (a report of this version of robdvt)")
    truth = exam_truth(phantom_path, report)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(truth, indent=2) + "\n")
    return truth
