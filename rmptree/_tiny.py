"""A tiny spatial arm built from an inline URDF: revolute joints about different axes and a prismatic one, with
offsets, so kinematic maps can be checked without a robot file (the maps' ``example()``, the tests)."""

from __future__ import annotations

TINY_URDF = """<?xml version="1.0"?>
<robot name="tiny">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <link name="l2"><inertial><origin xyz="0.2 0 0"/><mass value="0.8"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l3"><inertial><mass value="0.5"/><inertia ixx="0.005" iyy="0.005" izz="0.005" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <link name="l4"><inertial><mass value="0.3"/><inertia ixx="0.002" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="10" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.3" rpy="0.3 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-2.0" upper="2.0" effort="10" velocity="2"/></joint>
  <joint name="j3" type="prismatic"><parent link="l2"/><child link="l3"/><origin xyz="0.4 0 0"/>
    <axis xyz="1 0 0"/><limit lower="-0.1" upper="0.3" effort="10" velocity="0.5"/></joint>
  <joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/><origin xyz="0.1 0.05 0" rpy="0 0.4 0.2"/>
    <axis xyz="1 0 0"/><limit lower="-3.0" upper="3.0" effort="5" velocity="3"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="l4"/><child link="tip"/><origin xyz="0.15 0 0.05" rpy="0.1 0.2 0.3"/>
  </joint>
</robot>
"""


def tiny_robot(base_pose=None):
    """The tiny arm as a Robot, with a few spheres on its links."""
    import numpy as np

    from ._pinocchio import pinocchio
    from .robot import Robot
    from .spheres import SphereSet

    model = pinocchio().buildModelFromXML(TINY_URDF)
    spheres = SphereSet(
        links=("l1", "l2", "l2", "l3", "l4", "tip"),
        centers=np.array(
            [[0, 0, 0.15], [0.1, 0, 0], [0.3, 0.02, 0], [0.05, 0, 0], [0.07, 0, 0.01], [0, 0, 0]]
        ),
        radii=np.array([0.06, 0.05, 0.05, 0.04, 0.03, 0.02]),
        robot="tiny",
    )
    return Robot(
        model, name="tiny", q0=[0.2, -0.4, 0.1, 0.5], ee_frame="tip", spheres=spheres, base_pose=base_pose
    )


def tiny_world(rng):
    """A ball and a box around the tiny arm, the ball placed by ``rng``: the map examples' scene."""
    from .world import Box, Sphere, World

    return World(
        [Sphere(rng.normal(size=3) * 0.3 + [0.4, 0, 0.6], 0.1), Box([0.2, 0.5, 0.3], [0.2, 0.3, 0.25])]
    )
