"""Write `iiwa14.urdf` from the published kinematics of the KUKA LBR iiwa 14 R820.

Every number is in the tables below and explained in `README.md` beside this
file. Inertias are not guessed: each link is a solid primitive (cylinder or
box) of the listed mass, and its inertia tensor is computed from that shape.
Run `python urdf/build_iiwa14.py` to regenerate; `tests/test_urdf.py` checks
that the committed file equals this script's output.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

# Height of each joint above the previous joint, all on the z axis at q = 0 [m].
# A2 is 0.36 above the mounting flange, A4 0.42 above A2, A6 0.40 above A4 and
# the flange 0.126 above A6 (datasheet). The roll axes A1, A3, A5, A7 lie on
# the link axis, so where they sit along it does not change the kinematics.
Z_A1 = 0.15
Z_A2_FROM_A1 = 0.36 - Z_A1
Z_A3_FROM_A2 = 0.21
Z_A4_FROM_A3 = 0.42 - Z_A3_FROM_A2
Z_A5_FROM_A4 = 0.20
Z_A6_FROM_A5 = 0.40 - Z_A5_FROM_A4
Z_A7_FROM_A6 = 0.06
Z_FLANGE_FROM_A7 = 0.126 - Z_A7_FROM_A6


class Joint(NamedTuple):
    """One revolute axis of the arm."""

    name: str
    axis: tuple[float, float, float]
    z_offset: float  # [m] from the parent joint
    limit_deg: float  # symmetric position limit [deg]
    vel_deg_s: float  # velocity limit [deg/s]
    effort_nm: float  # maximum torque [N m]


class Link(NamedTuple):
    """One link as a solid cylinder along its local z axis."""

    name: str
    mass: float  # [kg]
    length: float  # [m]
    radius: float  # [m]


JOINTS = (
    Joint("iiwa_joint_1", (0, 0, 1), Z_A1, 170, 85, 320),
    Joint("iiwa_joint_2", (0, 1, 0), Z_A2_FROM_A1, 120, 85, 320),
    Joint("iiwa_joint_3", (0, 0, 1), Z_A3_FROM_A2, 170, 100, 176),
    Joint("iiwa_joint_4", (0, -1, 0), Z_A4_FROM_A3, 120, 75, 176),
    Joint("iiwa_joint_5", (0, 0, 1), Z_A5_FROM_A4, 170, 130, 110),
    Joint("iiwa_joint_6", (0, 1, 0), Z_A6_FROM_A5, 120, 135, 40),
    Joint("iiwa_joint_7", (0, 0, 1), Z_A7_FROM_A6, 175, 135, 40),
)

# Masses apportioned from the datasheet's 29.5 kg total (base heaviest,
# wrist lightest); each link spans from its joint to the next one.
LINKS = (
    Link("iiwa_link_0", 7.0, Z_A1, 0.09),
    Link("iiwa_link_1", 4.0, Z_A2_FROM_A1, 0.075),
    Link("iiwa_link_2", 4.0, Z_A3_FROM_A2, 0.075),
    Link("iiwa_link_3", 3.5, Z_A4_FROM_A3, 0.07),
    Link("iiwa_link_4", 3.5, Z_A5_FROM_A4, 0.07),
    Link("iiwa_link_5", 3.5, Z_A6_FROM_A5, 0.065),
    Link("iiwa_link_6", 3.0, Z_A7_FROM_A6, 0.065),
    Link("iiwa_link_7", 1.0, Z_FLANGE_FROM_A7, 0.05),
)

# Gripper: a palm box on the flange and two prismatic fingers moving along y.
PALM_SIZE = (0.06, 0.09, 0.04)  # [m] x, y, z
PALM_MASS = 0.6  # [kg]
FINGER_SIZE = (0.02, 0.012, 0.06)  # [m] x, y (thickness), z (length)
FINGER_MASS = 0.08  # [kg]
FINGER_TRAVEL = 0.035  # [m] per finger: opening 0 .. 0.07 m
FINGER_VEL = 0.1  # [m/s]
FINGER_EFFORT = 40.0  # [N]
TCP_FROM_FLANGE = PALM_SIZE[2] + 0.045  # [m] between the fingertip pads

FMT = "{:.9g}"


def _f(*values: float) -> str:
    return " ".join(FMT.format(v) for v in values)


def cylinder_inertia(mass: float, radius: float, length: float) -> tuple[float, float, float]:
    """Principal moments (ixx, iyy, izz) of a solid cylinder along z about its centre."""
    ixx = mass * (3 * radius**2 + length**2) / 12
    return ixx, ixx, mass * radius**2 / 2


def box_inertia(mass: float, size: tuple[float, float, float]) -> tuple[float, float, float]:
    """Principal moments (ixx, iyy, izz) of a solid box about its centre."""
    x, y, z = size
    return mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12


def _inertial(mass: float, xyz: tuple[float, float, float], moments) -> str:
    ixx, iyy, izz = moments
    return (
        f'    <inertial>\n      <origin xyz="{_f(*xyz)}" rpy="0 0 0"/>\n'
        f'      <mass value="{_f(mass)}"/>\n'
        f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0" izz="{_f(izz)}"/>\n'
        "    </inertial>\n"
    )


def _shape(kind: str, geometry: str, xyz: tuple[float, float, float], material: str = "") -> str:
    mat = f'\n      <material name="{material}"/>' if material else ""
    return (
        f'    <{kind}>\n      <origin xyz="{_f(*xyz)}" rpy="0 0 0"/>\n'
        f"      <geometry>{geometry}</geometry>{mat}\n    </{kind}>\n"
    )


def _cylinder_link(link: Link, material: str) -> str:
    geo = f'<cylinder radius="{_f(link.radius)}" length="{_f(link.length)}"/>'
    centre = (0.0, 0.0, link.length / 2)
    return (
        f'  <link name="{link.name}">\n'
        + _inertial(link.mass, centre, cylinder_inertia(link.mass, link.radius, link.length))
        + _shape("visual", geo, centre, material)
        + _shape("collision", geo, centre)
        + "  </link>\n"
    )


def _box_link(name: str, mass: float, size, centre, material: str) -> str:
    geo = f'<box size="{_f(*size)}"/>'
    return (
        f'  <link name="{name}">\n'
        + _inertial(mass, centre, box_inertia(mass, size))
        + _shape("visual", geo, centre, material)
        + _shape("collision", geo, centre)
        + "  </link>\n"
    )


def _frame_link(name: str) -> str:
    # A massless frame: tiny inertia so PyBullet does not treat it as static.
    return f'  <link name="{name}">\n' + _inertial(1e-3, (0, 0, 0), (1e-7, 1e-7, 1e-7)) + "  </link>\n"


def _fixed(name: str, parent: str, child: str, xyz) -> str:
    return (
        f'  <joint name="{name}" type="fixed">\n    <parent link="{parent}"/>\n'
        f'    <child link="{child}"/>\n    <origin xyz="{_f(*xyz)}" rpy="0 0 0"/>\n  </joint>\n'
    )


def _revolute(j: Joint, parent: str, child: str) -> str:
    lim = math.radians(j.limit_deg)
    vel = math.radians(j.vel_deg_s)
    return (
        f'  <joint name="{j.name}" type="revolute">\n    <parent link="{parent}"/>\n'
        f'    <child link="{child}"/>\n    <origin xyz="0 0 {_f(j.z_offset)}" rpy="0 0 0"/>\n'
        f'    <axis xyz="{_f(*j.axis)}"/>\n'
        f'    <limit lower="{_f(-lim)}" upper="{_f(lim)}" velocity="{_f(vel)}" '
        f'effort="{_f(j.effort_nm)}"/>\n    <dynamics damping="0.5" friction="0"/>\n  </joint>\n'
    )


def _finger(side: str, sign: int) -> str:
    # The finger's inner pad face lies on its joint origin plane: opening = 2 q.
    size = FINGER_SIZE
    centre = (0.0, sign * size[1] / 2, size[2] / 2)
    link = _box_link(f"finger_{side}", FINGER_MASS, size, centre, "grey")
    joint = (
        f'  <joint name="finger_{side}_joint" type="prismatic">\n    <parent link="gripper_palm"/>\n'
        f'    <child link="finger_{side}"/>\n    <origin xyz="0 0 {_f(PALM_SIZE[2])}" rpy="0 0 0"/>\n'
        f'    <axis xyz="0 {sign} 0"/>\n'
        f'    <limit lower="0" upper="{_f(FINGER_TRAVEL)}" velocity="{_f(FINGER_VEL)}" '
        f'effort="{_f(FINGER_EFFORT)}"/>\n    <dynamics damping="1" friction="0"/>\n  </joint>\n'
    )
    return link + joint


def build() -> str:
    """Return the URDF text."""
    out = [
        '<?xml version="1.0"?>\n',
        "<!-- Generated by urdf/build_iiwa14.py; numbers and sources in urdf/README.md. -->\n",
        '<robot name="iiwa14">\n',
        '  <material name="orange"><color rgba="1 0.42 0.04 1"/></material>\n',
        '  <material name="grey"><color rgba="0.4 0.4 0.4 1"/></material>\n',
    ]
    for i, link in enumerate(LINKS):
        out.append(_cylinder_link(link, "grey" if i in (0, 7) else "orange"))
        if i < len(JOINTS):
            out.append(_revolute(JOINTS[i], link.name, LINKS[i + 1].name))
    out.append(_frame_link("tool0"))
    out.append(_fixed("tool0_joint", LINKS[-1].name, "tool0", (0, 0, LINKS[-1].length)))
    palm_centre = (0.0, 0.0, PALM_SIZE[2] / 2)
    out.append(_box_link("gripper_palm", PALM_MASS, PALM_SIZE, palm_centre, "grey"))
    out.append(_fixed("gripper_palm_joint", "tool0", "gripper_palm", (0, 0, 0)))
    out.append(_finger("left", 1))
    out.append(_finger("right", -1))
    out.append(_frame_link("tcp"))
    out.append(_fixed("tcp_joint", "tool0", "tcp", (0, 0, TCP_FROM_FLANGE)))
    out.append("</robot>\n")
    return "".join(out)


def main() -> None:
    """Write iiwa14.urdf next to this file."""
    path = Path(__file__).with_name("iiwa14.urdf")
    path.write_text(build())
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
