"""Generate ``configs/robot/hrp2.xml``, natmo's HRP-2-class humanoid (run once; the XML is committed).

The numbers are approximations of the published HRP-2 figures, rounded and simplified:

* Overall: height 1.539 m, width 0.621 m, mass 58 kg, 30 joints (6 per leg, 2 chest, 2 neck,
  6 per arm, 1 gripper per hand) -- K. Kaneko et al., "Humanoid robot HRP-2", ICRA 2004,
  Table I and Fig. 2.
* Link lengths (thigh 0.30 m, shank 0.30 m, ankle height 0.105 m, hip spacing 0.12 m, shoulder
  spacing 0.50 m, upper arm and forearm 0.25 m) and joint ranges -- the same paper's Table II and
  the HRP-2 OpenHRP model distributed with the robot (public figures, rounded to 5 mm / 5 deg).
* Link masses -- split so that the sum is 58 kg with a heavy chest (computers, batteries) as on
  HRP-2; inertias are those of the solid boxes/cylinders below, not measured values.
* Torque limits -- peak joint torques of the HRP-2 class drives (rated motor torque x harmonic
  gear ratio), rounded; armature ~ rotor inertia x gear ratio^2.

Simplifications: no lateral knee offsets, the waist yaw/pitch axes intersect, the gripper is one
finger on a hinge. Everything is a capsule, box or sphere so that MuJoCo and Pinocchio/coal see the
same collision geometry.

Usage: ``python tools/make_hrp2_mjcf.py > configs/robot/hrp2.xml``

``--scale S --name NAME`` writes a geometrically similar variant (natmo's second shipped humanoid,
``configs/robot/hrp2-small.xml``, is ``--scale 0.85 --name hrp2-small``; it is not a real robot):
lengths (positions, sizes) x S, masses x S^3 (same density), inertias and armatures x S^5, torque
limits x S^4 (gravity torques scale as mass x length, so the torque margins are HRP-2's); joint
ranges, friction and the time step unchanged::

    python tools/make_hrp2_mjcf.py --scale 0.85 --name hrp2-small > configs/robot/hrp2-small.xml
"""

from __future__ import annotations

import argparse
import math
import re

DEG = math.pi / 180.0


def box_inertia(m, sx, sy, sz):
    """Principal inertia of a solid box of full sizes sx, sy, sz [m] and mass m [kg]."""
    return (m * (sy**2 + sz**2) / 12, m * (sx**2 + sz**2) / 12, m * (sx**2 + sy**2) / 12)


def rod_inertia(m, length, r):
    """Principal inertia of a solid cylinder along z."""
    i = m * (3 * r**2 + length**2) / 12
    return (i, i, m * r**2 / 2)


def f(*xs):
    return " ".join(f"{x:.6g}" for x in xs)


def inertial(pos, mass, diag):
    return f'<inertial pos="{f(*pos)}" mass="{mass:.6g}" diaginertia="{f(*diag)}"/>'


def joint(name, axis, lo, hi, torque, armature):
    return (
        f'<joint name="{name}" axis="{f(*axis)}" range="{lo * DEG:.6g} {hi * DEG:.6g}" '
        f'actuatorfrcrange="{-torque:.6g} {torque:.6g}" armature="{armature:.6g}"/>'
    )


X, Y, Z = (1, 0, 0), (0, 1, 0), (0, 0, 1)


def leg(side):
    s = 1 if side == "L" else -1  # +y for the left leg
    p = f"{side}LEG_JOINT"
    lo = lambda a, b: (a, b) if s > 0 else (-b, -a)  # noqa: E731  mirror a range
    sole = side.lower() + "_sole"
    hl, hw, fx = 0.12, 0.07, 0.015  # sole half length, half width, forward offset of its centre
    corners = [(fx + hl, hw), (fx + hl, -hw), (fx - hl, -hw), (fx - hl, hw)]
    corner_sites = "\n".join(
        f'              <site name="{sole}_c{i}" pos="{f(cx, cy, -0.105)}" size="0.005"/>'
        for i, (cx, cy) in enumerate(corners)
    )
    return f"""
      <body name="{p}0_link" pos="0 {s * 0.06} 0">
        {joint(p + "0", Z, *lo(-30, 45), 80, 0.2)}
        {inertial((0, 0, -0.02), 1.0, box_inertia(1.0, 0.08, 0.08, 0.06))}
        <body name="{p}1_link">
          {joint(p + "1", X, *lo(-20, 35), 200, 0.3)}
          {inertial((0, 0, 0), 1.0, box_inertia(1.0, 0.1, 0.08, 0.08))}
          <body name="{p}2_link">
            {joint(p + "2", Y, -125, 42, 250, 0.3)}
            {inertial((0, 0, -0.12), 3.5, rod_inertia(3.5, 0.3, 0.055))}
            <geom name="{side.lower()}_thigh" type="capsule" fromto="0 0 -0.04 0 0 -0.26" size="0.055"/>
            <body name="{p}3_link" pos="0 0 -0.3">
              {joint(p + "3", Y, -2, 150, 300, 0.3)}
              {inertial((0, 0, -0.13), 2.2, rod_inertia(2.2, 0.3, 0.045))}
              <geom name="{side.lower()}_shank" type="capsule" fromto="0 0 -0.03 0 0 -0.26" size="0.045"/>
              <body name="{p}4_link" pos="0 0 -0.3">
                {joint(p + "4", Y, -75, 42, 200, 0.2)}
                {inertial((0, 0, 0), 0.6, box_inertia(0.6, 0.06, 0.06, 0.06))}
                <body name="{p}5_link">
                  {joint(p + "5", X, *lo(-35, 20), 120, 0.2)}
                  {inertial((fx, 0, -0.08), 1.3, box_inertia(1.3, 0.24, 0.14, 0.05))}
                  <geom name="{sole}_geom" type="box" pos="{f(fx, 0, -0.085)}" size="{f(hl, hw, 0.02)}" class="foot"/>
              <site name="{sole}" pos="{f(fx, 0, -0.105)}" size="0.01"/>
{corner_sites}
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>"""


def arm(side):
    s = 1 if side == "L" else -1
    p = f"{side}ARM_JOINT"
    lo = lambda a, b: (a, b) if s > 0 else (-b, -a)  # noqa: E731
    g = side.lower() + "_grasp"
    return f"""
        <body name="{p}0_link" pos="{f(0.008, s * 0.25, 0.181)}">
          {joint(p + "0", Y, -180, 60, 100, 0.1)}
          {inertial((0, 0, 0), 1.0, box_inertia(1.0, 0.08, 0.08, 0.08))}
          <body name="{p}1_link">
            {joint(p + "1", X, *lo(-10, 95), 100, 0.1)}
            {inertial((0, 0, -0.02), 0.5, box_inertia(0.5, 0.06, 0.06, 0.06))}
            <body name="{p}2_link">
              {joint(p + "2", Z, -90, 90, 60, 0.05)}
              {inertial((0, 0, -0.12), 1.5, rod_inertia(1.5, 0.25, 0.045))}
              <geom name="{side.lower()}_upper_arm" type="capsule" fromto="0 0 -0.04 0 0 -0.21" size="0.045"/>
              <body name="{p}3_link" pos="0 0 -0.25">
                {joint(p + "3", Y, -135, 0, 80, 0.05)}
                {inertial((0, 0, -0.12), 1.0, rod_inertia(1.0, 0.25, 0.04))}
                <geom name="{side.lower()}_forearm" type="capsule" fromto="0 0 -0.04 0 0 -0.2" size="0.04"/>
                <body name="{p}4_link" pos="0 0 -0.25">
                  {joint(p + "4", Z, -90, 90, 30, 0.02)}
                  {inertial((0, 0, 0), 0.5, box_inertia(0.5, 0.05, 0.05, 0.05))}
                  <body name="{p}5_link">
                    {joint(p + "5", Y, -90, 90, 30, 0.02)}
                    {inertial((0, 0, -0.08), 0.6, box_inertia(0.6, 0.04, 0.08, 0.12))}
                    <geom name="{side.lower()}_palm" type="box" pos="0 0 -0.08" size="0.02 0.04 0.05"/>
                    <site name="{g}" pos="0.045 0 -0.1" size="0.01"/>
                    <body name="{p}6_link" pos="0.02 0 -0.05">
                      {joint(p + "6", Y, -60, 16, 10, 0.01)}
                      {inertial((0.01, 0, -0.05), 0.2, box_inertia(0.2, 0.02, 0.05, 0.1))}
                      <geom name="{side.lower()}_finger" type="box" pos="0.01 0 -0.05" size="0.01 0.03 0.05"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>"""


def model():
    return f"""<!-- Generated by tools/make_hrp2_mjcf.py; see that file for the sources of the numbers. -->
<mujoco model="hrp2">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81"/>
  <default>
    <!-- Robot geoms collide with the world (contype 1) but not with each other (conaffinity 0);
         natmo's planner checks self-collision itself on the same geometry. -->
    <geom contype="1" conaffinity="0" friction="0.8 0.02 0.001" rgba="0.75 0.78 0.82 1"/>
    <default class="foot">
      <geom rgba="0.25 0.25 0.3 1"/>
    </default>
  </default>
  <worldbody>
    <body name="WAIST" pos="0 0 0.65">
      <freejoint name="root"/>
      {inertial((0, 0, 0.1), 10.0, box_inertia(10.0, 0.2, 0.25, 0.25))}
      <geom name="pelvis" type="box" pos="0 0 0.08" size="0.09 0.12 0.08"/>
      <site name="waist" pos="0 0 0" size="0.01"/>
      <body name="CHEST_JOINT0_link" pos="0.032 0 0.3507">
        {joint("CHEST_JOINT0", Z, -45, 45, 100, 0.2)}
        {inertial((0, 0, 0), 1.0, box_inertia(1.0, 0.1, 0.1, 0.1))}
        <body name="CHEST_JOINT1_link">
          {joint("CHEST_JOINT1", Y, -5, 60, 200, 0.3)}
          {inertial((-0.02, 0, 0.12), 14.8, box_inertia(14.8, 0.26, 0.4, 0.34))}
          <geom name="chest" type="box" pos="-0.02 0 0.1" size="0.13 0.17 0.15"/>
          <geom name="belly" type="capsule" fromto="0 -0.08 -0.12 0 0.08 -0.12" size="0.09"/>
          <site name="chest" pos="0 0 0" size="0.01"/>
          <body name="HEAD_JOINT0_link" pos="-0.007 0 0.22">
            {joint("HEAD_JOINT0", Z, -45, 45, 10, 0.01)}
            {inertial((0, 0, 0.02), 0.4, box_inertia(0.4, 0.05, 0.05, 0.05))}
            <body name="HEAD_JOINT1_link">
              {joint("HEAD_JOINT1", Y, -30, 45, 10, 0.01)}
              {inertial((0.01, 0, 0.13), 2.0, box_inertia(2.0, 0.18, 0.18, 0.2))}
              <geom name="head" type="sphere" pos="0.01 0 0.15" size="0.11"/>
            </body>
          </body>{arm("R")}{arm("L")}
        </body>
      </body>{leg("R")}{leg("L")}
    </body>
  </worldbody>
</mujoco>
"""


def _scale_values(text: str, factor: float) -> str:
    return " ".join(f"{float(v) * factor:.6g}" for v in text.split())


def scaled(xml: str, scale: float, name: str) -> str:
    """``xml`` with lengths x scale, masses x scale^3, inertias and armatures x scale^5, torques x scale^4."""
    factors = {
        "pos": scale,
        "size": scale,
        "fromto": scale,
        "mass": scale**3,
        "diaginertia": scale**5,
        "armature": scale**5,
        "actuatorfrcrange": scale**4,
    }
    pattern = re.compile(r"(?<=\s)(" + "|".join(factors) + r')="([^"]*)"')
    out = pattern.sub(lambda m: f'{m.group(1)}="{_scale_values(m.group(2), factors[m.group(1)])}"', xml)
    header = f"<!-- Generated by tools/make_hrp2_mjcf.py --scale {scale:g} --name {name}: HRP-2-class, scaled. -->"
    out = re.sub(r"^<!--.*?-->", header, out, count=1)
    return out.replace('<mujoco model="hrp2">', f'<mujoco model="{name}">')


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="Write natmo's HRP-2-class MJCF (or a scaled variant) to stdout.")
    parser.add_argument("--scale", type=float, default=1.0, help="length scale of a variant (default 1: HRP-2)")
    parser.add_argument("--name", default="hrp2", help="model name (default hrp2)")
    args = parser.parse_args()
    if not args.scale > 0:
        parser.error(f"--scale must be > 0, got {args.scale}")
    xml = model() if args.scale == 1.0 and args.name == "hrp2" else scaled(model(), args.scale, args.name)
    print(xml, end="")
