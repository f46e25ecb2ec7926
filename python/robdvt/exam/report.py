"""The exam report, rebuilt from the exam's LCM log alone: DIR/report.json and a self-contained
DIR/report.html (every image embedded, the arm map an inline SVG) that a clinician-researcher
reads without the code.

    build_report(log, out)   reads the log (exam/recording.py), recomputes every site's verdict
                             per vein from its observations (exam/compression.py: verdict_of),
                             draws the figures and writes both files; returns the report dict

report.json: {"phantom", "mode", "style", "path", "compression" (rest_force, max_force, …),
"outcome", "sites": [{"index", "s", "position_b", "probe_quaternion", "placement_error_mm",
"verdict" (the worst of its veins'), "reason", "rest_area_mm2", "min_area_mm2",
"compression_ratio", "closing_force_n" (of the vein that set the verdict), "max_force_n",
"frames_found", "frames", "attempts", "vouched", "not_vouched_because", "veins": [{"vein",
"verdict", "reason", "compression_ratio", "rest_area_mm2", "min_area_mm2", "closing_force_n",
"max_force_n", "frames_found", "frames", "centroid_px", "position_b", "coupling"}]}],
"summary": {"suspected_dvt", "non_compressible_sites", "partially_compressible_sites",
"inconclusive_sites", "unvouched_sites", "vouched", "veins", "text"}, "timing": {...},
"controller": {"late_ticks", "ticks", "tick_compute_us", "faults"}, "log": {...,
"rejected_records": {channel: count}, "rejections": [...], "digest": {"file", "status",
"problems", "missing_sites"}}}. compression_ratio = 1 − min/rest area; a site's veins are v1, v2,
… left to right in its image (exam/verdict.py).

A site is vouched for when no record the logger received during it (between its first and last
event, or next to one of them) was dropped as undecodable or out of range, and, when the exam
wrote a digest beside its log (exam/recording.py), the site's recomputed digest equals the
exam's, as does its run 0 exam_start (the settings every verdict uses). summary.vouched: every
site is, no site of the digest is missing from the log and every run's events match it. A log
without a digest (an exam recorded before digests) says "no digest" and is vouched for by its
decoding alone.
"""

from __future__ import annotations

import base64
import bisect
import html
import io
import json
import math
from pathlib import Path

import numpy as np

from robdvt import _core
from robdvt.exam.compression import verdict_of
from robdvt.exam.recording import DigestCheck, ExamLog, check_digest, read_exam_log, us_frames
from robdvt.exam.sites import site_series
from robdvt.exam.verdict import (
    CENTRE_COLUMN,
    COMPRESSIBLE,
    INCONCLUSIVE,
    NON_COMPRESSIBLE,
    PARTIALLY_COMPRESSIBLE,
    VeinTrack,
    match,
)
from robdvt.runtime.files import write_atomically

VERDICT_COLOURS = {COMPRESSIBLE: "#2e7d32", PARTIALLY_COMPRESSIBLE: "#ef6c00",
                   NON_COMPRESSIBLE: "#c62828", INCONCLUSIVE: "#9e9e9e"}
SUSPECTED = (NON_COMPRESSIBLE, PARTIALLY_COMPRESSIBLE)  # a vein with a suspected thrombus
SHIPPED_SEGMENTER = Path(__file__).resolve().parents[3] / "models" / "segmentation" / "unet.pt"


def _site_records(log: ExamLog, max_force: float) -> list[dict]:
    sites = []
    starts = {e.site: e for e in log.events if e.event == "site_start"}  # the last attempt's
    for event in log.events:  # a site whose site_start was dropped from a damaged log
        if event.site >= 0 and event.site not in starts:
            starts[event.site] = event
    for index, start in sorted(starts.items()):
        verdict = verdict_of(log.observations, log.events, index, max_force)
        rest, _, _ = site_series(log.observations, log.events, index)
        position = (np.median([o.position for o in rest], axis=0).tolist() if rest else None)
        quaternion = None
        if rest:
            mean = np.median([o.orientation for o in rest], axis=0)
            quaternion = (mean / np.linalg.norm(mean)).tolist()
        finished = any(e.event == "site_end" and e.site == index and e.run == start.run
                       for e in log.events)
        attempts = sum(e.event == "site_start" and e.site == index for e in log.events)
        record = {"index": index, "s": start.s, "position_b": position,
                  "probe_quaternion": quaternion, **verdict.to_dict(), "attempts": attempts}
        if not finished:
            stopped = "the exam stopped during this site"
            record.update(verdict=INCONCLUSIVE, reason=stopped)
            for vein in record["veins"]:
                vein.update(verdict=INCONCLUSIVE, reason=stopped)
        sites.append(record)
    return sites


def _placement_error_mm(model: _core.PathModel | None, site: dict) -> float | None:
    """mm of arc length between the planned site and where the probe rested (its closest path
    point): what the clinician placed by hand in the assisted mode, ~0 for the robot."""
    if model is None or site["position_b"] is None:
        return None
    s_rest = float(np.asarray(model.closest_s(np.asarray(site["position_b"]), site["s"], 0.2)))
    return abs(s_rest - site["s"]) * model.path_length * 1e3


def _rejections_by_site(log: ExamLog) -> dict[int, list[str]]:
    """The reasons of the dropped records, by the sites they may belong to: those of the exam
    events the logger received last before and first after each (both, between two sites)."""
    events = sorted(log.events, key=lambda e: e.logged)
    times = [e.logged for e in events]
    by_site: dict[int, list[str]] = {}
    for rejected in log.rejected:
        after = bisect.bisect_right(times, rejected.logged)
        neighbours = events[max(after - 1, 0):after + 1]
        for site in sorted({e.site for e in neighbours if e.site >= 0}):
            by_site.setdefault(site, []).append(f"{rejected.channel}: {rejected.reason}")
    return by_site


def _vouch(sites: list[dict], log: ExamLog, digest: DigestCheck) -> list[int]:
    """Marks each site vouched for or not, and why; returns the sites whose records were
    dropped."""
    by_site = _rejections_by_site(log)
    for site in sites:
        reasons = [*by_site.get(site["index"], []), *digest.every_site,
                   *digest.sites.get(site["index"], [])]
        site["vouched"] = not reasons
        site["not_vouched_because"] = reasons[:5]
    return [site["index"] for site in sites if site["index"] in by_site]


def _plural(indices: list[int]) -> str:
    return f"{'s' if len(indices) > 1 else ''} {', '.join(str(i) for i in indices)}"


def _vouching_text(sites: list[dict], digest: DigestCheck, dropped: list[int]) -> str:
    differing = [s["index"] for s in sites if not s["vouched"] and s["index"] not in dropped]
    text = ""
    if dropped:
        text += (f" The log is damaged: records of site{_plural(dropped)} were dropped, so "
                 "their verdicts cannot be vouched for.")
    if differing:
        text += (f" The log does not hold what the exam judged on at site{_plural(differing)} "
                 f"({'; '.join(digest.every_site) or 'the records differ from its digest'}): "
                 f"{'their verdicts' if len(differing) > 1 else 'its verdict'} cannot be "
                 "vouched for.")
    if digest.missing_sites:
        text += (f" Site{_plural(digest.missing_sites)} of the exam's digest "
                 f"{'are' if len(digest.missing_sites) > 1 else 'is'} missing from the log.")
    if digest.problems:
        text += f" The log differs from the exam's digest: {'; '.join(digest.problems)}."
    if digest.status == "none":
        text += " No digest: the log's records could not be checked against the exam's."
    return text


def _summary(sites: list[dict], outcome: str, digest: DigestCheck, dropped: list[int]) -> dict:
    non_compressible = [s["index"] for s in sites if s["verdict"] == NON_COMPRESSIBLE]
    partial = [s["index"] for s in sites if s["verdict"] == PARTIALLY_COMPRESSIBLE]
    inconclusive = [s["index"] for s in sites if s["verdict"] == INCONCLUSIVE]
    compressible = len(sites) - len(non_compressible) - len(partial) - len(inconclusive)
    veins = [(s["index"], v) for s in sites for v in s["veins"]]
    suspected = [f"site {index} {v['vein']} ({v['verdict']}"
                 + (f", compression {v['compression_ratio']:.2f}" if v["compression_ratio"] is not None
                    else "") + ")"
                 for index, v in veins if v["verdict"] in SUSPECTED]
    if suspected:
        text = "Suspected DVT: a vein did not compress fully at " + "; ".join(suspected) + "."
    else:
        text = "No suspected DVT: every vein compressed at every conclusive site."
    text += (f" Sites: {compressible} compressible, {len(partial)} partially compressible, "
             f"{len(non_compressible)} non-compressible, {len(inconclusive)} inconclusive of "
             f"{len(sites)}; {len(veins)} veins judged.")
    if outcome != "completed":
        text += " The exam did not finish: the sites after the last one listed were not tested."
    unvouched = sorted({s["index"] for s in sites if not s["vouched"]} | set(digest.missing_sites))
    text += _vouching_text(sites, digest, dropped)
    counts = {verdict: sum(v["verdict"] == verdict for _, v in veins) for verdict in VERDICT_COLOURS}
    return {"suspected_dvt": bool(non_compressible or partial),
            "non_compressible_sites": non_compressible, "partially_compressible_sites": partial,
            "inconclusive_sites": inconclusive, "unvouched_sites": unvouched,
            "vouched": not unvouched and not digest.problems, "veins": counts, "text": text}


def _controller_record(log: ExamLog) -> dict:
    compute = log.tick_compute_us
    return {
        "late_ticks": log.late_ticks,
        "ticks": log.ticks,
        "tick_compute_us": ({"p50": float(np.percentile(compute, 50)),
                             "p99": float(np.percentile(compute, 99)),
                             "max": float(compute.max())} if compute.size else None),
        "faults": _core.fault_names(log.fault_union),
    }


def _runs(log: ExamLog) -> list[dict]:
    """Each run of the exam (a resumed exam has several): robot time, wall time, outcome."""
    runs = []
    for run in sorted({e.run for e in log.events}):
        events = [e for e in log.events if e.run == run]
        end = next((e for e in events if e.event == "exam_end"), None)
        wall = end.detail.get("wall_time_s") if end else None
        runs.append({"robot_time_s": events[-1].t - events[0].t,
                     "wall_time_s": wall if isinstance(wall, (int, float)) and math.isfinite(wall)
                     else None,
                     "outcome": end.detail.get("outcome", "stopped") if end else "stopped",
                     "failure": end.detail.get("failure") if end
                     else "the log ends before this run did"})
    return runs


def _max_force(log: ExamLog) -> float:
    """The exam's maximum compression force from its exam_start; ValueError if it has none."""
    try:
        max_force = float(log.first("exam_start").detail["compression"]["max_force"])
    except (KeyError, TypeError, ValueError) as error:
        raise ValueError(f"{log.path}: exam_start has no number 'compression.max_force' "
                         f"({type(error).__name__}: {error})") from error
    if not 0.0 < max_force < float("inf"):
        raise ValueError(f"{log.path}: exam_start 'compression.max_force' is {max_force:g}, "
                         "expected a positive force")
    return max_force


def build_report(log_path: Path, out: Path) -> dict:
    """Reads the log, writes out/report.json and out/report.html; returns the report."""
    log = read_exam_log(log_path)
    report = report_of(log)
    html_page = _html(report, log, log.first("exam_start").detail)
    out.mkdir(parents=True, exist_ok=True)
    write_atomically(out / "report.json", json.dumps(report, indent=2) + "\n")
    write_atomically(out / "report.html", html_page)
    return report


def report_of(log: ExamLog) -> dict:
    """The report's content (report.json) from a log read by read_exam_log."""
    detail = log.first("exam_start").detail
    path_event = log.first("path")
    max_force = _max_force(log)
    runs = _runs(log)
    sites = _site_records(log, max_force)
    model = log.path_models.get(path_event.detail["model_id"]) if path_event else None
    for site in sites:
        site["placement_error_mm"] = _placement_error_mm(model, site)
    digest = check_digest(log)
    dropped = _vouch(sites, log, digest)
    rejected_counts: dict[str, int] = {}
    for rejected in log.rejected:
        rejected_counts[rejected.channel] = rejected_counts.get(rejected.channel, 0) + 1
    robot_seconds = sum(run["robot_time_s"] for run in runs)
    walls = [run["wall_time_s"] for run in runs]
    report = {
        "phantom": detail.get("phantom"),
        "mode": detail.get("mode"),
        "style": detail.get("style", "expert") if detail.get("mode") == "assisted" else None,
        "path": path_event.detail if path_event else None,
        "compression": detail["compression"],
        "outcome": runs[-1]["outcome"],
        "failure": runs[-1]["failure"],
        "sites": sites,
        "summary": _summary(sites, runs[-1]["outcome"], digest, dropped),
        "timing": {"robot_time_s": robot_seconds,
                   "wall_time_s": None if None in walls else sum(walls),
                   "per_site_s": robot_seconds / len(sites) if sites else None,
                   "sites_planned": detail.get("sites"), "runs": runs},
        "controller": _controller_record(log),
        "log": {"file": str(log.path), "truncated": log.truncated,
                "observations": len(log.observations), "us_frames": log.us_frame_count,
                "rejected_records": rejected_counts,
                "rejections": [{"channel": r.channel, "logged_s": r.logged, "reason": r.reason}
                               for r in log.rejected[:20]],
                "digest": digest.to_dict()},
    }
    return report


# ------------------------------------------------------------------------------------ figures
def _png(figure) -> str:
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100)
    plt.close(figure)
    return base64.b64encode(buffer.getvalue()).decode()


def arm_map_svg(report: dict, phantom: _core.Phantom, log: ExamLog | None = None) -> str:
    """The arm seen from above (B y across, B x up, mm) with the path, every site and, beside
    it, every vein of the site where the exam saw it at rest, coloured by its verdict: an inline
    SVG, each vein a <circle data-vein="site-I-vN"> with its verdict in a <title>."""
    t = np.linspace(0.0, 1.0, 120)
    axis = phantom.arm_axis_point(t)
    tangent = np.gradient(axis, axis=0)
    across = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    across /= np.linalg.norm(across, axis=1, keepdims=True)
    radius = phantom.arm_radius(t)[:, None]
    outline = np.vstack([axis[:, :2] + radius * across, (axis[:, :2] - radius * across)[::-1]]) * 1e3
    points = [outline]
    paths = []
    if log is not None:
        for model in log.path_models.values():
            paths.append(np.asarray(model.position(np.linspace(0, 1, 200)))[:, :2] * 1e3)
            points.append(paths[-1])
    everything = np.vstack(points)
    lo, hi = everything.min(axis=0) - 12.0, everything.max(axis=0) + 12.0  # x, y mm
    scale = 3.0  # px per mm
    width, height = (hi[1] - lo[1]) * scale, (hi[0] - lo[0]) * scale

    def xy(p_mm) -> tuple[float, float]:  # (x, y) in B, mm → SVG (B y right, B x up)
        return (p_mm[1] - lo[1]) * scale, (hi[0] - p_mm[0]) * scale

    parts = [(f'<svg xmlns="http://www.w3.org/2000/svg" class="arm-map" width="{width:.0f}" '
              f'height="{height:.0f}" viewBox="0 0 {width:.0f} {height:.0f}">'),
             '<polygon points="' + " ".join("{:.1f},{:.1f}".format(*xy(p)) for p in outline)
             + '" fill="#f3e0cf" stroke="#b08060"/>']
    for path in paths:
        parts.append('<polyline points="' + " ".join("{:.1f},{:.1f}".format(*xy(p)) for p in path)
                     + '" fill="none" stroke="#1565c0" stroke-width="1.2"/>')
    for site in report["sites"]:
        if site["position_b"] is None:
            continue
        cx, cy = xy(np.asarray(site["position_b"][:2]) * 1e3)
        colour = VERDICT_COLOURS[site["verdict"]]
        parts.append(f'<g data-site="{site["index"]}"><circle cx="{cx:.1f}" cy="{cy:.1f}" r="5" '
                     f'fill="{colour}" stroke="black" stroke-width="0.6"><title>site '
                     f'{site["index"]}: {html.escape(site["verdict"])}</title></circle>'
                     f'<text x="{cx - 3:.1f}" y="{cy - 8:.1f}" font-size="8">{site["index"]}</text>')
        for vein in site["veins"]:
            where = vein["position_b"] if vein["position_b"] is not None else site["position_b"]
            vx, vy = xy(np.asarray(where[:2]) * 1e3)
            ratio = ("" if vein["compression_ratio"] is None
                     else f", compression {vein['compression_ratio']:.2f}")
            parts.append(f'<circle data-vein="site-{site["index"]}-{vein["vein"]}" cx="{vx:.1f}" '
                         f'cy="{vy:.1f}" r="2.6" fill="{VERDICT_COLOURS[vein["verdict"]]}" '
                         f'stroke="white" stroke-width="0.5"><title>site {site["index"]} '
                         f'{vein["vein"]}: {html.escape(vein["verdict"])}{ratio} — '
                         f'{html.escape(vein["reason"])}</title></circle>')
        parts.append("</g>")
    legend_y = 14
    for verdict, colour in VERDICT_COLOURS.items():
        parts.append(f'<circle cx="10" cy="{legend_y}" r="4" fill="{colour}"/><text x="18" '
                     f'y="{legend_y + 3}" font-size="10">{verdict}</text>')
        legend_y += 14
    parts.append("</svg>")
    return "".join(parts)


def _ratios(report: dict) -> str:
    import matplotlib.pyplot as plt

    figure, ratio = plt.subplots(figsize=(10, 2.8))
    labels, values, colours = [], [], []
    for site in report["sites"]:
        for vein in site["veins"]:
            labels.append(f"{site['index']}·{vein['vein']}")
            values.append(vein["compression_ratio"] or 0.0)
            colours.append(VERDICT_COLOURS[vein["verdict"]])
    ratio.bar(labels, values, color=colours)
    ratio.set_ylim(0, 1.05)
    ratio.set_ylabel("compression\n(1 − min/rest area)")
    ratio.set_xlabel("site · vein (along the path; veins left to right in the image)")
    ratio.tick_params(axis="x", labelsize=6, rotation=90)
    figure.tight_layout()
    return _png(figure)


def _force_trace(report: dict, log: ExamLog) -> str:
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(10, 3.2))
    status = log.status
    if status:
        t0 = status["t"][0]
        axis.plot(status["t"] - t0, status["f"], lw=0.7, label="measured force f")
        axis.plot(status["t"] - t0, status["f_d"], "k--", lw=0.7, label="desired f_d")
        for site in report["sites"]:
            marks = {e.event: e.t for e in log.events if e.site == site["index"]}
            if "compress" in marks and "release" in marks:
                axis.axvspan(marks["compress"] - t0, marks["release"] - t0, alpha=0.18,
                             color=VERDICT_COLOURS[site["verdict"]])
    axis.set_xlabel("robot time (s)")
    axis.set_ylabel("contact force (N)")
    axis.set_title("Force through the exam (compressions shaded by verdict)")
    axis.legend(loc="upper right", fontsize=8)
    figure.tight_layout()
    return _png(figure)


def _site_figure(site: dict, log: ExamLog, frames: dict, segmenter) -> str:
    import matplotlib.pyplot as plt

    from robdvt.segmentation.segmenter import check_geometry

    rest, compress, release = site_series(log.observations, log.events, site["index"])
    figure, axes = plt.subplots(1, 3, figsize=(10, 3.1), gridspec_kw={"width_ratios": [1, 1, 1.3]})
    for axis, observation, title in ((axes[0], _rest_frame(rest), "at rest"),
                                     (axes[1], _compressed_frame(compress), "most compressed")):
        axis.axis("off")
        frame = frames.get(observation.frame_index) if observation else None
        if frame is None:
            axis.set_title(f"{title}: no frame")
            continue
        axis.imshow(frame.image, cmap="gray", vmin=0, vmax=255, aspect="auto")
        try:
            check_geometry(frame.geometry, segmenter.geometry, f"US frame {frame.index}")
        except ValueError:
            axis.set_title(f"{title} ({observation.force:.1f} N; no outline: other geometry)",
                           fontsize=9)
            continue
        result = segmenter.segment(frame.image, frame.geometry)
        for vein in result.veins:
            axis.contour(vein.mask, levels=[0.5], colors=["#ffd600"], linewidths=1.0)
        if result.artery is not None:
            axis.contour(result.artery.mask, levels=[0.5], colors=["#e53935"], linewidths=1.0)
        axis.set_title(f"{title} ({observation.force:.1f} N)", fontsize=9)
    markers = {"rest": "o", "compression": "^", "release": "s"}
    for vein in site["veins"]:
        track = VeinTrack(vein["vein"], (vein["centroid_px"] or (0.0, CENTRE_COLUMN))[1],
                          vein["rest_area_mm2"] or 0.0, (0.0, 0.0), (0.0, 0.0, 0.0))
        colour = VERDICT_COLOURS[vein["verdict"]]
        for series, label in ((rest, "rest"), (compress, "compression"), (release, "release")):
            seen = [(o.force, sighting.area_mm2) for o in series
                    if (sighting := match(o, [track])[0]) is not None]
            if seen:
                forces, areas = zip(*seen)
                axes[2].scatter(forces, areas, s=12, marker=markers[label], color=colour,
                                label=f"{vein['vein']} {label}")
    axes[2].set_xlabel("contact force (N)")
    axes[2].set_ylabel("lumen area (mm²)")
    axes[2].legend(fontsize=6, ncol=2)
    axes[2].set_title(f"{site['verdict']}: {site['reason']}", fontsize=8,
                      color=VERDICT_COLOURS[site["verdict"]])
    figure.tight_layout()
    return _png(figure)


def _rest_frame(rest):
    found = [o for o in rest if o.found]
    if not found:
        return None
    median = np.median([o.area_mm2 for o in found])
    return min(found, key=lambda o: abs(o.area_mm2 - median))


def _compressed_frame(compress):
    return max(compress, key=lambda o: o.force) if compress else None


def _html(report: dict, log: ExamLog, detail: dict) -> str:
    import matplotlib

    matplotlib.use("Agg")
    from robdvt.segmentation.segmenter import Segmenter

    phantom = _core.Phantom.from_yaml(detail["phantom_yaml"], "exam log")
    wanted = set()
    for site in report["sites"]:
        rest, compress, _ = site_series(log.observations, log.events, site["index"])
        for observation in (_rest_frame(rest), _compressed_frame(compress)):
            if observation is not None:
                wanted.add(observation.frame_index)
    frames = us_frames(log.path, wanted)
    segmenter = Segmenter(SHIPPED_SEGMENTER)
    summary = report["summary"]
    rows = "".join(
        f"<tr data-row='site-{s['index']}-{v['vein']}'><td>{s['index']}</td><td>{s['s']:.3f}</td>"
        f"<td>{v['vein']}</td>"
        f"<td style='color:{VERDICT_COLOURS[v['verdict']]}'><b>{v['verdict']}</b></td>"
        f"<td>{_number(v['rest_area_mm2'])}</td><td>{_number(v['min_area_mm2'])}</td>"
        f"<td>{_number(v['compression_ratio'], 2)}</td><td>{_number(v['closing_force_n'])}</td>"
        f"<td>{_number(v['max_force_n'])}</td><td>{v['frames_found']}/{v['frames']}</td>"
        f"<td>{_number(v['coupling'], 2)}</td><td>{html.escape(v['reason'])}"
        f"{'' if s['vouched'] else ' <b>(not vouched for: ' + _reasons(s) + ')</b>'}"
        "</td></tr>"
        for s in report["sites"] for v in s["veins"] or [_no_vein(s)])
    site_figures = "".join(
        f"<h3>Site {s['index']} (s = {s['s']:.3f})</h3>"
        f"<img src='data:image/png;base64,{_site_figure(s, log, frames, segmenter)}'>"
        for s in report["sites"])
    controller = report["controller"]
    compute = controller["tick_compute_us"] or {}
    headline_colour = VERDICT_COLOURS[NON_COMPRESSIBLE if summary["suspected_dvt"] else COMPRESSIBLE]
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>robdvt exam report</title>
<style>body{{font-family:sans-serif;max-width:1050px;margin:2em auto;color:#222}}
table{{border-collapse:collapse;font-size:13px}}td,th{{border:1px solid #ccc;padding:3px 6px}}
.headline{{font-size:20px;padding:10px;border-left:6px solid {headline_colour}}}
img{{max-width:100%}}</style></head><body>
<h1>DVT compression exam</h1>
<p class="headline">{html.escape(summary['text'])}</p>
<p>Phantom <code>{html.escape(str(report['phantom']))}</code>, mode {report['mode']}{
' (' + str(report['style']) + ' clinician)' if report['style'] else ''}, path
{html.escape(str((report['path'] or {}).get('source')))}; outcome <b>{report['outcome']}</b>
{'(' + html.escape(str(report['failure'])) + ')' if report['failure'] else ''}.
Robot time {report['timing']['robot_time_s']:.0f} s ({_number(report['timing']['per_site_s'])} s
per site). Controller: {controller['late_ticks']} late ticks of {controller['ticks']}, tick
compute p99 {_number(compute.get('p99'))} µs, faults: {', '.join(controller['faults']) or 'none'}.</p>
<p>A healthy vein closes under the probe; a vein that keeps its lumen up to the maximum force is
non-compressible, one that shrinks part-way partially compressible: the signs of a thrombus.
Compression = 1 − (smallest lumen area under compression) / (lumen area at rest). The veins of a
site are v1, v2, … left to right in its image; the artery beside them is not judged.</p>
<h2>Every vein on the arm (seen from above), coloured by its verdict</h2>
{arm_map_svg(report, phantom, log)}
<img src="data:image/png;base64,{_ratios(report)}">
<h2>Sites and veins</h2>
<table><tr><th>site</th><th>s</th><th>vein</th><th>verdict</th><th>rest area (mm²)</th>
<th>min area (mm²)</th><th>compression</th><th>closing force (N)</th><th>max force (N)</th>
<th>frames with vein</th><th>coupling</th><th>why</th></tr>{rows}</table>
<h2>Force</h2>
<img src="data:image/png;base64,{_force_trace(report, log)}">
<h2>Each site: B-mode at rest and most compressed (veins outlined in yellow, the artery in
red), each vein's lumen area against force</h2>
{site_figures}
<p style="font-size:11px;color:#777">Rebuilt from {html.escape(report['log']['file'])}
({report['log']['observations']} segmenter observations, {report['log']['us_frames']} US
frames{', log cut short' if report['log']['truncated'] else ''}) by <code>robdvt report</code>.</p>
</body></html>
"""


def _no_vein(site: dict) -> dict:
    """A table row for a site without a vein (its verdict says why)."""
    return {"vein": "–", "verdict": site["verdict"], "rest_area_mm2": None, "min_area_mm2": None,
            "compression_ratio": None, "closing_force_n": None, "max_force_n": site["max_force_n"],
            "frames_found": site["frames_found"], "frames": site["frames"], "coupling": None,
            "reason": site["reason"]}


def _reasons(site: dict) -> str:
    return html.escape("; ".join(site["not_vouched_because"]))


def _number(value, digits: int = 1) -> str:
    return "–" if value is None else f"{value:.{digits}f}"
