"""A study's specification (SPEC.yaml of `robdvt study run`), validated: an unknown key or a value
of the wrong kind is an error naming the file and key.

    benchmark: exam             # controllers | exam (what each means: study/benchmarks.py)
    name: exam-20               # optional; the output directory's name by default
    phantoms:
      default: true             # the default phantom too
      random: 20                # randomised phantoms, from the benchmark's own seed stream ...
      stream: 2026              # ... SeedSequence([stream, k]) (default: the benchmark's)
    sensor_seeds: 1             # runs per phantom and cell with other sensor noise
    scenarios:
      mode: [autonomous]        # exam: autonomous | assisted
    controllers: [proposed]     # controllers: the labels of bench/controllers.py CONTROLLERS
    grid: {force: [6.0], speed: [0.015]}   # controllers: the cells (N, m/s)
    settings: {}                # the benchmark's own (exam: site_spacing, max_force, planned,
                                # repeats, max_sites, keep_logs; controllers: extras)
    pacing: lockstep            # exam: lockstep (default) | realtime
    cpus: 1                     # CPUs each task declares (default: the benchmark's)
    task_timeout_s: 3600        # a task still running then fails (default: none)
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path

import yaml

KEYS = {"benchmark", "name", "phantoms", "sensor_seeds", "scenarios", "controllers", "grid",
        "settings", "pacing", "cpus", "task_timeout_s"}
PHANTOM_KEYS = {"default", "random", "stream"}
PACINGS = ("lockstep", "realtime", "fast")


class SpecError(ValueError):
    """A study spec that cannot be run (names the file and key)."""


@dataclass(frozen=True)
class PhantomSelection:
    default: bool = True
    random: int = 0
    stream: int | None = None


@dataclass(frozen=True)
class StudySpec:
    benchmark: str
    name: str = ""
    phantoms: PhantomSelection = field(default_factory=PhantomSelection)
    sensor_seeds: int = 1
    scenarios: dict = field(default_factory=dict)
    controllers: tuple[str, ...] | None = None
    grid: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    pacing: str | None = None
    cpus: float | None = None
    task_timeout_s: float | None = None
    source: str = "<spec>"

    def to_dict(self) -> dict:
        """The spec as loaded (a resumed study must have the same)."""
        return {"benchmark": self.benchmark, "name": self.name,
                "phantoms": {"default": self.phantoms.default, "random": self.phantoms.random,
                             "stream": self.phantoms.stream},
                "sensor_seeds": self.sensor_seeds, "scenarios": self.scenarios,
                "controllers": list(self.controllers) if self.controllers is not None else None,
                "grid": self.grid, "settings": self.settings, "pacing": self.pacing,
                "cpus": self.cpus, "task_timeout_s": self.task_timeout_s}


def _fail(source: str, key: str, expected: str, got: object) -> SpecError:
    return SpecError(f"{source}: '{key}': expected {expected}, got {got!r}")


def _integer(data: dict, key: str, source: str, default: int, minimum: int) -> int:
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise _fail(source, key, f"an integer ≥ {minimum}", value)
    return value


def _number(data: dict, key: str, source: str) -> float | None:
    value = data.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise _fail(source, key, "a positive number", value)
    return float(value)


def _mapping(data: dict, key: str, source: str) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise _fail(source, key, "a mapping", value)
    return value


def parse_spec(data: object, source: str, benchmarks: Collection[str]) -> StudySpec:
    """The StudySpec of `data` (a study YAML's contents) for one of `benchmarks`; SpecError naming
    the field. The benchmark's own fields are checked by its validate (study/benchmarks.py)."""
    if not isinstance(data, dict):
        raise SpecError(f"{source}: expected a mapping of study keys, got {type(data).__name__}")
    unknown = sorted(set(data) - KEYS)
    if unknown:
        raise SpecError(f"{source}: unknown key(s) {', '.join(unknown)} (known: "
                        f"{', '.join(sorted(KEYS))})")
    benchmark = data.get("benchmark")
    if benchmark not in benchmarks:
        raise _fail(source, "benchmark", " | ".join(benchmarks), benchmark)
    phantoms = _mapping(data, "phantoms", source)
    if unknown := sorted(set(phantoms) - PHANTOM_KEYS):
        raise SpecError(f"{source}: 'phantoms': unknown key(s) {', '.join(unknown)} (known: "
                        f"{', '.join(sorted(PHANTOM_KEYS))})")
    default = phantoms.get("default", True)
    if not isinstance(default, bool):
        raise _fail(source, "phantoms.default", "true or false", default)
    stream = phantoms.get("stream")
    if stream is not None and (isinstance(stream, bool) or not isinstance(stream, int)):
        raise _fail(source, "phantoms.stream", "an integer seed", stream)
    selection = PhantomSelection(default, _integer(phantoms, "random", f"{source}: phantoms", 0, 0),
                                 stream)
    if not selection.default and selection.random == 0:
        raise SpecError(f"{source}: 'phantoms': no phantom (default: false and random: 0)")
    controllers = data.get("controllers")
    if controllers is not None:
        if not isinstance(controllers, list) or not all(isinstance(c, str) for c in controllers) \
                or not controllers:
            raise _fail(source, "controllers", "a list of controller labels", controllers)
        controllers = tuple(controllers)
    pacing = data.get("pacing")
    if pacing is not None and pacing not in PACINGS:
        raise _fail(source, "pacing", " | ".join(PACINGS), pacing)
    name = data.get("name", "")
    if not isinstance(name, str):
        raise _fail(source, "name", "a string", name)
    spec = StudySpec(benchmark=benchmark, name=name, phantoms=selection,
                     sensor_seeds=_integer(data, "sensor_seeds", source, 1, 1),
                     scenarios=_mapping(data, "scenarios", source), controllers=controllers,
                     grid=_mapping(data, "grid", source), settings=_mapping(data, "settings", source),
                     pacing=pacing, cpus=_number(data, "cpus", source),
                     task_timeout_s=_number(data, "task_timeout_s", source), source=source)
    return spec


def read_spec_file(path: Path) -> object:
    """The contents of a study YAML file; FileNotFoundError, or SpecError if it is not YAML."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: study spec not found")
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise SpecError(f"{path}: not YAML: {error}") from error
