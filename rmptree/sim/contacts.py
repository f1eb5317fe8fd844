"""MuJoCo's own contacts between the robot and the obstacles: a third judge, independent of the collision
spheres the tree avoids with and of :class:`~rmptree.ContactChecker`'s meshes.

MuJoCo's collision detection (its convex-hull meshes and primitives, margin 0) lists in ``data.contact``
every pair of geoms that penetrate, with ``dist`` < 0 the signed distance [m]. :func:`robot_contacts` keeps
those between a robot geom and an obstacle geom; a :class:`ContactTally` counts them over a run, per physics
step and per (robot geom, obstacle geom) pair.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ContactPoint:
    """One MuJoCo contact: robot geom ``geom`` of ``link`` touching ``obstacle_geom`` of ``obstacle``,
    ``depth`` [m] = −dist ≥ 0 deep."""

    geom: str
    link: str
    obstacle_geom: str
    obstacle: str
    depth: float


@dataclass(frozen=True)
class SimContact:
    """A (robot geom, obstacle geom) pair MuJoCo reported in contact during a run: first at ``time`` [s], in
    ``steps`` physics steps in all, at most ``depth`` [m] deep."""

    geom: str
    link: str
    obstacle_geom: str
    obstacle: str
    time: float
    steps: int
    depth: float


def robot_contacts(mj, model, data, robot_geoms: dict[int, tuple[str, str]], obstacle_geoms) -> list:
    """The robot–obstacle contacts in ``data.contact`` now, as :class:`ContactPoint` (dist ≤ 0 only).
    ``robot_geoms`` {geom id: (geom name, link)}, ``obstacle_geoms`` {geom id: (geom name, obstacle)}."""
    n = int(data.ncon)
    if n == 0:
        return []
    contact = data.contact
    pairs, dist = contact.geom[:n], contact.dist[:n]
    out = []
    for (g1, g2), d in zip(pairs.tolist(), dist.tolist()):
        if d > 0.0:
            continue
        if g1 in robot_geoms and g2 in obstacle_geoms:
            robot, obstacle = robot_geoms[g1], obstacle_geoms[g2]
        elif g2 in robot_geoms and g1 in obstacle_geoms:
            robot, obstacle = robot_geoms[g2], obstacle_geoms[g1]
        else:
            continue
        out.append(ContactPoint(robot[0], robot[1], obstacle[0], obstacle[1], -d))
    return out


class ContactTally:
    """Counts robot–obstacle contacts over a run: ``steps`` the physics steps with at least one, ``total``
    the contacts summed over steps, and per pair the first time, steps and deepest depth (:meth:`pairs`)."""

    def __init__(self):
        self.steps = 0
        self.total = 0
        self._pairs: dict[tuple[str, str], list] = {}

    def add(self, t: float, points: list[ContactPoint]) -> int:
        """Count the contacts of one physics step at time ``t`` [s]; returns how many there were."""
        if not points:
            return 0
        self.steps += 1
        self.total += len(points)
        seen = set()
        for p in points:
            key = (p.geom, p.obstacle_geom)
            entry = self._pairs.get(key)
            if entry is None:
                self._pairs[key] = [p, t, 1, p.depth]
                seen.add(key)
                continue
            if key not in seen:  # several contact points of one pair in one step count as one step
                entry[2] += 1
                seen.add(key)
            entry[3] = max(entry[3], p.depth)
        return len(points)

    def pairs(self) -> tuple[SimContact, ...]:
        """Every pair that touched, in the order they first did."""
        return tuple(
            SimContact(p.geom, p.link, p.obstacle_geom, p.obstacle, t, steps, depth)
            for p, t, steps, depth in self._pairs.values()
        )
