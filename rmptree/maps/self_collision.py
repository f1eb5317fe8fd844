"""Self-collision: distances between the robot's own collision spheres, over the pairs of links that can touch.

A pair of links can touch unless both are rigidly attached to the same pinocchio joint (links joined by fixed
or locked joints are one body), their bodies are parent and child in the kinematic tree (adjacent), or the
robot's SRDF disables the pair (``<disable_collisions link1=… link2=…/>``, MoveIt's format).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .._jit import In1, In3, Ints, Out1, Out2, OutInts, contiguous, f8, i8, kernel
from .._pinocchio import pinocchio
from .._validate import positive
from ..errors import RobotError
from ..layout import Compiled, Layout, MapKind
from .kinematics import LinkSpheres, PairDistances

SELF = Layout(MapKind.SELF, floats="influence", vectors="anchors masks rsum", ints="joints pairs")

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
    All pairs in one compiled loop (:func:`sphere_pairs`).
    """

    compiled = Compiled(
        SELF,
        anchors="spheres.anchors",
        masks="spheres.masks",
        joints="spheres.joints",
        pairs="candidate_pairs",
    )

    def __init__(self, robot, spheres=None, influence: float = 0.2, srdf=None, name: str | None = None):
        super().__init__(robot)
        self.influence = influence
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
        self.rsum = self.radii[ci] + self.radii[cj]
        self._no_pairs(name)

    @property
    def influence(self) -> float:
        """m: the candidate pairs closer than this are the map's coordinates (settable between calls)."""
        return self._influence

    @influence.setter
    def influence(self, value) -> None:
        self._influence = positive(value, "SelfDistances.influence")
        self.version += 1

    def evaluate_from(self, st, x, xd):
        xd = np.ascontiguousarray(xd, dtype=float)
        Jc, Y = self.spheres.columns(st)
        ci, cj = self.candidate_pairs
        M = len(ci)
        keep, d, J, jdx, rate = (
            np.empty(M, dtype=np.int64),
            np.empty(M),
            np.empty((M, self.robot.dof)),
            np.empty(M),
            np.empty(M),
        )
        K = sphere_pairs(Jc, Y, xd, ci, cj, self.rsum, self.influence, keep, d, J, jdx, rate)
        self.pairs = (ci.take(keep[:K]), cj.take(keep[:K]))
        return d[:K], J[:K], jdx[:K], rate[:K]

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


@kernel(contiguous(i8(In3, In3, In1, Ints, Ints, In1, f8, OutInts, Out1, Out2, Out1, Out1)))
def sphere_pairs(Jc, Y, qd, ci, cj, rsum, influence, keep, d, J, jdx, rate):
    """The candidate sphere pairs (ci[m], cj[m]) of centres Y[0] (3, N) with Jacobians Jc (3, N, dof) and
    J̇q̇ Y[2] whose surface distance d = ‖c_i − c_j‖ − r_i − r_j (``rsum`` the radii's sums) is below
    ``influence``: their indices into ``keep``, d, J = nᵀ(J_i − J_j), J̇q̇ = nᵀ(a_i − a_j) + (‖v‖² − (nᵀv)²)/‖c_i −
    c_j‖ and ḋ = nᵀv (v = (J_i − J_j) q̇) into the outputs. Returns how many are kept."""
    dof = Jc.shape[2]
    kept = 0
    for m in range(ci.shape[0]):
        i, j = ci[m], cj[m]
        d0, d1, d2 = Y[0, 0, i] - Y[0, 0, j], Y[0, 1, i] - Y[0, 1, j], Y[0, 2, i] - Y[0, 2, j]
        dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if not dist - rsum[m] < influence:
            continue
        keep[kept] = m
        d[kept] = dist - rsum[m]
        dist = max(dist, 1e-12)  # coincident centres: any normal (never at a candidate's q0)
        n0, n1, n2 = d0 / dist, d1 / dist, d2 / dist
        v0 = v1 = v2 = nv = 0.0
        for k in range(dof):
            r0, r1, r2 = Jc[0, i, k] - Jc[0, j, k], Jc[1, i, k] - Jc[1, j, k], Jc[2, i, k] - Jc[2, j, k]
            J[kept, k] = n0 * r0 + n1 * r1 + n2 * r2
            v0 += r0 * qd[k]
            v1 += r1 * qd[k]
            v2 += r2 * qd[k]
            nv += J[kept, k] * qd[k]
        a = n0 * (Y[2, 0, i] - Y[2, 0, j]) + n1 * (Y[2, 1, i] - Y[2, 1, j]) + n2 * (Y[2, 2, i] - Y[2, 2, j])
        jdx[kept] = a + (v0 * v0 + v1 * v1 + v2 * v2 - nv * nv) / dist
        rate[kept] = nv
        kept += 1
    return kept
