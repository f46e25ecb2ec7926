"""Every benchmark's phantoms, drawn one way.

The k-th phantom of a stream is sim.randomize.random_phantom around the default phantom with
numpy's default_rng([stream, k]): a draw depends only on (stream, k), never on the draws before
it, and each benchmark has a stream of its own. A draw is skipped when its spec seed is one the
shipped UNet was trained on (models/segmentation/unet.json), or when the controller would refuse
its oracle path from the ready pose (a clinician places the arm within the robot's reach): the
benchmarks score exams on unseen patients the robot can examine.

    STREAMS                              stream of each benchmark
    phantom_spec(stream, k)              the k-th draw's spec (dict)
    phantom_yaml(stream, k, noise_seed)  the k-th draw as canonical YAML; noise_seed sets
                                         sensors.noise_seed (another sensor-noise realisation)
    canonical_yaml(spec, noise_seed)     any spec so (BenchPhantom.yaml: a kept draw's)
    unreachable_reason(spec)             why the controller would refuse its oracle path, or None
    bench_phantoms(stream, count)        the first `count` draws that are not skipped, and why
                                         each skipped one was
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from robdvt import _core
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT
from robdvt.sim import randomize
from robdvt.sim.oracle import oracle_path_model

STREAMS = {"controllers": 20_240_611, "exam": randomize.BENCH_STREAM, "plan": 2012, "vf": 13013,
           "segmentation": randomize.SEGMENTATION_STREAM}
# Streams whose draws carry the anatomy variants (sim.randomize.VARIANTS, each drawn with its
# probability): the exam's (`robdvt phantom random --seed k` is its k-th draw) and the
# segmentation benchmark's. The others keep their plain draws.
VARIANT_STREAMS = {STREAMS["exam"], STREAMS["segmentation"]}
UNET_RECORD = REPO_ROOT / "models" / "segmentation" / "unet.json"
PANDA_URDF = REPO_ROOT / "models" / "panda" / "panda.urdf"
MAX_DRAWS_PER_PHANTOM = 10  # draws tried per phantom wanted before a stream is called exhausted


@dataclass(frozen=True)
class BenchPhantom:
    k: int          # its draw in the stream
    name: str       # the spec's own name (random-<seed>)
    spec: dict      # the phantom spec (models/phantoms schema)

    def yaml(self, noise_seed: int = 0) -> str:
        """The spec as the controller's canonical YAML, with sensors.noise_seed if given."""
        return canonical_yaml(self.spec, noise_seed)


def training_phantom_seeds() -> set[int]:
    """The phantom seeds the shipped vein UNet was trained on."""
    return set(json.loads(UNET_RECORD.read_text())["training_phantom_seeds"])


def phantom_spec(stream: int, k: int) -> dict:
    """The k-th draw of `stream` (with its variants for VARIANT_STREAMS)."""
    if stream in VARIANT_STREAMS:
        return randomize.bench_phantom(k, stream=stream)[1]
    base = _core.load_phantom_spec(str(DEFAULT_PHANTOM))
    _, spec, _ = randomize.random_phantom(base, np.random.default_rng([stream, k]))
    return spec


def canonical_yaml(spec: dict, noise_seed: int = 0) -> str:
    """`spec` as the controller's canonical YAML, with sensors.noise_seed = noise_seed if given
    (another realisation of the simulated sensors' noise; the patient is the same)."""
    if noise_seed:
        spec = {**spec, "sensors": {**spec["sensors"], "noise_seed": noise_seed}}
    return randomize.phantom_from_spec(spec).to_yaml()


def phantom_yaml(stream: int, k: int, noise_seed: int = 0) -> str:
    """The k-th draw of `stream` as canonical YAML (canonical_yaml)."""
    return canonical_yaml(phantom_spec(stream, k), noise_seed)


def unreachable_reason(spec: dict) -> str | None:
    """None when the controller would take the phantom's oracle path from the ready pose, else
    its reason (the path's s range and the joint at its limit)."""
    model = oracle_path_model(randomize.phantom_from_spec(spec))
    try:
        _core.plan_path_reachability(model, str(PANDA_URDF), _core.READY_POSE)
    except ValueError as error:
        return str(error)
    return None


def bench_phantoms(stream: int, count: int, reachable_only: bool = True,
                   ) -> tuple[list[BenchPhantom], dict[int, str]]:
    """The first `count` draws of `stream` that are unseen by the UNet and (unless
    reachable_only is false: images only) reachable, and why each draw before the last was
    skipped ({k: reason}). RuntimeError if fewer than `count` are found in
    MAX_DRAWS_PER_PHANTOM · count draws."""
    excluded = training_phantom_seeds()
    found: list[BenchPhantom] = []
    skipped: dict[int, str] = {}
    for k in range(MAX_DRAWS_PER_PHANTOM * max(count, 1)):
        if len(found) == count:
            return found, skipped
        spec = phantom_spec(stream, k)
        if spec["seed"] in excluded:
            skipped[k] = f"seed {spec['seed']} is a UNet training phantom's"
        elif reachable_only and (reason := unreachable_reason(spec)) is not None:
            skipped[k] = f"oracle path refused: {reason}"
        else:
            found.append(BenchPhantom(k, spec["name"], spec))
    if len(found) < count:
        raise RuntimeError(f"stream {stream}: only {len(found)} of {count} phantoms in "
                           f"{MAX_DRAWS_PER_PHANTOM * count} draws (skipped: {skipped})")
    return found, skipped
