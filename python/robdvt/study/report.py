"""`robdvt study report DIR`: DIR/report.json and a self-contained DIR/report.html (tables and
plots) from the study's spec and store alone."""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import yaml

from robdvt.runtime.machine import cpu_model_name
from robdvt.study.benchmarks import benchmark, spec_from_dict
from robdvt.study.runner import SESSIONS_FILE, SPEC_FILE, prepare
from robdvt.study.store import ResultStore


def _markdown_table(text: str) -> str:
    rows = [line.strip().strip("|").split("|") for line in text.strip().splitlines()
            if line.strip().startswith("|")]
    if len(rows) < 2:
        return f"<pre>{html.escape(text)}</pre>"
    head, body = rows[0], rows[2:]
    cells = "".join(f"<th>{html.escape(c.strip())}</th>" for c in head)
    lines = "".join("<tr>" + "".join(f"<td>{html.escape(c.strip())}</td>" for c in row) + "</tr>"
                    for row in body)
    return f"<table><thead><tr>{cells}</tr></thead><tbody>{lines}</tbody></table>"


def build_report(out: Path) -> dict:
    out = Path(out)
    if not (out / SPEC_FILE).is_file():
        raise FileNotFoundError(f"{out}: no study here ({SPEC_FILE} missing)")
    spec = spec_from_dict(yaml.safe_load((out / SPEC_FILE).read_text()), str(out / SPEC_FILE))
    bench = benchmark(spec.benchmark)
    tasks = prepare(spec, out)
    store = ResultStore(out)
    keys = {task.key for task in tasks}
    records = [record for key, record in store.records.items() if key in keys]
    summary = bench.summarise(spec, records)
    sessions = [json.loads(line) for line in (out / SESSIONS_FILE).read_text().splitlines()
                if line.strip()] if (out / SESSIONS_FILE).is_file() else []
    report = {"spec": spec.to_dict(), "tasks": len(tasks), "finished": len(records),
              "failed_tasks": sum(1 for r in records if r.get("error")),
              "duplicate_records_ignored": store.duplicates, "sessions": sessions,
              "task_wall_s": sum(r.get("wall_s", 0.0) for r in records),
              "cpu_model": cpu_model_name(), "summary": summary}
    (out / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    pictures = out / "report"
    pictures.mkdir(exist_ok=True)
    plots = bench.plots(spec, records, pictures) if records else []
    sections = [f"<h2>{html.escape(title)}</h2>{_markdown_table(table)}"
                for title, table in bench.tables(summary)] if records else []
    for title, path in plots:
        encoded = base64.b64encode(path.read_bytes()).decode()
        sections.append(f"<h2>{html.escape(title)}</h2><img src='data:image/png;base64,{encoded}'>")
    ray_start = [s["ray_start_s"] for s in sessions if "ray_start_s" in s]
    page = f"""<!DOCTYPE html><html><head><meta charset="utf-8">
<title>robdvt study: {html.escape(spec.name or spec.benchmark)}</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:80em}}table{{border-collapse:collapse;
margin:1em 0}}td,th{{border:1px solid #bbb;padding:0.25em 0.6em;font-size:0.9em}}
img{{max-width:100%}}</style></head><body>
<h1>robdvt study: {html.escape(spec.name or spec.benchmark)} ({html.escape(spec.benchmark)})</h1>
<p>{len(records)} of {len(tasks)} tasks finished, {report['failed_tasks']} failed;
{len(sessions)} session(s) of <code>robdvt study run</code>; Ray start-up
{', '.join(f'{s:.1f} s' for s in ray_start) or '–'}; {html.escape(report['cpu_model'])}.</p>
{''.join(sections)}
<h2>Spec</h2><pre>{html.escape(yaml.safe_dump(spec.to_dict(), sort_keys=False))}</pre>
</body></html>
"""
    (out / "report.html").write_text(page)
    return report
