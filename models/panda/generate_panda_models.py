"""Generate the Franka Panda + ultrasound-probe tool models from one table.

Writes three files from the tables below:
  models/panda/panda.urdf                 for KDL (urdfdom + kdl_parser)
  models/panda/panda.xml                  MJCF for MuJoCo 2.2.2
  cpp/include/robdvt/robot/panda_limits.h joint limits for the C++ core

Run `python models/panda/generate_panda_models.py` to (re)write them, or with `--check` to exit
non-zero when a committed file differs from what this script would write.

Frames (docs/design.md): B = panda_link0, F = panda_link8 (the flange, without the Franka hand's
-45 degree rotation), S = ft_sensor (tool-side face of the F/T sensor), P = probe_tcp (centre of
the transducer face, z_P into the tissue, x_P scan direction, y_P along the array), C =
camera_optical (z forward, x right, y down). SI units, angles in rad.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[2]
URDF_PATH = REPO_ROOT / "models/panda/panda.urdf"
MJCF_PATH = REPO_ROOT / "models/panda/panda.xml"
LIMITS_HEADER_PATH = REPO_ROOT / "cpp/include/robdvt/robot/panda_limits.h"

# ---------------------------------------------------------------------------------------------
# Franka's published kinematics, modified DH (Craig): T_{i-1,i} = Rx(alpha) Tx(a) Rz(q_i) Tz(d).
# Rows: joint i -> (a_{i-1} m, d_i m, alpha_{i-1} rad).
DH_TABLE = (
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -math.pi / 2),
    (0.0, 0.316, math.pi / 2),
    (0.0825, 0.0, math.pi / 2),
    (-0.0825, 0.384, -math.pi / 2),
    (0.0, 0.0, math.pi / 2),
    (0.088, 0.0, math.pi / 2),
)
FLANGE_D = 0.107  # m, link7 -> flange (panda_link8) along z_7

# Joint limits (Franka datasheet / libfranka).
Q_MIN = (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)  # rad
Q_MAX = (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)  # rad
DQ_MAX = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)  # rad/s
TAU_MAX = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)  # N m
TAU_RATE_MAX = (1000.0,) * 7  # N m / s
READY_POSE = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)  # rad

# Numerical armature and joint damping, MuJoCo only: what the ideal plant (phantom spec
# `plant: {ideal: true}`) simulates. Neither is the robot's: the realistic plant replaces the
# armature with plant.rotor_inertia and the damping with plant.friction (cpp/include/robdvt/sim/
# phantom_spec.h). Some armature is needed because the wrist joints carry only the 0.3 kg tool
# (joint 7: 0.005 kg m^2) and the controller's Cartesian damping (15 N m s/rad about the probe
# axis) would make the 1 ms semi-implicit Euler step unstable (D dt / I > 2); some damping because
# the paper's contact null space (K_p^q = 1e-3 N m/rad) leaves the elbow otherwise undamped. The
# world integrates the damping explicitly, on the motor side of the joint torque sensor. Like
# libfranka's model, the controller's KDL model is the rigid-body part alone.
JOINT_ARMATURE = 0.1  # kg m^2
JOINT_DAMPING = 0.1  # N m s / rad
GRAVITY = 9.81  # m/s^2 along -z_B


@dataclass(frozen=True)
class Inertial:
    """Rigid-body inertia: mass (kg), centre of mass (m) and inertia about it (kg m^2), both in
    the body's own frame."""

    mass: float
    com: tuple[float, float, float]
    inertia: np.ndarray  # 3x3, about the centre of mass


def tensor(ixx: float, iyy: float, izz: float, ixy: float, ixz: float, iyz: float) -> np.ndarray:
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


# Identified inertial model of links 1..7 in the DH link frames: Gaz, Cognetti, Oliva,
# Robuffo Giordano, De Luca, "Dynamic identification of the Franka Emika Panda robot with
# retrieval of feasible parameters using penalty-based optimization", IEEE RA-L 2019 (the values
# franka_description publishes). tensor(ixx, iyy, izz, ixy, ixz, iyz) about the centre of mass.
LINK_INERTIALS = (
    Inertial(4.970684, (3.875e-03, 2.081e-03, -4.762e-02),
             tensor(7.0337e-01, 7.0661e-01, 9.1170e-03, -1.3900e-04, 6.7720e-03, 1.9169e-02)),
    Inertial(0.646926, (-3.141e-03, -2.872e-02, 3.495e-03),
             tensor(7.9620e-03, 2.8110e-02, 2.5995e-02, -3.9250e-03, 1.0254e-02, 7.0400e-04)),
    Inertial(3.228604, (2.7518e-02, 3.9252e-02, -6.6502e-02),
             tensor(3.7242e-02, 3.6155e-02, 1.0830e-02, -4.7610e-03, -1.1396e-02, -1.2805e-02)),
    Inertial(3.587895, (-5.317e-02, 1.04419e-01, 2.7454e-02),
             tensor(2.5853e-02, 1.9552e-02, 2.8323e-02, 7.7960e-03, -1.3320e-03, 8.6410e-03)),
    Inertial(1.225946, (-1.1953e-02, 4.1065e-02, -3.8437e-02),
             tensor(3.5549e-02, 2.9474e-02, 8.6270e-03, -2.1170e-03, -4.0370e-03, 2.2900e-04)),
    Inertial(1.666555, (6.0149e-02, -1.4117e-02, -1.0517e-02),
             tensor(1.9640e-03, 4.3540e-03, 5.4330e-03, 1.0900e-04, -1.1580e-03, 3.4100e-04)),
    Inertial(0.735522, (1.0517e-02, -4.252e-03, 6.1597e-02),
             tensor(1.2516e-02, 1.0027e-02, 4.8150e-03, -4.2800e-04, -1.1960e-03, -7.4100e-04)),
)


# ---------------------------------------------------------------------------------------------
# Tool: flange -> F/T sensor -> probe holder + linear probe (+ camera); handle on the flange side.
# Each part is a solid primitive: it is both a MuJoCo geom and a term of its body's inertia.
@dataclass(frozen=True)
class Part:
    kind: str  # "box" (half sizes) or "cylinder" (radius, half length) along the body's z
    size: tuple[float, ...]
    pos: tuple[float, float, float]  # centre in the body frame, m
    mass: float  # kg
    material: str
    axis: str = "z"  # cylinder axis: "x" or "z"

    def inertia(self) -> np.ndarray:
        """Inertia about the part's own centre, body axes, kg m^2."""
        m = self.mass
        if self.kind == "box":
            x, y, z = (2 * s for s in self.size)
            return np.diag([m * (y * y + z * z), m * (x * x + z * z), m * (x * x + y * y)]) / 12
        r, h = self.size[0], 2 * self.size[1]
        radial = m * (3 * r * r + h * h) / 12
        return np.diag([m * r * r / 2, radial, radial] if self.axis == "x"
                       else [radial, radial, m * r * r / 2])


def composite(parts: tuple[Part, ...]) -> Inertial:
    """One rigid body made of solid parts (parallel-axis theorem), rounded to 12 significant
    digits so the files stay readable (both models carry the same rounded numbers)."""
    mass = sum(p.mass for p in parts)
    com = sum(p.mass * np.array(p.pos) for p in parts) / mass
    inertia = np.zeros((3, 3))
    for p in parts:
        r = np.array(p.pos) - com
        inertia += p.inertia() + p.mass * (r @ r * np.eye(3) - np.outer(r, r))
    rounded = np.vectorize(lambda v: float(f"{v:.12g}"))
    return Inertial(float(rounded(mass)), tuple(float(c) for c in rounded(com)), rounded(inertia))


FT_THICKNESS = 0.016  # m, ATI Mini45-like; S is its tool-side face
TCP_FROM_S = 0.154  # m, so the transducer face (P) is 0.170 m beyond the flange
PROBE_FACE = (0.010, 0.0375)  # m, transducer face along x_P, y_P
CAMERA_OFFSET_Y = 0.060  # m, camera centre sideways (+y_S) from the probe axis
CAMERA_CENTRE_Z = 0.050  # m, camera centre along z_S
CAMERA_DEPTH = 0.025  # m, D435-like box depth along its optical axis
HANDLE_POS = (0.0, -0.050, 0.010)  # m, hand-contact point in F, flange side of the F/T sensor

FT_PARTS = (Part("cylinder", (0.0225, FT_THICKNESS / 2), (0.0, 0.0, -FT_THICKNESS / 2), 0.09,
                 "tool_metal"),)
PROBE_PARTS = (  # holder + probe, 0.25 kg, in S
    Part("cylinder", (0.030, 0.004), (0.0, 0.0, 0.004), 0.03, "tool_metal"),  # adapter plate
    Part("box", (0.020, 0.028, 0.020), (0.0, 0.0, 0.028), 0.06, "tool_dark"),  # clamp
    Part("box", (0.010, 0.010, 0.003), (0.0, 0.038, CAMERA_CENTRE_Z), 0.01, "tool_dark"),  # arm
    Part("box", (0.013, 0.023, 0.050), (0.0, 0.0, 0.070), 0.12, "probe_body"),  # housing
    Part("box", (PROBE_FACE[0] / 2, PROBE_FACE[1] / 2, 0.017), (0.0, 0.0, TCP_FROM_S - 0.017),
         0.03, "probe_body"),  # head, its face (the transducer) at P
)
CAMERA_PARTS = (Part("box", (0.045, 0.0125, CAMERA_DEPTH / 2), (0.0, 0.0, 0.0), 0.07,
                     "tool_dark"),)  # D435-like, in camera_link (its centre)
HANDLE_PARTS = (  # in handle frame: grip bar along x_F and its bracket to the flange
    Part("cylinder", (0.012, 0.030), (0.0, 0.0, 0.0), 0.04, "tool_grip", axis="x"),
    Part("box", (0.010, 0.012, 0.005), (0.0, 0.024, 0.0), 0.02, "tool_metal"),
)

CAMERA_FY = 615.0  # px, D435 colour at 640x480
CAMERA_HEIGHT_PX = 480
CAMERA_FOVY_DEG = math.degrees(2 * math.atan(CAMERA_HEIGHT_PX / 2 / CAMERA_FY))

# Capsules approximating the links, in each link frame: (from, to, radius, material).
LINK_CAPSULES = {
    "panda_link0": (((0.0, 0.0, 0.07), (0.0, 0.0, 0.14), 0.07, "panda_white"),
                    ((-0.10, 0.0, 0.05), (-0.05, 0.0, 0.05), 0.05, "panda_grey")),
    "panda_link1": (((0.0, 0.0, -0.20), (0.0, 0.0, -0.05), 0.06, "panda_white"),),
    "panda_link2": (((0.0, 0.0, -0.06), (0.0, 0.0, 0.06), 0.06, "panda_grey"),
                    ((0.0, -0.04, 0.0), (0.0, -0.19, 0.0), 0.055, "panda_white")),
    "panda_link3": (((0.0, 0.0, -0.14), (0.0, 0.0, -0.02), 0.055, "panda_white"),
                    ((0.0, 0.0, 0.0), (0.0825, 0.0, 0.0), 0.05, "panda_white")),
    "panda_link4": (((0.0, 0.0, -0.05), (0.0, 0.0, 0.05), 0.055, "panda_grey"),
                    ((0.0, 0.0, 0.0), (-0.0825, 0.10, 0.0), 0.05, "panda_white")),
    "panda_link5": (((0.0, 0.0, -0.26), (0.0, 0.0, -0.05), 0.045, "panda_white"),
                    ((0.0, 0.08, -0.12), (0.0, 0.08, -0.23), 0.03, "panda_white")),
    "panda_link6": (((0.0, 0.0, -0.05), (0.0, 0.0, 0.04), 0.05, "panda_grey"),
                    ((0.0, 0.0, 0.0), (0.088, 0.0, 0.0), 0.045, "panda_white")),
    "panda_link7": (((0.0, 0.0, 0.02), (0.0, 0.0, 0.067), 0.04, "panda_grey"),),
}

MATERIALS = {
    "panda_white": "0.93 0.93 0.92 1",
    "panda_grey": "0.35 0.36 0.38 1",
    "tool_metal": "0.62 0.63 0.66 1",
    "tool_dark": "0.16 0.16 0.18 1",
    "tool_grip": "0.20 0.35 0.60 1",
    "probe_body": "0.82 0.84 0.88 1",
}


# ---------------------------------------------------------------------------------------------
def check_inertial(name: str, inertial: Inertial) -> None:
    """A physically valid rigid body: positive mass, symmetric positive-definite inertia whose
    principal moments satisfy the triangle inequality."""
    tensor_ = inertial.inertia
    if inertial.mass <= 0:
        raise ValueError(f"{name}: mass {inertial.mass} kg is not positive")
    if not np.allclose(tensor_, tensor_.T, rtol=0, atol=1e-15):
        raise ValueError(f"{name}: inertia is not symmetric")
    moments = np.linalg.eigvalsh(tensor_)
    if moments[0] <= 0:
        raise ValueError(f"{name}: inertia is not positive definite (moments {moments})")
    if moments[0] + moments[1] < moments[2]:
        raise ValueError(f"{name}: principal moments {moments} violate the triangle inequality")


def num(x: float) -> str:
    """Shortest text that reads back as the same double."""
    x = float(x)
    return "0" if x == 0 else repr(x)


def vec(values) -> str:
    return " ".join(num(v) for v in values)


def dh_origin(a: float, d: float, alpha: float) -> tuple[tuple[float, ...], float]:
    """Modified DH (a, d, alpha) as the child frame's origin in the parent frame and its
    rotation angle about the parent's x axis."""
    s, c = math.sin(alpha), math.cos(alpha)
    return (a, -s * d if abs(s) > 1e-12 else 0.0, c * d if abs(c) > 1e-12 else 0.0), alpha


@dataclass(frozen=True)
class FixedBody:
    name: str
    parent: str
    pos: tuple[float, float, float]  # origin in the parent frame, m; axes parallel to parent
    parts: tuple[Part, ...] = ()
    site: str | None = None  # MJCF site at this body's origin

    @property
    def inertial(self) -> Inertial | None:
        return composite(self.parts) if self.parts else None


# The rigidly attached bodies and frames beyond link7, in parent order.
TOOL_BODIES = (
    FixedBody("panda_link8", "panda_link7", (0.0, 0.0, FLANGE_D)),
    FixedBody("handle", "panda_link8", HANDLE_POS, HANDLE_PARTS, site="handle_site"),
    FixedBody("ft_sensor", "panda_link8", (0.0, 0.0, FT_THICKNESS), FT_PARTS),
    FixedBody("probe", "ft_sensor", (0.0, 0.0, 0.0), PROBE_PARTS, site="ft_site"),
    FixedBody("probe_tcp", "probe", (0.0, 0.0, TCP_FROM_S)),
    FixedBody("camera_link", "probe", (0.0, CAMERA_OFFSET_Y, CAMERA_CENTRE_Z), CAMERA_PARTS),
    FixedBody("camera_optical", "camera_link", (0.0, 0.0, CAMERA_DEPTH / 2)),
)


def all_inertials() -> dict[str, Inertial]:
    bodies = {f"panda_link{i + 1}": inertial for i, inertial in enumerate(LINK_INERTIALS)}
    bodies.update({b.name: b.inertial for b in TOOL_BODIES if b.inertial is not None})
    return bodies


# ---------------------------------------------------------------------------------------------
def urdf_inertial(inertial: Inertial, indent: str) -> list[str]:
    i = inertial.inertia
    return [
        f"{indent}<inertial>",
        f'{indent}  <origin xyz="{vec(inertial.com)}" rpy="0 0 0"/>',
        f'{indent}  <mass value="{num(inertial.mass)}"/>',
        (f'{indent}  <inertia ixx="{num(i[0, 0])}" ixy="{num(i[0, 1])}" ixz="{num(i[0, 2])}" '
         f'iyy="{num(i[1, 1])}" iyz="{num(i[1, 2])}" izz="{num(i[2, 2])}"/>'),
        f"{indent}</inertial>",
    ]


def write_urdf() -> str:
    lines = [
        '<?xml version="1.0"?>',
        "<!-- Generated by models/panda/generate_panda_models.py; do not edit. Franka Panda",
        "     (modified DH, Gaz et al. 2019 inertials) with the F/T sensor, US probe, wrist camera",
        "     and handle. Geometry lives in panda.xml; this file has kinematics and inertia. -->",
        '<robot name="panda">',
        '  <link name="panda_link0"/>',
    ]
    for i, ((a, d, alpha), inertial) in enumerate(zip(DH_TABLE, LINK_INERTIALS), start=1):
        origin, roll = dh_origin(a, d, alpha)
        lines += [
            f'  <joint name="panda_joint{i}" type="revolute">',
            f'    <parent link="panda_link{i - 1}"/>',
            f'    <child link="panda_link{i}"/>',
            f'    <origin xyz="{vec(origin)}" rpy="{num(roll)} 0 0"/>',
            '    <axis xyz="0 0 1"/>',
            (f'    <limit lower="{num(Q_MIN[i - 1])}" upper="{num(Q_MAX[i - 1])}" '
             f'velocity="{num(DQ_MAX[i - 1])}" effort="{num(TAU_MAX[i - 1])}"/>'),
            "  </joint>",
            f'  <link name="panda_link{i}">',
            *urdf_inertial(inertial, "    "),
            "  </link>",
        ]
    for body in TOOL_BODIES:
        lines += [
            f'  <joint name="{body.parent}_to_{body.name}" type="fixed">',
            f'    <parent link="{body.parent}"/>',
            f'    <child link="{body.name}"/>',
            f'    <origin xyz="{vec(body.pos)}" rpy="0 0 0"/>',
            "  </joint>",
        ]
        if body.inertial is None:
            lines.append(f'  <link name="{body.name}"/>')
        else:
            lines += [f'  <link name="{body.name}">', *urdf_inertial(body.inertial, "    "),
                      "  </link>"]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
ROBOT_CONTACT = 'contype="1" conaffinity="1"'
TOOL_CONTACT = 'contype="2" conaffinity="2"'  # never touches the phantom (contype 1)


def mjcf_inertial(inertial: Inertial) -> str:
    i = inertial.inertia
    full = (i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2])
    return (f'<inertial pos="{vec(inertial.com)}" mass="{num(inertial.mass)}" '
            f'fullinertia="{vec(full)}"/>')


def mjcf_part_geom(part: Part) -> str:
    if part.kind == "box":
        shape = f'type="box" size="{vec(part.size)}"'
    else:
        orient = ' zaxis="1 0 0"' if part.axis == "x" else ""
        shape = f'type="cylinder" size="{vec(part.size)}"{orient}'
    return (f'<geom {shape} pos="{vec(part.pos)}" material="{part.material}" {TOOL_CONTACT}/>')


def mjcf_tool_body(body: FixedBody, indent: str) -> list[str]:
    """A rigid tool body and its children, recursively. A massless leaf frame becomes a site of
    its parent (sites in group 4: not rendered by default)."""
    children = [b for b in TOOL_BODIES if b.parent == body.name]
    lines = [f'{indent}<body name="{body.name}" pos="{vec(body.pos)}">']
    inner = indent + "  "
    if body.inertial is not None:
        lines.append(inner + mjcf_inertial(body.inertial))
    lines += [inner + mjcf_part_geom(p) for p in body.parts]
    if body.site is not None:
        lines.append(f'{inner}<site name="{body.site}" pos="0 0 0" size="0.004" group="4"/>')
    for child in children:
        if not child.parts and not any(b.parent == child.name for b in TOOL_BODIES):
            lines.append(f'{inner}<site name="{child.name}" pos="{vec(child.pos)}" size="0.004" '
                         'group="4"/>')
            if child.name == "camera_optical":
                # MuJoCo cameras look along their -z with +y up: C rotated by pi about x_C.
                lines.append(f'{inner}<camera name="wrist_camera" pos="{vec(child.pos)}" '
                             f'quat="0 1 0 0" fovy="{CAMERA_FOVY_DEG:.4f}"/>')
        else:
            lines += mjcf_tool_body(child, inner)
    lines.append(f"{indent}</body>")
    return lines


def mjcf_capsules(link: str, indent: str) -> list[str]:
    return [f'{indent}<geom type="capsule" fromto="{vec(p0)} {vec(p1)}" size="{num(r)}" '
            f'material="{mat}" {ROBOT_CONTACT}/>'
            for p0, p1, r, mat in LINK_CAPSULES.get(link, ())]


def write_mjcf() -> str:
    lines = [
        "<!-- Generated by models/panda/generate_panda_models.py; do not edit. Franka Panda with",
        "     the F/T sensor, US probe, wrist camera and handle; inertials as in panda.urdf.",
        f"     Numerical armature {JOINT_ARMATURE} kg m^2 and joint damping {JOINT_DAMPING} N m s/rad (the ideal",
        "     plant's; the world sets the real rotor inertia and joint friction from the phantom spec's",
        "     plant section), no gravity compensation (the backend adds g(q)). Tool geoms are",
        "     contype/conaffinity 2, so they",
        "     make no MuJoCo contact with the phantom (contype 1); tissue contact is a spring",
        "     model applied by the backend. -->",
        '<mujoco model="panda">',
        '  <compiler angle="radian" inertiafromgeom="false"/>',
        f'  <option timestep="0.001" integrator="Euler" gravity="0 0 {num(-GRAVITY)}"/>',
        '  <visual><global offwidth="640" offheight="480"/></visual>',
        "  <asset>",
        *[f'    <material name="{name}" rgba="{rgba}" specular="0.3" shininess="0.4"/>'
          for name, rgba in MATERIALS.items()],
        "  </asset>",
        "  <worldbody>",
        '    <body name="panda_link0" pos="0 0 0">',
        *mjcf_capsules("panda_link0", "      "),
    ]
    indent = "      "
    for i, ((a, d, alpha), inertial) in enumerate(zip(DH_TABLE, LINK_INERTIALS), start=1):
        origin, roll = dh_origin(a, d, alpha)
        quat = (math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0)
        link = f"panda_link{i}"
        lines += [
            f'{indent}<body name="{link}" pos="{vec(origin)}" quat="{vec(quat)}">',
            f"{indent}  {mjcf_inertial(inertial)}",
            (f'{indent}  <joint name="panda_joint{i}" type="hinge" axis="0 0 1" limited="true" '
             f'range="{num(Q_MIN[i - 1])} {num(Q_MAX[i - 1])}" damping="{num(JOINT_DAMPING)}" '
             f'armature="{num(JOINT_ARMATURE)}"/>'),
            *mjcf_capsules(link, indent + "  "),
        ]
        indent += "  "
    lines += mjcf_tool_body(TOOL_BODIES[0], indent)
    for _ in DH_TABLE:
        indent = indent[:-2]
        lines.append(f"{indent}</body>")
    lines += [
        "    </body>",
        "  </worldbody>",
        "  <contact>",
        *[f'    <exclude body1="panda_link{i}" body2="panda_link{i + 1}"/>' for i in range(7)],
        "  </contact>",
        "  <actuator>",
        *[f'    <motor name="panda_joint{i + 1}_motor" joint="panda_joint{i + 1}" gear="1" '
          f'ctrllimited="true" ctrlrange="{num(-TAU_MAX[i])} {num(TAU_MAX[i])}"/>'
          for i in range(7)],
        "  </actuator>",
        "  <sensor>",
        '    <force name="ft_force" site="ft_site"/>',
        '    <torque name="ft_torque" site="ft_site"/>',
        "  </sensor>",
        "</mujoco>",
    ]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
def cpp_array(name: str, values, comment: str) -> str:
    return (f"// {comment}\ninline constexpr std::array<double, kDof> {name} = {{\n    "
            + ", ".join(num(v) for v in values) + "};\n")


def write_limits_header() -> str:
    return (
        "// Generated by models/panda/generate_panda_models.py; do not edit.\n"
        "// Franka Panda joint limits (Franka datasheet / libfranka) and the ready pose.\n"
        "// Units: rad, rad/s, N·m, N·m/s. All of it is constexpr and real-time safe.\n"
        "#pragma once\n\n"
        "#include <array>\n\n"
        '#include "robdvt/core/types.h"\n\n'
        "namespace robdvt {\n\n"
        + cpp_array("kPandaQMin", Q_MIN, "Joint position lower limits, rad.")
        + cpp_array("kPandaQMax", Q_MAX, "Joint position upper limits, rad.")
        + cpp_array("kPandaDqMax", DQ_MAX, "Joint velocity limits (symmetric), rad/s.")
        + cpp_array("kPandaTauMax", TAU_MAX, "Joint torque limits (symmetric), N·m.")
        + cpp_array("kPandaTauRateMax", TAU_RATE_MAX, "Joint torque rate limits, N·m/s.")
        + cpp_array("kPandaReadyPose", READY_POSE,
                    "Ready pose q = [0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4], rad.")
        + "\n// A limits array as an Eigen vector.\n"
        "inline Vector7d toVector7d(const std::array<double, kDof>& values) {\n"
        "  return Eigen::Map<const Vector7d>(values.data());\n"
        "}\n\n"
        "}  // namespace robdvt\n"
    )


def outputs() -> dict[Path, str]:
    for name, inertial in all_inertials().items():
        check_inertial(name, inertial)
    return {URDF_PATH: write_urdf(), MJCF_PATH: write_mjcf(),
            LIMITS_HEADER_PATH: write_limits_header()}


def shown(path: Path) -> Path:
    return path.relative_to(REPO_ROOT) if path.is_relative_to(REPO_ROOT) else path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if a committed file differs from what would be written")
    args = parser.parse_args(argv)
    stale = []
    for path, text in outputs().items():
        if (path.read_text() if path.exists() else None) == text:
            continue
        if args.check:
            stale.append(str(shown(path)))
        else:
            path.write_text(text)
            print(f"wrote {shown(path)}")
    if stale:
        print("out of date (run models/panda/generate_panda_models.py): " + ", ".join(stale),
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
