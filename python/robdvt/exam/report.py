"""The exam report, rebuilt from the exam's LCM log alone: DIR/report.json and a self-contained
DIR/report.html (every image embedded) that a clinician-researcher reads without the code.

    build_report(log, out)   reads the log (exam/recording.py), recomputes every site's verdict
                             from its observations (exam/compression.py: verdict_of), draws the
                             figures and writes both files; returns the report dict

report.json: {"phantom", "mode", "path", "outcome", "sites": [{"index", "s", "position_b",
"placement_error_mm", "rest_area_mm2", "min_area_mm2", "compression_ratio", "closing_force_n",
"max_force_n", "frames_found", "frames", "verdict", "reason", "attempts", "vouched",
"not_vouched_because"}],
"summary": {"suspected_dvt", "non_compressible_sites", "inconclusive_sites", "unvouched_sites",
"vouched", "text"}, "timing": {...}, "controller": {"late_ticks", "ticks", "tick_compute_us",
"faults"}, "log": {..., "rejected_records": {channel: count}, "rejections": [...], "digest":
{"file", "status", "problems", "missing_sites"}}}. compression_ratio = 1 − min/rest area.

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
from robdvt.exam.verdict import COMPRESSIBLE, INCONCLUSIVE, NON_COMPRESSIBLE
from robdvt.runtime.files import write_atomically

VERDICT_COLOURS = {COMPRESSIBLE: "#2e7d32", NON_COMPRESSIBLE: "#c62828", INCONCLUSIVE: "#9e9e9e"}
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
        finished = any(e.event == "site_end" and e.site == index and e.run == start.run
                       for e in log.events)
        attempts = sum(e.event == "site_start" and e.site == index for e in log.events)
        record = {"index": index, "s": start.s, "position_b": position, **verdict.to_dict(),
                  "attempts": attempts}
        if not finished:
            record.update(verdict=INCONCLUSIVE, reason="the exam stopped during this site")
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
    inconclusive = [s["index"] for s in sites if s["verdict"] == INCONCLUSIVE]
    compressible = len(sites) - len(non_compressible) - len(inconclusive)
    if non_compressible:
        text = (f"Suspected DVT: the vein did not compress at site"
                f"{'s' if len(non_compressible) > 1 else ''} "
                f"{', '.join(str(i) for i in non_compressible)}.")
    else:
        text = "No suspected DVT: the vein compressed at every conclusive site."
    text += f" {compressible} compressible, {len(non_compressible)} non-compressible, " \
            f"{len(inconclusive)} inconclusive of {len(sites)} sites."
    if outcome != "completed":
        text += " The exam did not finish: the sites after the last one listed were not tested."
    unvouched = sorted({s["index"] for s in sites if not s["vouched"]} | set(digest.missing_sites))
    text += _vouching_text(sites, digest, dropped)
    return {"suspected_dvt": bool(non_compressible), "non_compressible_sites": non_compressible,
            "inconclusive_sites": inconclusive, "unvouched_sites": unvouched,
            "vouched": not unvouched and not digest.problems, "text": text}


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


def _overview(report: dict, log: ExamLog, phantom: _core.Phantom) -> str:
    import matplotlib.pyplot as plt

    figure, (top, ratio) = plt.subplots(2, 1, figsize=(10, 6.5),
                                        gridspec_kw={"height_ratios": [2, 1.4]})
    # Seen from above with the arm lying left to right: horizontal B y, vertical B x (mm).
    t = np.linspace(0.0, 1.0, 200)
    axis = phantom.arm_axis_point(t)
    tangent = np.gradient(axis, axis=0)
    across = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    across /= np.linalg.norm(across, axis=1, keepdims=True)
    radius = phantom.arm_radius(t)[:, None]
    edges = [axis[:, :2] + side * radius * across for side in (1.0, -1.0)]
    outline = np.vstack([edges[0], edges[1][::-1]]) * 1e3
    top.fill(outline[:, 1], outline[:, 0], color="#f3e0cf", edgecolor="#b08060", zorder=0,
             label="arm")
    for model_id, model in sorted(log.path_models.items()):
        points = np.asarray(model.position(np.linspace(0, 1, 300))) * 1e3
        top.plot(points[:, 1], points[:, 0], lw=1.2, label=f"path {model_id} ({model.source})")
    for site in report["sites"]:
        if site["position_b"] is None:
            continue
        x, y = (v * 1e3 for v in site["position_b"][:2])
        top.scatter(y, x, s=50, color=VERDICT_COLOURS[site["verdict"]], edgecolor="black",
                    zorder=3)
        top.annotate(str(site["index"]), (y, x), textcoords="offset points", xytext=(-3, 7),
                     fontsize=7)
    for verdict, colour in VERDICT_COLOURS.items():
        top.scatter([], [], color=colour, edgecolor="black", label=verdict)
    top.set_aspect("equal")
    top.set_xlabel("y (mm, robot base frame)")
    top.set_ylabel("x (mm)")
    top.legend(loc="upper left", fontsize=7, ncol=3)
    top.set_title("Sites on the arm, coloured by verdict (seen from above)")
    s_values = [site["s"] for site in report["sites"]]
    ratios = [site["compression_ratio"] or 0.0 for site in report["sites"]]
    colours = [VERDICT_COLOURS[site["verdict"]] for site in report["sites"]]
    ratio.bar([str(site["index"]) for site in report["sites"]], ratios, color=colours)
    ratio.set_ylim(0, 1.05)
    ratio.set_ylabel("compression\n(1 − min/rest area)")
    ratio.set_xlabel("site (along the path, s from "
                     f"{min(s_values, default=0):.2f} to {max(s_values, default=0):.2f})")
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
        mask = segmenter.segment(frame.image).mask
        if mask.any():
            axis.contour(mask, levels=[0.5], colors=["#ffd600"], linewidths=1.2)
        axis.set_title(f"{title} ({observation.force:.1f} N)", fontsize=9)
    for series, label, marker in ((rest, "rest", "o"), (compress, "compression", "^"),
                                  (release, "release", "s")):
        axes[2].scatter([o.force for o in series], [o.area_mm2 for o in series], s=14,
                        marker=marker, label=label)
    axes[2].set_xlabel("contact force (N)")
    axes[2].set_ylabel("lumen area (mm²)")
    axes[2].legend(fontsize=7)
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
        f"<tr><td>{s['index']}</td><td>{s['s']:.3f}</td>"
        f"<td style='color:{VERDICT_COLOURS[s['verdict']]}'><b>{s['verdict']}</b></td>"
        f"<td>{_number(s['rest_area_mm2'])}</td><td>{_number(s['min_area_mm2'])}</td>"
        f"<td>{_number(s['compression_ratio'], 2)}</td><td>{_number(s['closing_force_n'])}</td>"
        f"<td>{_number(s['max_force_n'])}</td><td>{s['frames_found']}/{s['frames']}</td>"
        f"<td>{html.escape(s['reason'])}"
        f"{'' if s['vouched'] else ' <b>(not vouched for: ' + _reasons(s) + ')</b>'}"
        "</td></tr>" for s in report["sites"])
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
non-compressible, the sign of a thrombus. Compression = 1 − (smallest lumen area under
compression) / (lumen area at rest).</p>
<img src="data:image/png;base64,{_overview(report, log, phantom)}">
<h2>Sites</h2>
<table><tr><th>site</th><th>s</th><th>verdict</th><th>rest area (mm²)</th>
<th>min area (mm²)</th><th>compression</th><th>closing force (N)</th><th>max force (N)</th>
<th>frames with vein</th><th>why</th></tr>{rows}</table>
<h2>Force</h2>
<img src="data:image/png;base64,{_force_trace(report, log)}">
<h2>Each site: B-mode at rest and most compressed (segmented outline in yellow), lumen area
against force</h2>
{site_figures}
<p style="font-size:11px;color:#777">Rebuilt from {html.escape(report['log']['file'])}
({report['log']['observations']} segmenter observations, {report['log']['us_frames']} US
frames{', log cut short' if report['log']['truncated'] else ''}) by <code>robdvt report</code>.</p>
</body></html>
"""


def _reasons(site: dict) -> str:
    return html.escape("; ".join(site["not_vouched_because"]))


def _number(value, digits: int = 1) -> str:
    return "–" if value is None else f"{value:.{digits}f}"
