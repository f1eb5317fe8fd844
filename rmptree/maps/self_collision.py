"""Self-collision: distances between the robot's own collision spheres, over the pairs of links that can touch.

A pair of links can touch unless both are rigidly attached to the same pinocchio joint (links joined by fixed
or locked joints are one body), their bodies are parent and child in the kinematic tree (adjacent), or the
robot's SRDF disables the pair (``<disable_collisions link1=… link2=…/>``, MoveIt's format).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .._pinocchio import pinocchio
from .._validate import positive
from ..errors import RobotError
from .kinematics import LinkSpheres, PairDistances

# Why a pair of links is not a self-collision candidate (None: it is one).
SAME_BODY, ADJACENT, SRDF = "same body", "adjacent", "srdf"


def link_bodies(robot) -> dict[str, int]:
    """Each link's body: the index of the pinocchio joint it is rigidly attached to (0 is the universe)."""
    pin = pinocchio()
    return {f.name: int(f.parentJoint) for f in robot.model.frames if f.type == pin.FrameType.BODY}


def srdf_disabled_pairs(path, links=None) -> set[frozenset[str]]:
    """The link pairs an SRDF disables collisions between, as frozensets {link1, link2}.

    Reads ``<disable_collisions link1 link2/>``; ``<disable_default_collisions link/>`` disables every pair
    with that link among ``links`` (needed only then), except pairs re-enabled by ``<enable_collisions/>``.
    """
    path = Path(path)
    if not path.is_file():
        raise RobotError(f"SRDF file not found: {path}")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise RobotError(f"cannot parse SRDF {path}: {exc}") from exc

    def pair(element) -> frozenset[str]:
        a, b = element.get("link1"), element.get("link2")
        if not a or not b:
            raise RobotError(f"{path}: <{element.tag}> needs link1 and link2, got {element.attrib}")
        return frozenset((a, b))

    disabled = {pair(e) for e in root.iter("disable_collisions")}
    enabled = {pair(e) for e in root.iter("enable_collisions")} - disabled
    for e in root.iter("disable_default_collisions"):
        a = e.get("link")
        for b in links or ():
            if b != a and frozenset((a, b)) not in enabled:
                disabled.add(frozenset((a, b)))
    return disabled


def _srdf_path(robot, srdf):
    """The SRDF to read: the robot's ``srdf_path`` for None, none for False, else the path given."""
    if srdf is False:
        return None
    if srdf is None:
        return robot.srdf_path
    return Path(srdf)


def link_pair_reasons(robot, links=None, srdf=None) -> dict[tuple[str, str], str | None]:
    """For every pair (a, b) of ``links`` (the links carrying the robot's spheres by default, else all its
    links), why it is excluded from self-collision (``"same body"``, ``"adjacent"``, ``"srdf"``) or None when
    it can touch. ``srdf``: None for the robot's ``srdf_path``, False for none, or a path."""
    bodies = link_bodies(robot)
    if links is None:
        links = robot.spheres.link_names() if robot.spheres is not None else list(bodies)
    links = list(dict.fromkeys(links))
    unknown = [name for name in links if name not in bodies]
    if unknown:
        raise RobotError(f"{robot.name} has no links {', '.join(unknown)}; its links are {', '.join(bodies)}")
    path = _srdf_path(robot, srdf)
    disabled = set()
    if path is not None:
        disabled = srdf_disabled_pairs(path, links)
        named = {name for p in disabled for name in p}
        if disabled and not named & set(bodies):
            raise RobotError(f"SRDF {path} names none of {robot.name}'s links: is it this robot's?")
    parents = robot.model.parents
    out = {}
    for k, a in enumerate(links):
        for b in links[k + 1 :]:
            ba, bb = bodies[a], bodies[b]
            if ba == bb:
                reason = SAME_BODY
            elif parents[ba] == bb or parents[bb] == ba:
                reason = ADJACENT
            elif frozenset((a, b)) in disabled:
                reason = SRDF
            else:
                reason = None
            out[(a, b)] = reason
    return out


def self_collision_pairs(robot, links=None, srdf=None) -> list[tuple[str, str]]:
    """The pairs of links that may touch: not on the same body, not adjacent, not disabled by the SRDF
    (``srdf``: None for the robot's own, False for none, or a path). ``links`` defaults to the links carrying
    the robot's collision spheres."""
    return [p for p, reason in link_pair_reasons(robot, links, srdf).items() if reason is None]


class SelfDistances(PairDistances):
    """Sphere-surface-to-sphere-surface distances d_k = ‖c_i − c_j‖ − r_i − r_j (m) between the robot's own
    collision spheres, R^dof → R^P, for the candidate pairs (i, j) with d_k < ``influence``: P varies with
    the evaluation (a node of varying dimension: its leaves must act elementwise, like ``CollisionAvoidance``).

    Candidates (``candidate_pairs``, sphere indices i < j) are the sphere pairs on links that may touch
    (:func:`self_collision_pairs`: not the same body, not adjacent bodies, not disabled by the SRDF; ``srdf``
    is None for the robot's ``srdf_path``, False for none, or a path), less the pairs already overlapping at
    the robot's q0 (taken as allowed contacts; ``dropped_at_q0`` counts them, ``excluded`` counts every
    reason). ``pairs`` holds the last evaluation's active (i, j).

    With n = (c_i − c_j)/‖c_i − c_j‖ and v = ċ_i − ċ_j: J_k = nᵀ(J_i − J_j), and
    J̇q̇ = nᵀ(a_i − a_j) + (‖v‖² − (nᵀv)²)/‖c_i − c_j‖, a = J̇q̇ of the centres (the normal's turning).
    All pairs at once in numpy, no loop per pair.

    Cost on the Panda (49 spheres, 438 candidate pairs, 7-DOF), median of 20000 ``evaluate`` calls, one
    core: 58 µs at q0 (88 pairs active) and 72 µs folded onto itself (197 active) with the robot's kinematic
    state already computed at (q, q̇) by another map (the case in a tree; ``LinkSpheres`` is 22 µs of it);
    90 µs and 104 µs with a new (q, q̇) each call (the pinocchio call, 27 µs, included).
    """

    def __init__(self, robot, spheres=None, influence: float = 0.2, srdf=None, name: str | None = None):
        super().__init__(robot)
        self.influence = positive(influence, "SelfDistances.influence")
        self.spheres = LinkSpheres(robot, spheres)
        self.radii = self.spheres.radii
        self.links = self.spheres.links
        self.srdf = _srdf_path(robot, srdf)
        link_names = list(dict.fromkeys(self.links))
        reasons = link_pair_reasons(robot, link_names, srdf)
        self.link_pairs = [p for p, reason in reasons.items() if reason is None]

        # Every sphere pair i < j, labelled by its links' reason (a table over link indices, no loop per pair).
        N = len(self.radii)
        link_of = np.array([link_names.index(name) for name in self.links], dtype=np.intp)
        codes = {None: 0, SAME_BODY: 1, ADJACENT: 2, SRDF: 3}
        table = np.ones((len(link_names), len(link_names)), dtype=np.intp)  # a link with itself: same body
        for (a, b), reason in reasons.items():
            ia, ib = link_names.index(a), link_names.index(b)
            table[ia, ib] = table[ib, ia] = codes[reason]
        I, J = np.triu_indices(N, 1)
        code = table[link_of[I], link_of[J]]
        I, J = I[code == 0], J[code == 0]
        centres = self.spheres.value(robot.q0).reshape(N, 3)
        d0 = np.linalg.norm(centres[I] - centres[J], axis=1) - self.radii[I] - self.radii[J]
        overlap = d0 < 0
        self.overlapping_at_q0 = (I[overlap], J[overlap])
        self.dropped_at_q0 = int(overlap.sum())
        self.candidate_pairs = (I[~overlap], J[~overlap])
        self.excluded = {
            "same body": int((code == 1).sum()),
            "adjacent": int((code == 2).sum()),
            "srdf": int((code == 3).sum()),
            "overlapping at q0": self.dropped_at_q0,
        }
        ci, cj = self.candidate_pairs
        self._rsum = self.radii[ci] + self.radii[cj]
        self._flat_i = (3 * ci[:, None] + np.arange(3)).ravel()  # the candidates' coordinates in (3N,)
        self._flat_j = (3 * cj[:, None] + np.arange(3)).ravel()
        self._no_pairs(name)

    def evaluate_from(self, st, x, xd):
        N, dof = len(self.radii), self.robot.dof
        P, Js, As, _ = self.spheres.evaluate_from(st, x, xd)
        # Centre differences of every candidate by flat takes (3x faster than fancy-indexing (N, 3) rows).
        diff = (P.take(self._flat_i) - P.take(self._flat_j)).reshape(-1, 3)
        dist = np.sqrt(np.einsum("kc,kc->k", diff, diff))
        d = dist - self._rsum
        keep = np.flatnonzero(d < self.influence)
        ci, cj = self.candidate_pairs
        i, j = ci[keep], cj[keep]
        self.pairs = (i, j)
        dist = np.maximum(dist[keep], 1e-12)  # coincident centres: any normal (never at a candidate's q0)
        n = diff[keep] / dist[:, None]
        J3, A3 = Js.reshape(N, 3, dof), As.reshape(N, 3)
        J_rel = J3.take(i, axis=0) - J3.take(j, axis=0)  # (K, 3, dof): J_i − J_j
        J = np.einsum("kc,kcd->kd", n, J_rel)
        v = J_rel @ xd  # ċ_i − ċ_j
        a = A3.take(i, axis=0) - A3.take(j, axis=0)
        nv = J @ xd  # nᵀv
        jdx = np.einsum("kc,kc->k", n, a) + (np.einsum("kc,kc->k", v, v) - nv * nv) / dist
        return d[keep], J, jdx, nv

    def __repr__(self) -> str:
        return (
            f"SelfDistances({self.robot.name}, {len(self.candidate_pairs[0])} candidate pairs, "
            f"influence={self.influence:g})"
        )

    @classmethod
    def example(cls, rng):
        from .._tiny import tiny_robot

        # Every candidate active: a fixed output for the check (the tiny arm has 7 candidate pairs).
        return cls(tiny_robot(), influence=50.0), 4
