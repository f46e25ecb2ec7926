"""Randomised phantoms and ultrasound appearance for segmentation training (`--randomize`) and
for benchmarks on plants that differ.

Every randomised quantity and its range is in PHANTOM_RANGES / PLANT_RANGES / ULTRASOUND_RANGES
below (uniform draws; a range for a list field draws each element independently). A drawn phantom
is kept only if its anatomy is consistent (check_anatomy): vessels below the skin and above the
table, clear of the bone and of each other, inside the arm's cross-section.

PLANT_RANGES (tissue mechanics and the simulated robot's errors, phantom spec `tissue:` and
`plant:`) are drawn from a generator of their own, seeded from the drawn phantom's seed, so the
anatomy and appearance drawn for a given generator do not depend on which plant fields exist.
"""

from __future__ import annotations

import numpy as np
import yaml

from robdvt import _core
from robdvt.runtime.controller_process import DEFAULT_PHANTOM

DEPTH_PRESETS_M = tuple(_core.ULTRASOUND_DEPTH_PRESETS)

# Phantom spec fields (docs/design.md "Phantom spec"; SI units).
PHANTOM_RANGES: dict[str, tuple[float, float]] = {
    "arm.length": (0.28, 0.38),              # m
    "arm.radius.proximal": (0.038, 0.052),   # m
    "arm.radius.taper": (0.75, 0.95),        # distal / proximal radius
    "arm.flatten": (0.75, 0.95),
    "arm.yaw_deg": (80.0, 100.0),            # deg, the arm stays in front of the robot
    "arm.origin.x": (0.47, 0.53),            # m
    "arm.bumps.count": (6, 16),
    "arm.bumps.amplitude": (0.001, 0.004),   # m
    "arm.bumps.width": (0.012, 0.03),        # m (1σ)
    "arm.stiffness": (800.0, 2500.0),        # N/m
    "vein.radius": (0.0022, 0.0040),         # m
    "vein.depth": (0.009, 0.020),            # m, each of 3 control points
    "vein.lateral": (-0.014, 0.014),         # m, each of 3 control points
    "vein.collapse_force": (2.5, 6.0),       # N
    "artery.radius": (0.0016, 0.0028),       # m
    "artery.lateral_from_vein": (0.006, 0.011),  # m, either side
    "artery.depth_from_vein": (0.002, 0.006),    # m
    "thrombi.count": (0, 2),
    "thrombi.length": (0.08, 0.2),           # fraction of the arm
    "thrombi.residual_open": (0.4, 1.0),
}

# Tissue mechanics and plant errors (cpp/include/robdvt/sim/phantom_spec.h documents each).
PLANT_RANGES: dict[str, tuple[float, float]] = {
    "tissue.growth": (20.0, 100.0),                  # 1/m; needs arm.stiffness > 6 N × growth (≥ 800 N/m)
    "tissue.relaxation.fraction": (0.05, 0.3),       # of the order Zheng & Mak (1999) report for limbs
    "tissue.relaxation.time_constant": (0.3, 3.0),   # s (they report 0.05–8.9 s)
    "tissue.variation.along": (0.0, 0.25),
    "tissue.variation.around": (0.0, 0.15),
    "plant.friction.scale": (0.7, 1.3),              # × Gaz et al.'s Coulomb friction, each joint
    "plant.payload_error.mass": (-0.01, 0.01),       # kg
    "plant.payload_error.com": (-0.005, 0.005),      # m, each axis in S
}
PLANT_SEED_SALT = 0x706C616E74  # "plant"

# robdvt._core.UltrasoundSimulator params (ultrasound_simulator.h documents each).
ULTRASOUND_RANGES: dict[str, tuple[float, float]] = {
    "skin_thickness": (0.0008, 0.0018),
    "fat_thickness": (0.003, 0.007),
    "fat_variation": (0.1, 0.4),
    "bone_height_ratio": (0.2, 0.3),
    "bone_radius_ratio": (0.12, 0.18),
    "echo_fat": (0.2, 0.45),
    "echo_muscle": (0.8, 1.2),
    "echo_clot": (0.25, 0.6),
    "attenuation_muscle": (800.0, 1200.0),
    "tgc_db_per_m": (700.0, 950.0),
    "gain_db": (-6.0, 6.0),                  # brightness
    "dynamic_range_db": (50.0, 70.0),        # contrast
    "speckle": (0.7, 1.0),
    "psf_axial_sigma": (0.00015, 0.00025),
    "psf_lateral_sigma": (0.00016, 0.0003),
}

MIN_CLEARANCE = 0.001  # m between vessels, bone, skin and table
MAX_ATTEMPTS = 200


def _uniform(rng: np.random.Generator, key: str, table: dict[str, tuple[float, float]]) -> float:
    lo, hi = table[key]
    return float(rng.uniform(lo, hi))


def random_phantom_spec(base: dict, rng: np.random.Generator) -> dict:
    """A spec dict (layout of _core.load_phantom_spec) with the PHANTOM_RANGES and PLANT_RANGES
    fields drawn."""
    spec = {key: (dict(value) if isinstance(value, dict) else value) for key, value in base.items()}
    arm = dict(spec["arm"])
    r = PHANTOM_RANGES
    arm["length"] = _uniform(rng, "arm.length", r)
    proximal = _uniform(rng, "arm.radius.proximal", r)
    arm["radius"] = [proximal, proximal * _uniform(rng, "arm.radius.taper", r)]
    arm["flatten"] = _uniform(rng, "arm.flatten", r)
    arm["yaw_deg"] = _uniform(rng, "arm.yaw_deg", r)
    arm["origin"] = [_uniform(rng, "arm.origin.x", r), base["arm"]["origin"][1], base["arm"]["origin"][2]]
    lo, hi = r["arm.bumps.count"]
    arm["bumps"] = {
        "count": int(rng.integers(lo, hi + 1)),
        "amplitude": _uniform(rng, "arm.bumps.amplitude", r),
        "width": _uniform(rng, "arm.bumps.width", r),
    }
    arm["stiffness"] = _uniform(rng, "arm.stiffness", r)
    spec["arm"] = arm
    spec["vein"] = {
        "radius": _uniform(rng, "vein.radius", r),
        "depth": [_uniform(rng, "vein.depth", r) for _ in range(3)],
        "lateral": [_uniform(rng, "vein.lateral", r) for _ in range(3)],
        "collapse_force": _uniform(rng, "vein.collapse_force", r),
    }
    spec["artery"] = {
        "radius": _uniform(rng, "artery.radius", r),
        "lateral_from_vein": float(rng.choice([-1.0, 1.0])) * _uniform(rng, "artery.lateral_from_vein", r),
        "depth_from_vein": _uniform(rng, "artery.depth_from_vein", r),
    }
    lo, hi = r["thrombi.count"]
    thrombi = []
    for _ in range(int(rng.integers(lo, hi + 1))):
        length = _uniform(rng, "thrombi.length", r)
        start = float(rng.uniform(0.05, 0.95 - length))
        thrombi.append({"from": start, "to": start + length,
                        "residual_open": _uniform(rng, "thrombi.residual_open", r)})
    spec["thrombi"] = thrombi
    spec["seed"] = int(rng.integers(0, 2**31 - 1))
    spec["name"] = f"random-{spec['seed']}"
    return random_plant(spec, np.random.default_rng(spec["seed"] ^ PLANT_SEED_SALT))


def random_plant(spec: dict, rng: np.random.Generator) -> dict:
    """`spec` with the PLANT_RANGES fields (tissue, friction, payload error) drawn from `rng`."""
    r = PLANT_RANGES
    out = dict(spec)
    tissue = dict(spec["tissue"])
    tissue["growth"] = _uniform(rng, "tissue.growth", r)
    tissue["relaxation"] = {
        "fraction": _uniform(rng, "tissue.relaxation.fraction", r),
        "time_constant": _uniform(rng, "tissue.relaxation.time_constant", r),
    }
    tissue["variation"] = {
        "along": _uniform(rng, "tissue.variation.along", r),
        "around": _uniform(rng, "tissue.variation.around", r),
    }
    out["tissue"] = tissue
    plant = dict(spec["plant"])
    friction = dict(plant["friction"])
    friction["coulomb"] = [c * _uniform(rng, "plant.friction.scale", r) for c in friction["coulomb"]]
    plant["friction"] = friction
    plant["payload_error"] = {
        "mass": _uniform(rng, "plant.payload_error.mass", r),
        "com": [_uniform(rng, "plant.payload_error.com", r) for _ in range(3)],
    }
    out["plant"] = plant
    return out


def random_ultrasound_params(rng: np.random.Generator) -> _core.UltrasoundParams:
    """UltrasoundSimulator params with the ULTRASOUND_RANGES fields drawn (others default)."""
    params = _core.UltrasoundParams()
    for key in ULTRASOUND_RANGES:
        setattr(params, key, _uniform(rng, key, ULTRASOUND_RANGES))
    params.seed = int(rng.integers(0, 2**31 - 1))
    return params


# libyaml's emitter when PyYAML has it: the same text as yaml.safe_dump's, at a fifth of the CPU
# (a random draw emits every spec it tries, and most are refused).
SPEC_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def phantom_from_spec(spec: dict) -> _core.Phantom:
    text = yaml.dump(spec, Dumper=SPEC_DUMPER, sort_keys=False)
    return _core.Phantom.from_yaml(text, spec.get("name", "<random>"))


def check_anatomy(phantom: _core.Phantom, params: _core.UltrasoundParams,
                  samples: int = 41) -> str | None:
    """None if the anatomy is consistent along the whole arm, else the first problem found."""
    spec = phantom.spec
    origin = np.asarray(spec["arm"]["origin"])
    axis = np.asarray(phantom.axis_direction)
    flatten = spec["arm"]["flatten"]
    r_vein, r_artery = spec["vein"]["radius"], spec["artery"]["radius"]
    separation = np.hypot(spec["artery"]["lateral_from_vein"], spec["artery"]["depth_from_vein"])
    if separation < r_vein + r_artery + MIN_CLEARANCE:
        return f"vein and artery overlap (centres {separation * 1e3:.1f} mm apart)"
    table = phantom.table_height
    ids = phantom.vein_ids
    for t in np.linspace(0.0, 1.0, samples):
        radius = float(phantom.arm_radius(t))
        bone_centre = origin + axis * t * spec["arm"]["length"]
        bone_centre[2] = table + params.bone_height_ratio * flatten * radius
        bone_radius = params.bone_radius_ratio * radius
        vessels = [(f"vein {ids[k]}", phantom.vein_center_of(k, t), float(phantom.vein_radius_of(k, t)))
                   for k in range(phantom.vein_count) if phantom.vein_exists(k, t)]
        vessels.append(("artery", phantom.artery_center(t), r_artery * (1 + spec["artery"]["pulse"])))
        for name, centre, vessel_radius in vessels:
            centre = np.asarray(centre)
            offset = centre - bone_centre
            across = offset - offset.dot(axis) * axis
            if np.linalg.norm(across) < bone_radius + vessel_radius + MIN_CLEARANCE:
                return f"{name} meets the bone at t={t:.2f}"
            if centre[2] - vessel_radius < table + 0.002:
                return f"{name} too close to the table at t={t:.2f}"
            if abs(float(phantom.lateral_of_point(centre))) + vessel_radius > 0.75 * radius:
                return f"{name} outside the arm's core at t={t:.2f}"
            skin = float(phantom.surface_height(centre[0], centre[1]))
            if skin - centre[2] < vessel_radius + 0.002:
                return f"{name} too shallow at t={t:.2f}"
    return None


def random_phantom(base: dict, rng: np.random.Generator, variants=(), draw_variants: bool = False,
                   ) -> tuple[_core.Phantom, dict, _core.UltrasoundParams]:
    """(phantom, spec dict, ultrasound params) with consistent anatomy, with `variants` (VARIANTS
    names) or, with draw_variants, each variant with VARIANT_PROBABILITY. Raises RuntimeError if
    MAX_ATTEMPTS draws all fail (the ranges above would then be inconsistent)."""
    wanted = check_variants(variants)
    problem = None
    for _ in range(MAX_ATTEMPTS):
        spec = random_phantom_spec(base, rng)
        params = random_ultrasound_params(rng)
        variant_rng = np.random.default_rng(spec["seed"] ^ VARIANT_SEED_SALT)
        chosen = wanted
        if draw_variants:
            chosen = tuple(name for name in VARIANTS if variant_rng.random() < VARIANT_PROBABILITY)
        if chosen:
            spec = apply_variants(spec, chosen, variant_rng)
            spec["name"] = "-".join([spec["name"], *chosen])
        try:
            phantom = phantom_from_spec(spec)
        except ValueError as error:  # _core.PhantomSpecError: the spec's own consistency rules
            problem = str(error)
            continue
        problem = check_anatomy(phantom, params)
        if problem is None:
            return phantom, spec, params
    raise RuntimeError(f"no consistent random phantom in {MAX_ATTEMPTS} draws (last: {problem})")


BENCH_STREAM = 2026           # the exam benchmark's phantoms: default_rng([BENCH_STREAM, seed])
SEGMENTATION_STREAM = 4004    # the segmentation benchmark's (robdvt.bench.phantoms.STREAMS)


def bench_phantom(seed: int, variants=None, stream: int = BENCH_STREAM,
                  ) -> tuple[_core.Phantom, dict, _core.UltrasoundParams]:
    """The benchmarks' phantom number `seed` (a non-negative integer) of `stream`: its variants
    drawn as the benchmarks draw them, or exactly `variants` when given (`robdvt phantom random
    --seed N` is the exam benchmark's N-th draw)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"--seed: expected a non-negative integer, got {seed!r}")
    base = _core.load_phantom_spec(str(DEFAULT_PHANTOM))
    rng = np.random.default_rng([stream, int(seed)])
    if variants is None:
        return random_phantom(base, rng, draw_variants=True)
    return random_phantom(base, rng, variants)


# ------------------------------------------------------------------------------- variants
# Anatomy and imaging as a clinician meets them, drawn on top of a random_phantom_spec draw from a
# generator of their own (VARIANT_SEED_SALT ^ the drawn phantom's seed): a draw without variants is
# exactly what it was before variants existed (the other benchmarks' phantoms keep their anatomy).
VARIANTS: dict[str, str] = {
    "paired": "a second vein on the artery's other side (venae comitantes)",
    "merge": "a tributary on the target vein's far side that merges into it over a short segment",
    "tortuous": "the target vein winds: 7–11 control points, ±4–8 mm across the arm",
    "deep": "a large upper arm with the veins 25–35 mm below the skin",
    "partial": "at least one non-occlusive thrombus that lets its lumen shrink part-way "
               "(compliance 0.3–0.7)",
    "coupling": "one or two skin patches without gel under the scan path",
    "presets": "the scanner's imaging depth and gain presets",
}
VARIANT_PROBABILITY = 0.5   # each variant, independently, when none are asked for
VARIANT_SEED_SALT = 0x76617269616E74  # "variant"

VARIANT_RANGES: dict[str, tuple[float, float]] = {
    "vein.radius": (0.0015, 0.005),             # m, every vein of a variant phantom
    "other.collapse_force": (1.0, 3.0),         # N: off the image centre a vein feels less of
                                                # the probe (w ≈ 0.4–0.8): it still closes at 12 N
    "paired.artery.lateral_from_vein": (0.004, 0.006),    # m, the artery between the pair
    "paired.depth_offset": (-0.002, 0.003),     # m, the pair's depth against the target's
    "paired.jitter": (-0.002, 0.002),           # m, per control point, across the arm
    "merge.start": (0.25, 0.55),                # fraction of the arm where the tributary joins
    "merge.length": (0.06, 0.12),               # fraction of the arm over which the two part
    "merge.lateral": (0.007, 0.012),            # m from the target vein, away from the artery
    "tortuous.points": (7, 11),
    "tortuous.amplitude": (0.004, 0.008),       # m across the arm
    "tortuous.depth_jitter": (-0.002, 0.002),   # m
    "deep.depth": (0.025, 0.035),               # m below the skin
    "deep.arm.radius.proximal": (0.055, 0.065), # m
    "deep.arm.flatten": (0.85, 0.95),
    "deep.artery.depth_from_vein": (-0.002, 0.002),  # m: beside the deep vein, as deep
    "partial.compliance": (0.3, 0.7),
    "partial.residual_open": (0.6, 1.0),
    "coupling.count": (1, 2),
    "coupling.length": (0.05, 0.15),            # fraction of the arm
    "coupling.width": (0.008, 0.02),            # m across the arm
    "coupling.offset": (-0.02, 0.02),           # m, the patch's centre from the target vein
    "coupling.gap": (0.0005, 0.003),            # m of indentation that couples under the patch
}
GAIN_PRESETS_DB = (-6.0, -3.0, 3.0, 6.0)  # a preset other than the default 0 dB
DEPTH_MARGIN = 0.008  # m: a depth preset shows the deepest vessel's far wall and this much more


def check_variants(variants) -> tuple[str, ...]:
    """The variant names, validated (ValueError naming the unknown one and the known ones)."""
    names = tuple(variants)
    for name in names:
        if name not in VARIANTS:
            raise ValueError(f"variant {name!r}: expected one of {', '.join(VARIANTS)}")
    return tuple(name for name in VARIANTS if name in names)


def variants_of(spec: dict) -> tuple[str, ...]:
    """The variants a spec shows, read from its anatomy (the inverse of apply_variants)."""
    found = []
    others = spec.get("other_veins", [])
    if any(not vein.get("merge_into") for vein in others):
        found.append("paired")
    if any(vein.get("merge_into") for vein in others):
        found.append("merge")
    if len(spec["vein"]["depth"]) > 3:
        found.append("tortuous")
    if min(spec["vein"]["depth"]) >= VARIANT_RANGES["deep.depth"][0]:
        found.append("deep")
    if any(t.get("compliance", 0.0) > 0.0 for t in spec.get("thrombi", [])):
        found.append("partial")
    if spec.get("coupling_loss"):
        found.append("coupling")
    ultrasound = spec.get("ultrasound", {})
    if ultrasound.get("depth", 0.055) != 0.055 or ultrasound.get("gain_db", 0.0) != 0.0:
        found.append("presets")
    return tuple(found)


def _draw(rng: np.random.Generator, key: str) -> float:
    return _uniform(rng, key, VARIANT_RANGES)


def apply_variants(spec: dict, variants: tuple[str, ...], rng: np.random.Generator) -> dict:
    """`spec` (a random_phantom_spec draw) with the anatomy of `variants` drawn from `rng`."""
    out = {key: (dict(value) if isinstance(value, dict) else value) for key, value in spec.items()}
    vein = dict(out["vein"])
    vein["id"] = "target"
    vein["radius"] = _draw(rng, "vein.radius")
    artery = dict(out["artery"])
    side = 1.0 if artery["lateral_from_vein"] > 0 else -1.0  # the artery's side of the target vein
    if "deep" in variants:
        artery["depth_from_vein"] = _draw(rng, "deep.artery.depth_from_vein")
        arm = dict(out["arm"])
        proximal = _draw(rng, "deep.arm.radius.proximal")
        arm["radius"] = [proximal, proximal * arm["radius"][1] / arm["radius"][0]]
        arm["flatten"] = _draw(rng, "deep.arm.flatten")
        out["arm"] = arm
        vein["depth"] = [_draw(rng, "deep.depth") for _ in vein["depth"]]
    if "tortuous" in variants:
        lo, hi = VARIANT_RANGES["tortuous.points"]
        points = int(rng.integers(lo, hi + 1))
        t = np.linspace(0.0, 1.0, points)
        base_lateral = np.interp(t, np.linspace(0, 1, len(vein["lateral"])), vein["lateral"])
        base_depth = np.interp(t, np.linspace(0, 1, len(vein["depth"])), vein["depth"])
        amplitude = _draw(rng, "tortuous.amplitude")
        waves = float(rng.uniform(1.5, 3.0))
        phase = float(rng.uniform(0.0, 2 * np.pi))
        vein["lateral"] = (base_lateral + amplitude * np.sin(2 * np.pi * waves * t + phase)).tolist()
        vein["depth"] = (base_depth + rng.uniform(*VARIANT_RANGES["tortuous.depth_jitter"],
                                                  points)).tolist()
    others = []
    if "paired" in variants:
        artery["lateral_from_vein"] = side * _draw(rng, "paired.artery.lateral_from_vein")
        offset = 2.0 * artery["lateral_from_vein"]
        depth_offset = _draw(rng, "paired.depth_offset")
        others.append({
            "id": "paired",
            "radius": _draw(rng, "vein.radius"),
            "depth": [d + depth_offset for d in vein["depth"]],
            "lateral": [u + offset + _draw(rng, "paired.jitter") for u in vein["lateral"]],
            "collapse_force": _draw(rng, "other.collapse_force"),
            "from": 0.0, "to": 1.0,
        })
    if "merge" in variants:
        start = _draw(rng, "merge.start")
        others.append({
            "id": "tributary",
            "radius": _draw(rng, "vein.radius"),
            "depth": [d + _draw(rng, "paired.depth_offset") for d in vein["depth"]],
            "lateral": [u - side * _draw(rng, "merge.lateral") for u in vein["lateral"]],
            "collapse_force": _draw(rng, "other.collapse_force"),
            "from": start, "to": 1.0,
            "merge_into": vein["id"], "merge_length": _draw(rng, "merge.length"),
        })
    out["vein"], out["artery"], out["other_veins"] = vein, artery, others
    veins = [vein, *others]
    thrombi = []
    for thrombus in out["thrombi"]:
        host = veins[int(rng.integers(0, len(veins)))]
        thrombus = {**thrombus, "vein": host["id"],
                    "from": max(thrombus["from"], host.get("from", 0.0))}
        if thrombus["to"] > thrombus["from"]:
            thrombi.append(thrombus)
    if "partial" in variants:
        if not thrombi:
            length = _uniform(rng, "thrombi.length", PHANTOM_RANGES)
            start = float(rng.uniform(0.1, 0.9 - length))
            thrombi.append({"from": start, "to": start + length, "vein": vein["id"]})
        for thrombus in thrombi[:max(1, len(thrombi) // 2 + 1)]:
            thrombus["compliance"] = _draw(rng, "partial.compliance")
            thrombus["residual_open"] = _draw(rng, "partial.residual_open")
    out["thrombi"] = thrombi
    if "coupling" in variants:
        lo, hi = VARIANT_RANGES["coupling.count"]
        patches = []
        for _ in range(int(rng.integers(lo, hi + 1))):
            length = _draw(rng, "coupling.length")
            start = float(rng.uniform(out["stickers"]["start"], out["stickers"]["end"] - length))
            centre = float(np.mean(vein["lateral"])) + _draw(rng, "coupling.offset")
            width = _draw(rng, "coupling.width")
            patches.append({"from": start, "to": start + length,
                            "lateral": [centre - width / 2, centre + width / 2],
                            "gap": _draw(rng, "coupling.gap")})
        out["coupling_loss"] = patches
    if "presets" in variants:
        deepest = max(max(v["depth"]) + v["radius"] for v in veins) + artery["depth_from_vein"]
        depths = [d for d in DEPTH_PRESETS_M if d >= deepest + DEPTH_MARGIN]
        out["ultrasound"] = {"depth": float(rng.choice(depths)),
                             "gain_db": float(rng.choice(GAIN_PRESETS_DB))}
    return out
