"""Scenario (run in a private network namespace): robdvt.sim.operator_assist.assist_site against
a --fast controller, as the exam's assisted mode would call it. Lands at s = 0.15 with 3 N, then
  1. assist_site to s = 0.25 with a 6 N compression (INTERACT commanded by the call);
  2. assist_site back to s = 0.20 with 5 N (the controller already in INTERACT);
  3. a peak above the fixture's f_max: ScenarioError before anything moves;
  4. assist_site to s = 0.23 asked 9 N, with an image that shows the lumen closed once f_d
     reaches 5 N (lumen_closed): the clinician stops pressing there;
  5. a HOLD sent by another part of the workflow at the first press: ControllerFault.
Every call holds a detent at its site (the default).
Prints one JSON object with each call's result or failure and what the controller traced.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np

from robdvt.runtime import phases
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, ControllerProcess
from robdvt.runtime.lcm_client import ControllerClient, ControllerFault
from robdvt.runtime.trace import load_trace
from robdvt.sim.operator import ScenarioError
from robdvt.sim.operator_assist import AssistedSite, assist_site
from robdvt.sim.oracle import oracle_path_model


def as_json(result: AssistedSite) -> dict:
    return {"s": result.s, "peak_f_d": result.peak_f_d, "rest_f_d": result.rest_f_d,
            "events": [list(event) for event in result.events]}


def main() -> None:
    trace_path = Path(tempfile.mkdtemp()) / "trace.csv"
    model = oracle_path_model(DEFAULT_PHANTOM)
    out: dict = {}
    with ControllerProcess(fast=True, sensors=False, trace=trace_path) as controller:
        client = ControllerClient()
        client.wait_for_controller(timeout=30.0)
        phases.path(client, model)
        phases.press(client, 0.15, 3.0)  # TARE in free space, then LAND
        seen: list[tuple[str, float, str, float]] = []

        def note(name: str, t: float) -> None:
            seen.append((name, t, client.status.mode, client.status.s))

        out["first"] = as_json(assist_site(client, model, 0.25, 6.0, on_event=note, seed=1))
        out["first_modes"] = sorted({entry[2] for entry in seen})
        out["first_callbacks"] = [entry[0] for entry in seen]
        out["mode_after_first"] = client.status.mode
        out["second"] = as_json(assist_site(client, model, 0.20, 5.0, rest=3.0, seed=2))
        try:
            assist_site(client, model, 0.22, 20.0, rest=3.0)
        except ScenarioError as error:
            out["too_hard"] = str(error)
        out["mode_after_too_hard"] = client.status.mode
        closed_at = 5.0
        out["closed"] = as_json(assist_site(client, model, 0.23, 9.0, rest=3.0, seed=3,
                                            lumen_closed=lambda: client.status.f_d >= closed_at))

        def hold_at_press(name: str, t: float) -> None:
            if name == "compress":
                client.send("HOLD")

        try:
            assist_site(client, model, 0.22, 6.0, rest=3.0, on_event=hold_at_press)
        except ControllerFault as fault:
            out["interrupted"] = {"type": type(fault).__name__, "message": str(fault),
                                  "mode": fault.mode}
        phases.retract(client)
        out["summary"] = controller.stop()
    trace = load_trace(trace_path)
    pressing = (trace["mode"] == "INTERACT") & (trace["phase"] == "pressing")
    out["pressing_s_range"] = [float(trace["s"][pressing].min()), float(trace["s"][pressing].max())]
    out["abs_force_error_max_pressing"] = float(np.abs(trace["e_f"][pressing]).max())
    print(json.dumps(out))


if __name__ == "__main__":
    main()
