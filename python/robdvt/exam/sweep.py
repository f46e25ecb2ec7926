"""`robdvt sweep`: tare the F/T, land at s = 0, sweep the path to s = 1 under force control,
retract.

The path is reached as every workflow reaches it (runtime/phases.press): the TARE zeroes the F/T
where the probe is, in free space; LAND then takes the probe to s = 0 in the posture the
controller planned for the path and lands.

Runs the real controller process (--fast, lockstep) and commands it over LCM in a private
network namespace (or, with --attach, commands the controller already running on the
ROBDVT_NETNS network and records what it publishes), then scores the run from the controller's
per-tick trace (sweep_metrics). Writes DIR/metrics.json and DIR/force.png (desired, measured and
true force, contact shaded; a recorded --attach trace has no true force). With --motion FILE the
patient moves (scenarios/motion/*.yaml): metrics.json's "patient_motion" has the vein's offset from
the image centre during the sweep at the phantom's true pose, DIR/vein_offset.png plots it.

With --servo the live ultrasound servo (runtime/vein_servo.py) keeps the vein in the middle of
the image during the SWEEP: the controller then runs with its simulated sensors, in the run's
pacing (real time, or --lockstep), beside `seg serve`; metrics.json's "servo" has its settings and
the corrections it sent.

metrics.json's "outcome" is "completed", "faulted" (the controller faulted or retracted for
safety; "fault" names it) or "refused" (the controller refused the path before any motion);
the command exits 3 unless it completed.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import asdict
from pathlib import Path

import numpy as np

from robdvt import _core
from robdvt.path.deviation import path_deviation
from robdvt.path.io import load_model
from robdvt.runtime import phases
from robdvt.runtime.arguments import refuse_what_the_controller_would
from robdvt.runtime.controller_process import ControllerProcess
from robdvt.runtime.failures import failure_record
from robdvt.runtime.lcm_client import (
    ControllerClient,
    PathRefused,
    WorkflowFailure,
)
from robdvt.runtime.netns import enter_network
from robdvt.runtime.phases import SweepSettings
from robdvt.runtime.processes import stopped
from robdvt.runtime.seg_serve import SegServe
from robdvt.runtime.trace import load_trace, stack, write_trace
from robdvt.runtime.vein_servo import ServoSettings, VeinServo
from robdvt.sim.motion import controller_arguments, motion_metrics
from robdvt.sim.oracle import oracle_path_model

F_LOW = 1.0              # N, contact sensed (paper f_low)
SETTLE_ERROR = 0.3       # N
SETTLE_WINDOW = 0.5      # s
ERROR_SAMPLES = 2000     # |e_f| samples kept per run for distribution plots


def run_sweep(phantom: Path, model: _core.PathModel, settings: SweepSettings, out: Path,
              quiet: bool = False, config: Path | None = None, lcm_url: str | None = None,
              attach: bool = False, plot: bool = True, motion: Path | None = None,
              servo: ServoSettings | None = None) -> dict:
    """One tare–land–sweep–retract run; returns its metrics (also written to
    out/metrics.json). `config`: controller parameters (default config/controller.yaml);
    `lcm_url`: the LCM network of this run (runs in parallel need one each). `attach`: command
    the controller already running on this LCM network instead of starting one; the trace is
    then what CONTROLLER_STATUS and ROBOT_STATE showed (out/trace.csv, fewer columns, no true
    force). The sensor noise stream is the phantom's (sensors.noise_seed). `servo`: the
    ultrasound servo's settings (None: no servo; with attach it needs a `seg serve` on the
    network)."""
    out.mkdir(parents=True, exist_ok=True)
    trace_path = out / "trace.csv"
    say = (lambda *a: None) if quiet else print
    summary = None
    if attach:
        client = ControllerClient(lcm_url)
        try:
            client.wait_for_controller(timeout=10.0)
            client.start_recording()
            outcome, failure, servo_record = _tare_land_sweep_retract(client, model, settings,
                                                                      say, servo)
            trace = client.recorded_trace()
        finally:
            client.close()
        write_trace(trace, trace_path)
    else:
        # The servo needs the US frames segmented at their own pace: sensors on, seg serve
        # beside it, in the run's pacing (not --fast, which would outrun the segmenter).
        with ControllerProcess(phantom, fast=servo is None, trace=trace_path,
                               sensors=servo is not None, config=config, lcm_url=lcm_url,
                               extra=controller_arguments(motion)) as controller, \
                (SegServe() if servo is not None else nullcontext()) as segmenter:
            client = ControllerClient(lcm_url)
            try:
                client.watch(controller, *([segmenter] if segmenter is not None else []))
                client.wait_for_controller(timeout=30.0)
                outcome, failure, servo_record = _tare_land_sweep_retract(client, model,
                                                                          settings, say, servo)
            finally:
                client.close()
            summary, ended = stopped(controller.stop)
            if ended is not None:  # it died (its trace so far is still scored)
                failure, outcome = failure or ended, "faulted"
        trace = load_trace(trace_path)
    metrics = sweep_metrics(trace, model)
    metrics["outcome"] = outcome
    metrics["fault"] = failure_record(failure)
    metrics["probe_flipped"] = bool(trace["probe_flipped"].any())
    metrics["settings"] = asdict(settings)
    metrics["controller_summary"] = None if summary is None else {
        k: summary[k] for k in ("tick_compute_us", "late_ticks", "realtime_factor", "ticks")}
    metrics["servo"] = servo_record
    if motion is not None:
        metrics["patient_motion"] = motion_metrics(trace, phantom, motion,
                                                   plot=out / "vein_offset.png" if plot else None)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    if plot and np.isin(trace["mode"], ["LAND", "SWEEP", "RETRACT"]).any():
        plot_force(trace, settings, out / "force.png")
    return metrics


def _tare_land_sweep_retract(
        client: ControllerClient, model: _core.PathModel, settings: SweepSettings,
        say: Callable[[str], None], servo: ServoSettings | None = None,
) -> tuple[str, WorkflowFailure | None, dict | None]:
    """Publishes the path, tares the F/T, lands at s = 0, sweeps to s = 1 (with the servo, if
    given) and retracts (also after a failure, unless the path was refused before any motion);
    (outcome, the first failure, the servo's record or None)."""
    failure: WorkflowFailure | None = None
    outcome = "completed"
    tracker = None if servo is None else VeinServo(client, servo)
    try:
        phases.path(client, model)
        say(f"sweep: TARE the F/T, LAND at s = 0 with {settings.force:g} N "
            f"({settings.controller})")
        phases.press(client, 0.0, settings.force, settings.controller, settings.gain)
        say(f"sweep: SWEEP to s = 1 at {settings.speed * 1e3:g} mm/s"
            + ("" if tracker is None else ", the ultrasound servo on"))
        with tracker if tracker is not None else nullcontext():
            phases.sweep(client, 1.0, settings.speed, settings.force)
    except PathRefused as refused:
        failure, outcome = refused, "refused"
    except WorkflowFailure as error:
        failure, outcome = error, "faulted"
    if failure is not None:
        say(f"sweep: {failure}")
    if outcome != "refused" and (retract_failure := phases.retract(client)) is not None:
        failure = failure or retract_failure
        outcome = "faulted"
        say(f"sweep: {retract_failure}")
    return outcome, failure, None if tracker is None else tracker.record()


def settling_time(t: np.ndarray, f: np.ndarray, e_f: np.ndarray) -> float | None:
    """From the first sample with f > F_LOW to the start of the first SETTLE_WINDOW in which
    |e_f| < SETTLE_ERROR throughout; None if that never happens within the samples given."""
    contact = np.flatnonzero(f > F_LOW)
    if contact.size == 0:
        return None
    first = contact[0]
    dt = float(np.median(np.diff(t)))
    window = round(SETTLE_WINDOW / dt)
    inside = (np.abs(e_f[first:]) < SETTLE_ERROR).astype(np.int64)
    if inside.size < window:
        return None
    counts = np.convolve(inside, np.ones(window, dtype=np.int64), mode="valid")
    settled = np.flatnonzero(counts == window)
    return float(t[first + settled[0]] - t[first]) if settled.size else None


def true_force(trace: dict) -> np.ndarray | None:
    """The simulated tissue's force along z_P per tick (trace column true_f), None when the trace
    has none (a real robot's)."""
    values = trace.get("true_f")
    return values if values is not None and np.isfinite(values).all() else None


def landing_metrics(trace: dict) -> dict:
    """Overshoot max(f − f_d) and settling time of the LAND ticks only, for the F/T force the
    controller saw and for the true force (None without LAND contact or without truth)."""
    landing = trace["mode"] == "LAND"
    t, f, f_d = trace["t"][landing], trace["f"][landing], trace["f_d"][landing]
    touched = bool((f > F_LOW).any())
    truth = true_force(trace)
    result = {
        "overshoot_n": float(np.max(f - f_d)) if touched else None,
        "settling_time_s": settling_time(t, f, f - f_d) if touched else None,
        "true_overshoot_n": None,
        "true_settling_time_s": None,
    }
    if truth is not None and (truth[landing] > F_LOW).any():
        true_f = truth[landing]
        result["true_overshoot_n"] = float(np.max(true_f - f_d))
        result["true_settling_time_s"] = settling_time(t, true_f, true_f - f_d)
    return result


def error_statistics(error: np.ndarray, prefix: str) -> dict:
    """Mean, standard deviation and maximum of |error| and its signed mean (bias), N."""
    magnitude = np.abs(error)
    return {
        f"{prefix}_mean_n": float(magnitude.mean()),
        f"{prefix}_std_n": float(magnitude.std()),
        f"{prefix}_max_n": float(magnitude.max()),
        f"{prefix}_bias_n": float(error.mean()),
    }


def thinned(values: np.ndarray) -> list[float]:
    """At most about ERROR_SAMPLES evenly spaced values (for distribution plots)."""
    return values[:: max(1, values.size // ERROR_SAMPLES)].tolist()


def sweep_metrics(trace: dict, model: _core.PathModel) -> dict:
    """Scores a run from its trace: `landing` (landing_metrics) and, over the SWEEP ticks in which
    the commanded s moves, `sweep`:
      force_error_*       |f − f_d| with f the tared F/T force the controller used;
      true_force_error_*  |true_f − f_d| with the simulated tissue's force (what the patient felt);
      along_path_error_*  (path parameter of the probe's position − commanded s) · path length, mm
                          (negative: behind the reference), mean and max |·|;
      position_error_*    the probe position's distance from the path across its axis, mm;
      orientation_error_* the angle between the probe and the path orientation where it is, deg.
    `abs_force_errors_n` / `abs_true_force_errors_n`: thinned |errors| for distribution plots."""
    mode = trace["mode"]
    t, e_f, s = trace["t"], trace["e_f"], trace["s"]
    moving = (mode == "SWEEP") & np.concatenate([[False], np.diff(s) != 0.0])
    result = {"landing": landing_metrics(trace), "sweep": None, "abs_force_errors_n": [],
              "abs_true_force_errors_n": []}
    if not moving.any():
        return result
    positions = stack(trace, "x", "y", "z")[moving]
    flipped = "probe_flipped" in trace and bool(trace["probe_flipped"][moving].any())
    lateral, angle = path_deviation(positions, stack(trace, "qw", "qx", "qy", "qz")[moving],
                                    model, flipped)
    along = (np.asarray(model.closest_s(positions)) - s[moving]) * model.path_length * 1e3
    sweep = error_statistics(e_f[moving], "force_error")
    truth = true_force(trace)
    if truth is not None:
        true_error = truth[moving] - trace["f_d"][moving]
        sweep.update(error_statistics(true_error, "true_force_error"))
        result["abs_true_force_errors_n"] = thinned(np.abs(true_error))
    sweep.update({
        "along_path_error_mean_mm": float(along.mean()),
        "along_path_error_max_mm": float(np.abs(along).max()),
        "position_error_mean_mm": float(lateral.mean() * 1e3),
        "position_error_max_mm": float(lateral.max() * 1e3),
        "orientation_error_mean_deg": float(angle.mean()),
        "orientation_error_max_deg": float(angle.max()),
        "duration_s": float(np.ptp(t[moving])),
        "samples": int(moving.sum()),
    })
    result["sweep"] = sweep
    result["abs_force_errors_n"] = thinned(np.abs(e_f[moving]))
    return result


def plot_force(trace: dict, settings: SweepSettings, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    active = np.isin(trace["mode"], ["LAND", "SWEEP", "RETRACT"])
    t = trace["t"][active]
    t = t - t[0]
    f, f_d = trace["f"][active], trace["f_d"][active]
    contact = f > F_LOW
    figure, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True,
                                gridspec_kw={"height_ratios": [2, 1]})
    axes[0].plot(t, f, lw=0.8, label="measured f (F/T)")
    if (truth := true_force(trace)) is not None:
        axes[0].plot(t, truth[active], lw=0.8, alpha=0.7, label="true f (tissue)")
    axes[0].plot(t, np.where(np.isin(trace["mode"][active], ["LAND", "SWEEP"]), f_d, np.nan),
                 "k--", lw=1, label="desired f_d")
    for axis in axes:
        axis.fill_between(t, 0, 1, where=contact, color="C2", alpha=0.12,
                          transform=axis.get_xaxis_transform(), label="contact (f > 1 N)")
    axes[0].set_ylabel("contact force (N)")
    axes[0].legend(loc="lower right")
    axes[1].plot(t, trace["e_f"][active], lw=0.8, color="C3")
    axes[1].axhline(0.6, color="0.5", ls=":")
    axes[1].axhline(-0.6, color="0.5", ls=":")
    axes[1].set_ylim(-1.5, 1.5)
    axes[1].set_ylabel("e_f (N)")
    axes[1].set_xlabel("time since LAND (s)")
    figure.suptitle(f"{settings.controller}: f_d = {settings.force:g} N, "
                    f"v = {settings.speed * 1e3:g} mm/s")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def run_command(args: argparse.Namespace) -> int:
    """The command line's entry (robdvt.*.commands registers the arguments)."""
    if args.attach and args.config is not None:
        raise ValueError("sweep --attach: --config belongs to the running controller "
                         "(pass it to `robdvt controller`)")
    if args.attach and args.motion is not None:
        raise ValueError("sweep --attach: --motion belongs to the running controller "
                         "(pass it to `robdvt controller`)")
    refuse_what_the_controller_would(f"--force {args.force:g}, --speed {args.speed:g}", "SWEEP",
                                     args.config, f_d=args.force, v_s=args.speed)
    enter_network(owns_run=not args.attach)
    model = load_model(args.path) if args.path else oracle_path_model(args.phantom)
    settings = SweepSettings(args.force, args.speed, args.controller, args.gain)
    metrics = run_sweep(args.phantom, model, settings, args.out, config=args.config,
                        attach=args.attach, motion=args.motion,
                        servo=ServoSettings() if args.servo else None)
    metrics.pop("abs_force_errors_n")
    metrics.pop("abs_true_force_errors_n")
    print(json.dumps(metrics, indent=2))
    print(f"sweep: wrote {args.out}/metrics.json, trace.csv"
          + (", force.png" if (args.out / "force.png").is_file() else "")
          + (", vein_offset.png" if (args.out / "vein_offset.png").is_file() else ""))
    if metrics["outcome"] != "completed":
        print(f"sweep: {metrics['outcome']}: {metrics['fault']['message']}", file=sys.stderr)
        return 3
    return 0
