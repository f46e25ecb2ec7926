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


def phantom_from_spec(spec: dict) -> _core.Phantom:
    return _core.Phantom.from_yaml(yaml.safe_dump(spec, sort_keys=False), spec.get("name", "<random>"))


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
    for t in np.linspace(0.0, 1.0, samples):
        radius = float(phantom.arm_radius(t))
        bone_centre = origin + axis * t * spec["arm"]["length"]
        bone_centre[2] = table + params.bone_height_ratio * flatten * radius
        bone_radius = params.bone_radius_ratio * radius
        if float(phantom.vein_depth(t)) < r_vein + 0.002:
            return f"vein too shallow at t={t:.2f}"
        for name, centre, vessel_radius in (("vein", phantom.vein_center(t), r_vein),
                                            ("artery", phantom.artery_center(t), r_artery)):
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


def random_phantom(base: dict, rng: np.random.Generator) -> tuple[_core.Phantom, dict,
                                                                 _core.UltrasoundParams]:
    """(phantom, spec dict, ultrasound params) with consistent anatomy. Raises RuntimeError if
    MAX_ATTEMPTS draws all fail (the ranges above would then be inconsistent)."""
    problem = None
    for _ in range(MAX_ATTEMPTS):
        spec = random_phantom_spec(base, rng)
        params = random_ultrasound_params(rng)
        try:
            phantom = phantom_from_spec(spec)
        except ValueError as error:  # _core.PhantomSpecError: the spec's own consistency rules
            problem = str(error)
            continue
        problem = check_anatomy(phantom, params)
        if problem is None:
            return phantom, spec, params
    raise RuntimeError(f"no consistent random phantom in {MAX_ATTEMPTS} draws (last: {problem})")
