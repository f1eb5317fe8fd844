"""The fixed frames of a planning scene: every frame a ``header.frame_id`` may name, as T_planning_frame.

A planning scene's poses are given in frames: "" (no header) is the planning frame, the World's frame.
``fixed_frame_transforms`` (geometry_msgs/TransformStamped[]) add named frames, each ``child_frame_id`` at
``transform`` in its ``header.frame_id``; chains are followed (a frame hung from another named frame). The
frame the chains hang from is the planning frame (MotionBenchMaker's scenes hang "world" from "" at the
identity). The caller may add frames the scene does not hold, e.g. the robot's links:
``load_scene(path, frames={"panda_link0": T})``. Any other frame is an error naming it and the known ones.
"""

from __future__ import annotations

import numpy as np

from .fields import Where, as_list, as_mapping, as_name, frame_id, get, transform

_IDENTITY = np.eye(4)


class Frames:
    """Named frames of one scene: ``poses[name]`` is T_planning_name (4, 4); ``planning`` names the planning
    frame ("" if the scene does not name it)."""

    def __init__(self, planning: str, poses: dict[str, np.ndarray]):
        self.planning = planning
        self.poses = {"": _IDENTITY, planning: _IDENTITY, **poses}

    @classmethod
    def of_scene(cls, entries, where: Where, extra=None) -> Frames:
        """The frames of ``fixed_frame_transforms`` (a list, or None), plus ``extra`` {name: T (4, 4)}."""
        links = []  # (parent, child, T_parent_child, where)
        for i, entry in enumerate(as_list(entries or [], where)):
            w = where / i
            entry = as_mapping(entry, w)
            child = as_name(get(entry, "child_frame_id", w), w / "child_frame_id")
            links.append(
                (frame_id(entry, w), child, transform(get(entry, "transform", w), w / "transform"), w)
            )
        children = [child for _, child, _, _ in links]
        for _, child, _, w in links:
            if children.count(child) > 1:
                raise (w / "child_frame_id").error(f"the frame {child!r} is defined more than once")
        roots = sorted({parent for parent, *_ in links if parent and parent not in children})
        if len(roots) > 1:
            raise where.error(
                f"the fixed frames hang from several unconnected frames {roots}, not one planning frame"
            )
        planning = roots[0] if roots else ""
        if not planning:  # "world" hung from "" at the identity names the planning frame
            named = [c for p, c, T, _ in links if not p and np.allclose(T, _IDENTITY, rtol=0.0, atol=1e-12)]
            planning = named[0] if named else ""
        poses = {"": _IDENTITY, planning: _IDENTITY}
        pending = list(links)
        while pending:  # follow chains: each pass places the frames whose parent is placed
            placed = [link for link in pending if link[0] in poses]
            if not placed:
                parent, child, _, w = pending[0]
                raise (w / "header" / "frame_id").error(
                    f"the frame {child!r} hangs from {parent!r}, which is not a known frame (a loop?)"
                )
            for parent, child, T, _ in placed:
                poses[child] = poses[parent] @ T
            pending = [link for link in pending if link[1] not in poses]
        for name, T in (extra or {}).items():
            if name in poses and name:
                raise where.error(f"frames={{{name!r}: ...}}: the scene already defines the frame {name!r}")
            T = np.asarray(T, dtype=float)
            if T.shape != (4, 4) or not np.isfinite(T).all():
                raise where.error(
                    f"frames={{{name!r}: ...}}: expected a finite 4x4 transform T_planning_frame"
                )
            poses[name] = T
        return cls(planning, poses)

    def resolve(self, name: str, where: Where) -> np.ndarray:
        """T_planning_name (4, 4); an unknown name is an error listing the known frames."""
        T = self.poses.get(name)
        if T is None:
            known = ", ".join(repr(n) for n in self.poses if n) or "none"
            raise where.error(
                f"unknown frame {name!r}; the scene's frames: '' (the planning frame), {known}; a frame of the "
                "robot can be given with frames={name: T_planning_frame}"
            )
        return T

    def __repr__(self) -> str:
        return f"Frames(planning={self.planning!r}, names={[n for n in self.poses if n]})"
