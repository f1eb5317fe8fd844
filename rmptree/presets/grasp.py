"""The grasp approach of ``reach(..., grasp=name)``: the hand may close around one obstacle of the world.

Obstacle avoidance keeps every collision sphere a centimetre or more from every obstacle, and the Panda's
spheres stand 10-15 mm out of its meshes (``rmptree spheres``): a hand sent to a grasp pose beside an object
stops 2-3 cm short of it (3.5 cm in ``tests/test_grasp.py``'s scene). With ``grasp=``, the (hand sphere,
grasped obstacle) pairs leave the obstacle avoidance for a barrier of their own:

- ``obstacles``: every sphere to the world *without* the grasped obstacle, the family's obstacle leaf;
- ``obstacles_grasped``: the spheres of the other links (the arm) to the grasped obstacle, the same leaf,
  so the rest of the arm avoids it as it avoids everything else;
- ``grasp``: the hand's spheres to the grasped obstacle alone (:class:`~rmptree.maps.GraspDistances`), with the family's
  short-range grasp leaf. Its coordinate is the sphere distance let go by a margin near the goal,

      y_k = d_k + b·s(e),   s(e) = (1 − e²/ρ²)² for e < ρ, 0 beyond   (m)

  with d_k = sd_o(c_i) − r_i, e the end-effector frame's distance to its goal, b the margin
  (``grasp_margin``, 1 cm) and ρ the last part of the approach (the family's ``grasp_approach``, 5 cm).
  Farther than ρ from the goal the barrier keeps the spheres themselves off the object (d ≥ 0: the meshes
  inside them keep clear wherever the hand meets it); at the goal it sits at d = −b, so a sphere may overlap
  the object by up to b, under its bulge out of the mesh (the Panda's finger spheres overlap a centred
  6 cm can by 3.5 mm while the finger meshes clear it by 1 cm). The leaf is silent beyond the family's
  ``grasp_influence`` (5 cm): the object does not push the hand away from a goal beside it.

Why gate the margin by the goal distance rather than set the barrier back everywhere: the spheres bulge
unevenly (the Panda's hand sphere at the outer end of its palm bulges ~2 mm sideways, its finger spheres
~13 mm inwards), so a barrier set back by 1 cm everywhere lets a hand that meets the object with its side
on the way in touch it (by millimetres); within ρ = 5 cm of a grasp pose, with the fingers 4 cm each
side of the goal, the object can only be between the fingers or in front of the palm.

The hand is found on the kinematic chain (:func:`hand_links`): the link of the end-effector frame (or the
first link with spheres above it that moves with it) and every link beyond it that moves with it, the
locked fingers included; ``grasp_links=`` names them instead. The nodes watch :class:`World` s of their own
made of the user's obstacles (an obstacle may belong to several worlds): obstacles moving, turning or
changing shape are followed; an obstacle added to or removed from the user's world after ``reach`` is not
(build the tree again).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import NamedTuple

import numpy as np

from .._validate import positive
from ..errors import ParameterError, UnknownFrameError
from ..maps import Affine, GraspDistances, ObstacleDistances, ReleasedDistances
from ..robot import Robot, closest
from ..spheres import SphereSet
from ..world import Obstacle, UnknownObstacleError, World


class Grasp(NamedTuple):
    """What ``reach(..., grasp=...)`` was asked for, checked: the builders' view of the grasp.

    - ``obstacle``: the grasped :class:`~rmptree.world.Obstacle` (one of the world's)
    - ``links``: the hand's links, whose spheres may come close to it
    - ``margin`` b (m): how far a hand sphere may overlap the obstacle at the goal
    - ``hand``: the hand's collision spheres (the ``grasp`` node's)
    - ``arm``: the other spheres (the ``obstacles_grasped`` node's), or None when every sphere is the hand's
    - ``others``: a World of the other obstacles (the ``obstacles`` node's)
    - ``alone``: a World of the grasped obstacle alone
    """

    obstacle: Obstacle
    links: tuple[str, ...]
    margin: float
    hand: SphereSet
    arm: SphereSet | None
    others: World
    alone: World


def grasp_request(robot: Robot, world, grasp, frame: str, links=None, margin: float = 0.01) -> Grasp:
    """The checked :class:`Grasp` for ``reach(robot, ..., world=world, grasp=grasp, grasp_links=links,
    grasp_margin=margin)``: ``grasp`` an obstacle's name (or the obstacle), ``frame`` the end-effector frame,
    ``links`` the hand's link names (None: :func:`hand_links`), ``margin`` m (≥ 0). Errors name what is wrong
    and list what exists."""
    if world is None:
        raise ParameterError(
            f"reach(grasp={grasp!r}) needs world=: the obstacle to grasp is one of its obstacles"
        )
    if isinstance(grasp, Obstacle):
        if grasp not in world:
            raise UnknownObstacleError(
                f"reach(grasp=...): {grasp!r} is not in the world (names: {world.names})"
            )
        obstacle = grasp
    elif isinstance(grasp, str) and grasp in world:
        obstacle = world[grasp]
    else:
        raise UnknownObstacleError(
            f"reach(grasp={grasp!r}): the world has no such obstacle; its obstacles are {world.names}"
        )
    links = hand_links(robot, frame) if links is None else _named_links(robot, links)
    spheres = robot.spheres
    in_hand = np.array([link in links for link in spheres.links], dtype=bool)
    if not in_hand.any():
        raise ParameterError(
            f"reach(grasp=...): none of the hand's links {list(links)} carries a collision sphere; the links "
            f"with spheres are {spheres.link_names()} (name the hand's with grasp_links=)"
        )
    b = positive(margin, "reach grasp_margin", allow_zero=True)
    arm = _subset(spheres, ~in_hand) if not in_hand.all() else None
    others = World([o for o in world if o is not obstacle])
    return Grasp(obstacle, tuple(links), b, _subset(spheres, in_hand), arm, others, World([obstacle]))


def hand_links(robot: Robot, frame: str | None = None) -> tuple[str, ...]:
    """The links of the hand that carries ``frame`` (default ``robot.ee_frame``), from the kinematic chain.

    Going up the URDF from the frame's link through links that move with it (same moving joint), the first
    link with collision spheres is the hand (the frame's own link if none has any); the hand's links are it
    and every link below it in the URDF that moves with it: the Panda's ``panda_hand`` with its (locked)
    fingers and ``panda_hand_tcp``. A robot without a URDF file, or a frame that is no URDF link or joint:
    every link fixed to the frame's moving joint."""
    frame = frame or robot.ee_frame
    joint = robot.frame_on_joint(frame)[0]
    on_joint = [link for link in robot.link_names() if robot.frame_on_joint(link)[0] == joint]
    tree = _urdf_tree(robot)
    if tree is None:
        return tuple(on_joint)
    parent_of, child_of_joint = tree
    urdf_links = set(parent_of) | set(parent_of.values())
    start = frame if frame in urdf_links else child_of_joint.get(frame)  # a link, or a joint's child link
    if start is None:
        return tuple(on_joint)
    rigid = set(on_joint)
    with_spheres = set(robot.spheres.link_names()) if robot.spheres is not None else set()
    hand = start
    while hand not in with_spheres and parent_of.get(hand) in rigid:
        hand = parent_of[hand]
    if hand not in with_spheres:
        hand = start
    children: dict[str, list[str]] = {}
    for child, parent in parent_of.items():
        children.setdefault(parent, []).append(child)
    out, todo = [], [hand]
    while todo:
        link = todo.pop(0)
        out.append(link)
        todo += [c for c in children.get(link, []) if c in rigid]
    return tuple(out)


def _urdf_tree(robot: Robot) -> tuple[dict[str, str], dict[str, str]] | None:
    """({child link: parent link}, {joint: child link}) from the robot's URDF, or None without one."""
    if robot.urdf_path is None:
        return None
    try:
        root = ET.parse(robot.urdf_path).getroot()
    except (ET.ParseError, OSError):
        return None
    parent_of, child_of_joint = {}, {}
    for joint in root.iter("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            continue
        parent_of[child.get("link")] = parent.get("link")
        child_of_joint[joint.get("name")] = child.get("link")
    return parent_of, child_of_joint


def _named_links(robot: Robot, links) -> tuple[str, ...]:
    """``grasp_links`` as a tuple of the robot's link names, else UnknownFrameError naming the closest."""
    names = [links] if isinstance(links, str) else list(links)
    known = robot.link_names()
    for name in names:
        if not isinstance(name, str) or name not in known:
            raise UnknownFrameError(
                f"reach grasp_links: {robot.name} has no link {name!r}; closest: "
                f"{', '.join(closest(str(name), known))}"
            )
    if not names:
        raise ParameterError("reach grasp_links: name at least one link (or None for the hand's)")
    return tuple(names)


def _subset(spheres: SphereSet, keep) -> SphereSet:
    """The spheres of ``spheres`` where ``keep`` (N,) is true."""
    mask = np.asarray(keep, dtype=bool)
    links = tuple(link for link, k in zip(spheres.links, mask) if k)
    return SphereSet(links, spheres.centers[mask], spheres.radii[mask], robot=spheres.robot)


def obstacle_nodes(request) -> tuple[tuple[str, object], ...]:
    """The obstacle-avoidance nodes of a reach request, (name, ObstacleDistances), for one leaf each:
    ``obstacles`` (every sphere to the world, less the grasped obstacle with ``grasp=``) and, with a grasp
    and spheres outside the hand, ``obstacles_grasped`` (those spheres to the grasped obstacle). With
    ``request.release`` (a guided tree) the ``obstacles`` node is a
    :class:`~rmptree.maps.ReleasedDistances`, let go near the goal configuration."""
    robot, grasp, influence = request.robot, request.grasp, request.influence
    distances = ReleasedDistances if request.release else ObstacleDistances
    if grasp is None:
        return (("obstacles", distances(robot, request.world, influence=influence)),)
    nodes = [("obstacles", distances(robot, grasp.others, influence=influence))]
    if grasp.arm is not None:
        arm = ObstacleDistances(robot, grasp.alone, influence=influence, spheres=grasp.arm)
        nodes.append(("obstacles_grasped", arm))
    return tuple(nodes)


def grasp_distances(request, influence: float, approach: float) -> tuple[GraspDistances, Affine]:
    """The ``grasp`` node's map for a reach request with a grasp, and its goal offset x ↦ x − p_goal (for the
    branch's ``goal_maps``, so ``set_target`` moves it): the hand's spheres to the grasped obstacle within
    ``influence`` m, the margin let go within ``approach`` m of the goal."""
    grasp = request.grasp
    goal = Affine(np.eye(3), -request.position)
    distances = GraspDistances(
        request.robot,
        grasp.alone,
        influence,
        grasp.hand,
        request.frame,
        goal,
        margin=grasp.margin,
        approach=approach,
    )
    return distances, goal
