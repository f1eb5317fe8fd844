"""The end-effector frame of a robot whose URDF does not say which it is.

A URDF has no "end effector": the last frame in the file is as often a finger tip (the Kinova Jaco) as a tool
frame. :func:`default_ee_frame` takes the end of the main chain instead (from the base, follow the joint
with the most joints below it; stop where every branch is small: a hand's fingers, a gripper's jaws) and, among
the frames on that joint, the first whose name reads like a tool frame (:data:`PREFERRED`, in that order),
else the last frame that is not a finger, else the last frame; it says which it chose and why.
"""

from __future__ import annotations

import re

# Name patterns of a tool frame, most telling first (matched case-insensitively, anywhere in the name).
PREFERRED = (
    r"tcp",
    r"tool",
    r"end[_-]?effector|eef|(^|_)ee($|_)",
    r"flange",
    r"grasp",
    r"hand",
    r"gripper",
)
FINGER = re.compile(r"finger|tip|thumb|pad|knuckle|jaw", re.IGNORECASE)
SMALL = 3  # a branch of at most this many joints below a branch point is a hand's, not the arm's


def main_chain_end(model) -> int:
    """The joint index where the main chain ends (0, the universe, for a robot without joints)."""
    children: dict[int, list[int]] = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        children[int(model.parents[j])].append(j)
    size: dict[int, int] = {}
    for j in reversed(range(model.njoints)):  # parents come before children in pinocchio's order
        size[j] = 1 + sum(size[c] for c in children[j])
    j = 0
    while children[j]:
        kids = children[j]
        big = max(kids, key=lambda c: size[c])
        if len(kids) > 1 and size[big] <= SMALL:
            break  # the hand: every branch below is small
        j = big
    return j


def default_ee_frame(model) -> tuple[str, str]:
    """(frame name, why it was chosen) for a pinocchio model; see the module docstring."""
    end = main_chain_end(model)
    on_end = [f.name for f in model.frames if int(f.parentJoint) == end and f.name != model.names[end]]
    where = f"on joint {model.names[end]!r}, the end of the main chain"
    for pattern in PREFERRED:
        named = [n for n in on_end if re.search(pattern, n, re.IGNORECASE) and not FINGER.search(n)]
        if named:
            return named[-1], f"{where}, named like a tool frame"
    plain = [n for n in on_end if not FINGER.search(n)]
    if plain:
        return plain[-1], f"{where}, the last frame there that is not a finger"
    if on_end:
        return on_end[-1], f"{where}, its last frame"
    last = model.frames[model.nframes - 1].name
    return last, "the model's last frame (no joint carries a frame)"
