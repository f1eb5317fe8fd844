"""A tree of built-in maps and leaves evaluated in one compiled call (numba): the compiled plan.

``Tree.resolve`` uses it when every map and leaf the evaluation reaches declares a compiled kernel (its
class attribute ``compiled``, :mod:`rmptree.layout`: the robot's frame positions, axes and collision spheres,
affine maps and joint-limit gaps, obstacle and self-collision distances, point distances; the goal
attractor, posture and axis targets, joint-limit and obstacle avoidance, velocity cap, damper and RMPflow's
collision leaf, and a user's subclass of one that keeps its formula) and no fused group is planned;
otherwise, or for one call whose world holds other kinds of obstacles near the arm, the Python passes run
(each map and leaf still through its own compiled formula), and ``Tree.compiled_plan()`` is a
:class:`NotCompiled` naming the parts that keep the tree off and why. ``Tree(compiled=False)`` keeps a tree
on the Python passes.

What stays in Python per call: the state's checks, the robot's kinematic state (one pinocchio call and one
kernel), the obstacle pairs' candidates (the world's Verlet list), packing the leaves' parameters (so
changing a gain or a target between calls takes effect), the metric solve and the limit-aware
projection. The result is the same (to rounding) as the Python passes'; its ``evaluation`` is made by
them at first access, at the same (q, q̇) (a recording reads it; a control loop that does not never pays).
"""

from .program import CompiledPlan, NotCompiled, compile_plan, python_parts

__all__ = ["CompiledPlan", "NotCompiled", "compile_plan", "python_parts"]
