#!/usr/bin/env python3
"""Writes pbd_dual_pa10.urdf and pbd_dual_pa10.srdf beside this script.

The platform of Ogawara et al. §5.2-5.3: a torso carrying two Mitsubishi
PA10-7C arms (7 DOF each), a 4-finger right hand and a 3-finger left hand
(3 joints a finger), and a pan/tilt head with the stereo camera. The files
are generated so that the two arms and the fingers cannot drift apart; the
generated files are committed and are what pbd reads. Run after a change:

    python3 data/robot/generate.py

Frames: base_link on the floor under the torso, x forward (towards the
table), y to the robot's left, z up. Lengths in metres, angles in radians.
Collision geometry is primitives only (boxes, cylinders, spheres), which FCL
checks without meshes; visual geometry is the same primitives.
"""

import math
import os

ROBOT = "pbd_dual_pa10"
HERE = os.path.dirname(os.path.abspath(__file__))

# PA10-7C public figures (Mitsubishi Heavy Industries): base to shoulder,
# upper arm, forearm, wrist to flange.
BASE_TO_SHOULDER = 0.317
UPPER_ARM = 0.45
FOREARM = 0.48
WRIST_TO_FLANGE = 0.07
DEG = math.pi / 180.0
# (name, axis, limit deg, max velocity rad/s). Velocities: S1, S2 57 deg/s;
# S3, E1 114 deg/s; E2, W1, W2 360 deg/s.
ARM_JOINTS = [
    ("s1", "0 0 1", 177, 1.0),
    ("s2", "0 1 0", 94, 1.0),
    ("s3", "0 0 1", 174, 2.0),
    ("e1", "0 1 0", 137, 2.0),
    ("e2", "0 0 1", 255, 2 * math.pi),
    ("w1", "0 1 0", 165, 2 * math.pi),
    ("w2", "0 0 1", 255, 2 * math.pi),
]
# No acceleration figures are published; these are conservative choices
# (rad/s^2), written as SRDF joint properties.
ARM_ACCELERATION = [2.0, 2.0, 4.0, 4.0, 8.0, 8.0, 8.0]

SHOULDER_HEIGHT = 1.20  # arm base on the torso side, above the floor
SHOULDER_Y = 0.18       # torso half width at the arm bases
TORSO_BOTTOM = 0.80

# Hands: palm on the flange, fingers on the palm's far face. The thumb
# (or thumbs) face the fingers along y of the palm frame so that the hand
# closes along y; the tool frame (tcp) is between the fingertips.
PALM = (0.10, 0.09, 0.05)      # x, y, z extent
FINGER_SEGMENTS = (0.045, 0.035, 0.025)
FINGER_RADIUS = 0.009
FINGER_Y = 0.036               # fingers at +y, thumbs at -y
TCP_Z = PALM[2] + 0.07         # tool frame from the flange
HANDS = {
    # side: list of (finger name, x on palm, side sign)
    "right": [("thumb", 0.0, -1), ("index", -0.032, 1), ("middle", 0.0, 1), ("ring", 0.032, 1)],
    "left": [("thumb", 0.0, -1), ("index", -0.022, 1), ("middle", 0.022, 1)],
}
FINGER_LIMITS = [(-0.35, 1.6), (0.0, 1.6), (0.0, 1.4)]
FINGER_VELOCITY = 2.0
FINGER_ACCELERATION = 8.0


def fmt(*v):
    return " ".join(f"{x:.12g}" for x in v)


class Urdf:
    def __init__(self):
        self.out = []
        self.links = []   # (name, has_geometry)
        self.joints = []  # (name, type, parent, child)

    def link(self, name, shapes=()):
        """shapes: list of (kind, dims tuple, xyz, rpy)."""
        self.links.append((name, bool(shapes)))
        if not shapes:
            self.out.append(f'  <link name="{name}"/>')
            return
        self.out.append(f'  <link name="{name}">')
        for tag in ("visual", "collision"):
            for kind, dims, xyz, rpy in shapes:
                if kind == "box":
                    g = f'<box size="{fmt(*dims)}"/>'
                elif kind == "cylinder":
                    g = f'<cylinder radius="{fmt(dims[0])}" length="{fmt(dims[1])}"/>'
                else:
                    g = f'<sphere radius="{fmt(dims[0])}"/>'
                self.out.append(f'    <{tag}><origin xyz="{fmt(*xyz)}" rpy="{fmt(*rpy)}"/>'
                                f'<geometry>{g}</geometry></{tag}>')
        self.out.append("  </link>")

    def joint(self, name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=None,
              lower=0.0, upper=0.0, velocity=0.0, effort=100.0):
        self.joints.append((name, kind, parent, child))
        self.out.append(f'  <joint name="{name}" type="{kind}">')
        self.out.append(f'    <parent link="{parent}"/><child link="{child}"/>')
        self.out.append(f'    <origin xyz="{fmt(*xyz)}" rpy="{fmt(*rpy)}"/>')
        if kind != "fixed":
            self.out.append(f'    <axis xyz="{axis}"/>')
            self.out.append(f'    <limit lower="{lower:.6f}" upper="{upper:.6f}" '
                            f'velocity="{velocity:.6f}" effort="{effort:g}"/>')
        self.out.append("  </joint>")


def cyl_z(r, z0, z1, xyz0=(0, 0)):
    """A cylinder along z from z0 to z1."""
    return ("cylinder", (r, z1 - z0), (xyz0[0], xyz0[1], (z0 + z1) / 2), (0, 0, 0))


def arm(u, side, acc):
    sign = 1 if side == "left" else -1
    base = f"{side}_arm_base_link"
    u.joint(f"{side}_arm_mount", "fixed", "torso", base,
            xyz=(0, sign * SHOULDER_Y, SHOULDER_HEIGHT - TORSO_BOTTOM),
            rpy=(-sign * math.pi / 2, 0, 0))
    # Mounting flange of the arm on the torso side.
    u.link(base, [cyl_z(0.09, 0.0, 0.03)])
    # Link geometry stops short of each joint sphere so that the links on
    # either side of a joint only meet when the arm folds past its limits.
    shapes = [
        [cyl_z(0.075, 0.03, BASE_TO_SHOULDER - 0.085)],                    # 1: column to S2
        [("sphere", (0.085,), (0, 0, 0), (0, 0, 0))],                       # 2: shoulder
        [cyl_z(0.065, 0.09, UPPER_ARM - 0.09)],                             # 3: upper arm
        [("sphere", (0.072,), (0, 0, 0), (0, 0, 0))],                       # 4: elbow
        [cyl_z(0.055, 0.085, FOREARM - 0.075)],                             # 5: forearm
        [("sphere", (0.06,), (0, 0, 0), (0, 0, 0))],                        # 6: wrist
        [cyl_z(0.045, 0.035, WRIST_TO_FLANGE)],                             # 7: to flange
    ]
    offsets = [(0, 0, 0), (0, 0, BASE_TO_SHOULDER), (0, 0, 0), (0, 0, UPPER_ARM),
               (0, 0, 0), (0, 0, FOREARM), (0, 0, 0)]
    parent = base
    for i, (name, axis, lim, vel) in enumerate(ARM_JOINTS):
        child = f"{side}_link{i + 1}"
        u.joint(f"{side}_{name}", "revolute", parent, child, xyz=offsets[i], axis=axis,
                lower=-lim * DEG, upper=lim * DEG, velocity=vel, effort=100)
        acc.append((f"{side}_{name}", ARM_ACCELERATION[i]))
        u.link(child, shapes[i])
        parent = child
    u.joint(f"{side}_flange_joint", "fixed", parent, f"{side}_flange", xyz=(0, 0, WRIST_TO_FLANGE))
    u.link(f"{side}_flange")
    palm = f"{side}_palm"
    u.joint(f"{side}_palm_joint", "fixed", f"{side}_flange", palm)
    u.link(palm, [("box", PALM, (0, 0, PALM[2] / 2), (0, 0, 0))])
    u.joint(f"{side}_tcp_joint", "fixed", palm, f"{side}_tcp", xyz=(0, 0, TCP_Z))
    u.link(f"{side}_tcp")
    hand_joints = []
    for finger, x, s in HANDS[side]:
        # Positive angles close every finger: rotation about +x moves a
        # +y finger's tip towards -y, so the thumbs turn about -x.
        axis = "1 0 0" if s > 0 else "-1 0 0"
        parent = palm
        origin = (x, s * FINGER_Y, PALM[2])
        for k, seg in enumerate(FINGER_SEGMENTS):
            child = f"{side}_{finger}_link{k + 1}"
            jn = f"{side}_{finger}_j{k + 1}"
            lo, hi = FINGER_LIMITS[k]
            u.joint(jn, "revolute", parent, child, xyz=origin, axis=axis, lower=lo, upper=hi,
                    velocity=FINGER_VELOCITY, effort=10)
            hand_joints.append(jn)
            acc.append((jn, FINGER_ACCELERATION))
            end = seg if k == len(FINGER_SEGMENTS) - 1 else seg - FINGER_RADIUS
            u.link(child, [cyl_z(FINGER_RADIUS, FINGER_RADIUS * 0.5 if k else 0.0, end)])
            parent = child
            origin = (0, 0, seg)
        u.joint(f"{side}_{finger}_tip_joint", "fixed", parent, f"{side}_{finger}_tip",
                xyz=(0, 0, FINGER_SEGMENTS[-1]))
        u.link(f"{side}_{finger}_tip")
    return hand_joints


def head(u, acc):
    u.joint("head_pan", "revolute", "torso", "head_pan_link", xyz=(0, 0, 0.50), axis="0 0 1",
            lower=-math.pi / 2, upper=math.pi / 2, velocity=1.5, effort=20)
    acc.append(("head_pan", 4.0))
    u.link("head_pan_link", [cyl_z(0.04, 0.0, 0.08)])
    u.joint("head_tilt", "revolute", "head_pan_link", "head_tilt_link", xyz=(0, 0, 0.12),
            axis="0 1 0", lower=-0.5, upper=1.2, velocity=1.5, effort=20)
    acc.append(("head_tilt", 4.0))
    u.link("head_tilt_link", [("box", (0.10, 0.22, 0.08), (0.02, 0, 0), (0, 0, 0))])
    # Stereo camera: the pair's mid point, x forward; optical frames of the
    # two cameras 0.12 m apart, z forward, x right, y down (ROS convention).
    u.joint("stereo_camera_joint", "fixed", "head_tilt_link", "stereo_camera_link", xyz=(0.07, 0, 0))
    u.link("stereo_camera_link")
    optical = (-math.pi / 2, 0, -math.pi / 2)
    for cam, y in (("left", 0.06), ("right", -0.06)):
        u.joint(f"stereo_{cam}_optical_joint", "fixed", "stereo_camera_link",
                f"stereo_{cam}_optical_frame", xyz=(0, y, 0), rpy=optical)
        u.link(f"stereo_{cam}_optical_frame")
    u.joint("stereo_optical_joint", "fixed", "stereo_camera_link", "stereo_optical_frame", rpy=optical)
    u.link("stereo_optical_frame")


def bodies(u):
    """Groups of links rigidly joined (fixed joints) -> body id per link."""
    parent_of = {}
    for name, kind, p, c in u.joints:
        parent_of[c] = (p, kind)
    body = {}
    for name, _ in u.links:
        root = name
        while root in parent_of and parent_of[root][1] == "fixed":
            root = parent_of[root][0]
        body[name] = root
    return body, parent_of


def disabled_pairs(u):
    """Adjacent: links on one rigid body, or on two bodies joined by one joint."""
    body, parent_of = bodies(u)
    geo = [n for n, g in u.links if g]
    pairs = []
    for i, a in enumerate(geo):
        for b in geo[i + 1:]:
            ba, bb = body[a], body[b]
            adjacent = ba == bb
            for x, y in ((ba, bb), (bb, ba)):
                if x in parent_of and body[parent_of[x][0]] == y:
                    adjacent = True
            if adjacent:
                pairs.append((a, b, "Adjacent"))
    # Finger bases of one hand sit side by side on the palm: their first
    # links are 0.032 m (left: 0.044 m) apart, more than two radii, but the
    # thumb's and the fingers' first links can touch when both fold in
    # fully; that is the hand's own business (its controller), not planning's.
    for side, fingers in HANDS.items():
        names = [f for f, _, _ in fingers]
        for i, f in enumerate(names):
            for g in names[i + 1:]:
                for k in range(1, 4):
                    for m in range(1, 4):
                        pairs.append((f"{side}_{f}_link{k}", f"{side}_{g}_link{m}", "Hand"))
    # The torso and the head never meet the base pedestal beyond adjacency;
    # the head's pan link sits inside the torso's top.
    return pairs


def main():
    u = Urdf()
    acc = []
    u.out.append('<?xml version="1.0"?>')
    u.out.append(f"<!-- Generated by data/robot/generate.py; edit that script, not this file. -->")
    u.out.append(f'<robot name="{ROBOT}">')
    u.link("base_link", [("box", (0.36, 0.44, TORSO_BOTTOM), (-0.05, 0, TORSO_BOTTOM / 2), (0, 0, 0))])
    u.joint("torso_joint", "fixed", "base_link", "torso", xyz=(0, 0, TORSO_BOTTOM))
    u.link("torso", [("box", (0.26, 0.34, 0.50), (-0.02, 0, 0.25), (0, 0, 0))])
    hand_joints = {}
    for side in ("left", "right"):
        hand_joints[side] = arm(u, side, acc)
    head(u, acc)
    u.out.append("</robot>")
    with open(os.path.join(HERE, f"{ROBOT}.urdf"), "w") as f:
        f.write("\n".join(u.out) + "\n")

    s = ['<?xml version="1.0"?>',
         "<!-- Generated by data/robot/generate.py; edit that script, not this file. -->",
         "<!-- SRDF-style semantic description of pbd_dual_pa10.urdf: planning groups,",
         "     end effectors, named states, acceleration limits, disabled collision pairs. -->",
         f'<robot name="{ROBOT}">']
    for side in ("left", "right"):
        s.append(f'  <group name="{side}_arm"><chain base_link="{side}_arm_base_link" tip_link="{side}_tcp"/></group>')
    s.append('  <group name="both_arms"><group name="left_arm"/><group name="right_arm"/></group>')
    for side in ("left", "right"):
        s.append(f'  <group name="{side}_hand">')
        for j in hand_joints[side]:
            s.append(f'    <joint name="{j}"/>')
        s.append("  </group>")
    s.append('  <group name="head"><joint name="head_pan"/><joint name="head_tilt"/></group>')
    def group_state(name, group, values):
        s.append(f'  <group_state name="{name}" group="{group}">')
        for j, v in values:
            s.append(f'    <joint name="{j}" value="{v:g}"/>')
        s.append("  </group_state>")

    # Home: hands 0.55 m in front of the torso, 0.30 m either side, 1.0 m
    # high (0.25 m above a 0.75 m table), pointing down, elbows out at
    # shoulder height; found by pbd's collision-aware IK and rounded. The
    # right arm mirrors the left: S1, S3, E2 and W2 change sign.
    home = {"s1": -0.02, "s2": 0.98, "s3": 0.05, "e1": 1.78, "e2": -1.58, "w1": -1.53, "w2": -1.20}
    mirrored = {"s1", "s3", "e2", "w2"}
    for side in ("left", "right"):
        group_state("home", f"{side}_arm",
                    [(f"{side}_{j}", -v if side == "right" and j in mirrored else v) for j, v in home.items()])
    for side in ("left", "right"):
        group_state("open", f"{side}_hand", [(j, 0) for j in hand_joints[side]])
    for side in ("left", "right"):
        s.append(f'  <end_effector name="{side}_hand" parent_link="{side}_tcp" group="{side}_hand" '
                 f'parent_group="{side}_arm"/>')
    for j, a in acc:
        s.append(f'  <joint_property joint_name="{j}" property_name="max_acceleration" value="{a:g}"/>')
    for a, b, why in disabled_pairs(u):
        s.append(f'  <disable_collisions link1="{a}" link2="{b}" reason="{why}"/>')
    s.append("</robot>")
    with open(os.path.join(HERE, f"{ROBOT}.srdf"), "w") as f:
        f.write("\n".join(s) + "\n")


if __name__ == "__main__":
    main()
