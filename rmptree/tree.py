"""The task tree: a root configuration space, maps as edges, leaves on nodes, and its two solvers.

One evaluation is a pushforward (positions and velocities down every edge) followed by a pullback (metrics
and forces, or gradients, up every edge), seed Eq. 10-11:

    A = Σᵢ Jᵢᵀ (Aᵢ + Σⱼ Jᵢⱼᵀ Bᵢⱼ Jᵢⱼ) Jᵢ + C

Every node sums its own leaves' terms and its children's pulled-back terms; each map is evaluated once. This
module holds the structure (:class:`Tree`, :class:`Node`) and the two solves; the passes are in
``rmptree.passes``, the metric terms in ``rmptree.terms``, the evaluation order in ``rmptree.order``.
"""

from __future__ import annotations

import math

import numpy as np

from .controller import Controller
from .errors import LimitError, NonFiniteError, NoPotentialError, RmpTreeError, ShapeError
from .evaluation import Evaluation, LazyEvaluation
from .feasible import StepBox, project
from .leaves.base import Leaf
from .limits import Limits
from .maps.base import Map
from .order import Plan
from .passes import pullback, pushforward
from .results import NaturalGradient, Resolved
from .solve import solve_metric


def _sum(x: np.ndarray) -> float:
    """Σx, a NaN/inf detector (inf − inf is NaN too): Python's sum of a short list beats a numpy call."""
    return sum(x.tolist()) if x.shape[0] <= 64 else float(x.sum())


def _check_finite(x: np.ndarray, name: str) -> None:
    if not np.isfinite(x).all():
        raise NonFiniteError(f"the state given to the tree is not finite: {name}={x}")


class TreeError(RmpTreeError, TypeError):
    """Something that is neither a map nor a leaf was added to a node."""


def _space(dim: int | None) -> str:
    return "R^K (varies)" if dim is None else f"R^{dim}"


class Node:
    """A space of the tree: the root Rⁿ, or the codomain Rᵐ of the map from its parent.

    ``node.add(map)`` returns the new child node; ``node.add(leaf)`` attaches the leaf and returns it.
    """

    __slots__ = ("tree", "parent", "map", "dim", "name", "children", "leaves", "declared")

    def __init__(self, tree: Tree, parent: Node | None, map_: Map | None, dim: int, name: str):
        self.tree, self.parent, self.map, self.dim, self.name = tree, parent, map_, dim, name
        self.children: list[Node] = []
        self.leaves: list[Leaf] = []
        self.declared: list[Node | Leaf] = []  # children and leaves in the order they were added

    def add(self, item, name: str | None = None):
        """Add a child map (returns the child node) or a leaf (returns the leaf)."""
        if isinstance(item, Map):
            if self.dim is None:
                raise TreeError(
                    f"cannot add {item!r} under node '{self.path}': its dimension varies per evaluation "
                    "(active pairs), so only elementwise leaves can sit on it"
                )
            try:
                dim = item.output_dim_for(self.dim)
            except ShapeError as exc:
                raise ShapeError(
                    f"cannot add {item!r} under node '{self.path}' (R^{self.dim}): {exc}"
                ) from exc
            child = Node(self.tree, self, item, None if dim is None else int(dim), name or item.label())
            self.children.append(child)
            self.declared.append(child)
            self.tree.changed()
            return child
        if isinstance(item, Leaf):
            if self.dim is None and item.dim is not None:
                raise ShapeError(
                    f"cannot add {item!r} to node '{self.path}': the node's dimension varies per evaluation, "
                    f"and the leaf needs exactly {item.dim}"
                )
            try:
                item.check_dim(self.dim)
            except ShapeError as exc:
                raise ShapeError(f"cannot add {item!r} to node '{self.path}' (R^{self.dim}): {exc}") from exc
            if name is not None:
                item.name = name
            self.leaves.append(item)
            self.declared.append(item)
            self.tree.changed()
            return item
        raise TreeError(
            f"node '{self.path}': can add a rmptree Map or Leaf, got {type(item).__name__} {item!r}"
        )

    def remove(self, item) -> None:
        """Remove a child node (with everything under it) or a leaf of this node."""
        if isinstance(item, Node) and any(c is item for c in self.children):
            self.children = [c for c in self.children if c is not item]
        elif isinstance(item, Leaf) and any(leaf is item for leaf in self.leaves):
            self.leaves = [leaf for leaf in self.leaves if leaf is not item]
        else:
            raise TreeError(f"node '{self.path}' has no child node or leaf {item!r} to remove")
        self.declared = [d for d in self.declared if d is not item]
        self.tree.changed()

    def replace(self, old: Leaf, new: Leaf) -> Leaf:
        """Put leaf ``new`` where leaf ``old`` is (same place in the order, checked like ``add``); returns it."""
        if not isinstance(new, Leaf):
            raise TreeError(
                f"node '{self.path}': replace needs a rmptree Leaf, got {type(new).__name__} {new!r}"
            )
        if not any(leaf is old for leaf in self.leaves):
            raise TreeError(f"node '{self.path}' has no leaf {old!r} to replace")
        try:
            new.check_dim(self.dim)
        except ShapeError as exc:
            raise ShapeError(f"cannot put {new!r} on node '{self.path}' (R^{self.dim}): {exc}") from exc
        self.leaves = [new if leaf is old else leaf for leaf in self.leaves]
        self.declared = [new if d is old else d for d in self.declared]
        self.tree.changed()
        return new

    @property
    def path(self) -> str:
        return self.tree.plan().paths.get(id(self), self.name)

    def __repr__(self) -> str:
        return f"Node('{self.path}', {_space(self.dim)}, {len(self.children)} children, {len(self.leaves)} leaves)"


class Tree(Controller):
    """A task tree rooted at the configuration space Rⁿ, a :class:`~rmptree.Controller` (a runner runs it).

    >>> tree = Tree(dim=2)
    >>> goal = tree.root.add(maps.Affine(np.eye(2), -g))      # x ↦ x − g
    >>> goal.add(leaves.GoalAttractor())
    >>> qdd = tree.resolve(q, qd).qdd

    ``rcond`` is the relative singular-value cut of the pseudoinverse used when the root metric is singular;
    with ``damping`` > 0 a damped solve (M + λI)⁻¹f is used instead. A leaf on the root is the seed's innate
    metric C. With ``fuse`` (the default) isomorphic sibling subtrees (many pairs, many spheres, each with the
    same kind of map and leaf) are evaluated as one batch; the results are the same, only faster.
    """

    def __init__(
        self,
        dim: int,
        *,
        name: str = "root",
        rcond: float = 1e-10,
        damping: float = 0.0,
        fuse: bool = True,
        compiled: bool = True,
    ):
        if not isinstance(dim, (int, np.integer)) or dim < 1:
            raise ShapeError(f"Tree(dim=...) must be a positive integer, got {dim!r}")
        self.dim = int(dim)
        self.root = Node(self, None, None, self.dim, name)
        self.rcond, self.damping = float(rcond), float(damping)
        self._fuse = bool(fuse)
        # ‖q̈‖ cap (rad/s² for a revolute root), None for none; resolve reports when it binds.
        self.max_acceleration: float | None = None
        # The joint limits resolve keeps (rmptree.feasible), None for none, over steps of limits_dt s.
        self.limits: Limits | None = None
        self.limits_dt: float = 1e-3
        self._plan: Plan | None = None
        self._box: StepBox | None = None  # the last step's limits box, kept while limits and dt stay
        # Resolve through the compiled plan (rmptree.compiled) when the tree's parts allow it.
        self.compiled = bool(compiled)
        self._compiled: tuple | None = None  # (plan, CompiledPlan or None)

    # --- structure --------------------------------------------------------------------------------------
    @property
    def fuse(self) -> bool:
        """Whether isomorphic sibling subtrees are evaluated as one batch (setting it re-plans)."""
        return self._fuse

    @fuse.setter
    def fuse(self, value: bool) -> None:
        self._fuse = bool(value)
        self.changed()

    def changed(self) -> None:
        """Forget the evaluation plan (the structure changed; ``Node.add`` calls this)."""
        self._plan = None

    def plan(self) -> Plan:
        """The evaluation order (:class:`~rmptree.order.Plan`), made at the first evaluation after a change."""
        if self._plan is None:
            self._plan = Plan(self)
        return self._plan

    def nodes(self) -> list[Node]:
        """All nodes, parents before children (the root first)."""
        return list(self.plan().nodes)

    def find_robot(self):
        """``robot``, else the one robot the maps are on when its joints are the root (else None)."""
        if self.robot is not None:
            return self.robot
        robots = {id(r): r for r in self.plan().robots}
        robot = next(iter(robots.values())) if len(robots) == 1 else None
        return robot if robot is not None and robot.dof == self.dim else None

    def worlds(self) -> list:
        """``world`` and the World of every map that avoids one (``ObstacleDistances``), each once."""
        found = [] if self.world is None else [self.world]
        for node in self.nodes():
            world = getattr(node.map, "world", None)
            if world is not None and not any(world is w for w in found):
                found.append(world)
        return found

    def leaves(self) -> dict[str, Leaf]:
        """All leaves by their path in the tree (``root/<node>/.../<leaf>``)."""
        plan = self.plan()
        return {p: leaf for p, (_, leaf) in zip(plan.leaf_paths, plan.leaves)}

    def __str__(self) -> str:
        lines = [f"Tree(dim={self.dim})", f"{self.root.name}  R^{self.dim}"]
        from .compiled import python_parts

        # The parts that keep the tree on the Python passes, marked with why.
        why = {id(part): reason for _, part, reason in python_parts(self.plan())} if self.compiled else {}

        def walk(node: Node, prefix: str) -> None:
            items = node.declared
            for k, item in enumerate(items):
                last = k == len(items) - 1
                branch, extend = ("└── ", "    ") if last else ("├── ", "│   ")
                mark = f"  [Python passes: {why[id(item)]}]" if id(item) in why else ""
                if isinstance(item, Leaf):
                    lines.append(f"{prefix}{branch}{item!r}{mark}")
                else:
                    label = f"{item.name}: " if item.name != item.map.label() else ""
                    lines.append(f"{prefix}{branch}{label}{item.map!r} → {_space(item.dim)}{mark}")
                    walk(item, prefix + extend)

        walk(self.root, "")
        return "\n".join(lines)

    def __repr__(self) -> str:
        plan = self.plan()
        return f"Tree(dim={self.dim}, nodes={len(plan.nodes)}, leaves={len(plan.leaves)})"

    # --- input ------------------------------------------------------------------------------------------
    def _state(self, value, name: str) -> np.ndarray:
        arr = value if type(value) is np.ndarray and value.dtype == np.float64 else np.asarray(value, float)
        if not arr.flags.c_contiguous:  # a strided view: the compiled kernels read contiguous arrays
            arr = np.ascontiguousarray(arr)
        if arr.shape != (self.dim,):
            raise ShapeError(f"{name}: expected shape ({self.dim},) for this tree's root, got {arr.shape}")
        return arr

    # --- second order -----------------------------------------------------------------------------------
    def resolve(self, q, qd, *, limits: Limits | bool | None = None, dt: float | None = None) -> Resolved:
        """RMPflow's resolve at (q, q̇): M = Σ JᵀMᵢJ, f = Σ Jᵀ(fᵢ − MᵢJ̇ᵢq̇), q̈ = M⁺f.

        With joint limits (``limits``, else the tree's ``limits``; they need acceleration limits), q̈ is then
        the feasible acceleration closest to M⁺f in the metric M, keeping every joint's acceleration,
        velocity and (viable) position limits over a step of ``dt`` s (else the tree's ``limits_dt``), see
        :mod:`rmptree.feasible`; the result keeps M⁺f as ``unconstrained_qdd`` and lists the ``active``
        bounds. ``limits=False`` resolves without them for this call (M⁺f, as a tree without limits)."""
        q, qd = self._state(q, "q"), self._state(qd, "qd")
        if not math.isfinite(_sum(q) + _sum(qd)):  # one cheap test; the exact one only on failure
            _check_finite(q, "q"), _check_finite(qd, "qd")
        out = self._compiled_terms(q, qd) if self.compiled else None
        if out is not None:
            M, f, floor = out
            evaluation = LazyEvaluation(self, q.copy(), qd.copy())
        else:
            evaluation = self.evaluate(q, qd, order=2)
            root = evaluation.pull.root
            M, f, floor = root.matrix(), root.force, evaluation.pull.floor
        qdd, singular, method = solve_metric(M, f, self.rcond, self.damping, floor)
        if not math.isfinite(_sum(qdd)) and not np.isfinite(qdd).all():
            evaluation.diagnose()
        clamped = False
        if self.max_acceleration is not None:  # Lula's "max acceleration norm": scale q̈, keep its direction
            norm = math.sqrt(float(qdd @ qdd))
            if norm > self.max_acceleration:
                qdd, clamped = qdd * (self.max_acceleration / norm), True
        limits = self.limits if limits is None else limits
        if limits is None or limits is False:
            return Resolved(q, qd, M, f, qdd, singular, method, evaluation, clamped, qdd)
        h = self.limits_dt if dt is None else dt
        box = self._box
        if box is None or box.limits is not limits or box.h != h:
            box = self._box = self.limits_box(limits, h)
        raw, inside = box.check(q, qd, qdd)
        if inside:  # the common case: M⁺f keeps every limit as it is
            return Resolved(q, qd, M, f, qdd, singular, method, evaluation, clamped, qdd)
        bounds = box.bounds(raw, qd)._replace(box=(box, q, qd))
        projected = project(M, qdd, bounds, limits.names)
        return Resolved(
            q, qd, M, f, projected.qdd, singular, method, evaluation, clamped, qdd, projected.active, bounds
        )

    def compiled_plan(self):
        """The tree's :class:`~rmptree.compiled.CompiledPlan` (made at the first use after a change), or, when
        some map or leaf has no compiled formula, a :class:`~rmptree.compiled.NotCompiled` (false) naming
        each such part and why (``print(tree)`` marks them too)."""
        plan = self._plan if self._plan is not None else self.plan()
        kept = self._compiled
        if kept is None or kept[0] is not plan:
            if not plan.leaves:
                raise RmpTreeError("the tree has no leaves: add at least one leaf before resolving")
            from .compiled import compile_plan

            kept = self._compiled = (plan, compile_plan(self, plan))
        return kept[1]

    def _compiled_terms(self, q: np.ndarray, qd: np.ndarray):
        """(M, f, λ) from the compiled plan, or None when the tree (or this call) needs the Python passes."""
        compiled = self.compiled_plan()
        return compiled.evaluate(q, qd) if compiled else None

    def resolve_many(self, Q, QD, *, limits: Limits | bool | None = None, dt: float | None = None):
        """:meth:`resolve` at B states at once: Q, QD (B, n) → :class:`~rmptree.results.ResolvedMany` (the
        same answers as B calls of ``resolve``, to rounding). A tree the compiled plan takes, on a robot of
        revolute and prismatic joints, among static primitives (no meshes), is evaluated by one kernel
        call across the cores (``rmptree.compiled.many``); the states it cannot settle, and every state of
        other trees, go through ``resolve``. For sampling: a planner's checks, MPC rollouts, benchmarks."""
        from .compiled.many import resolve_many

        return resolve_many(self, Q, QD, limits, dt)

    def limits_box(self, limits, h) -> StepBox:
        """The checked box of a step of h s for ``limits`` (kept while a control loop uses the same two)."""
        if not isinstance(limits, Limits):
            raise LimitError(f"resolve: limits must be an rmptree Limits (Limits.of(robot)), got {limits!r}")
        if limits.dof != self.dim:
            raise LimitError(
                f"resolve: the limits are for {limits.dof} joints, the tree's root has {self.dim}"
            )
        if limits.acceleration is None:
            raise LimitError(
                "resolve: the limit-aware resolve needs acceleration limits (the robot has none: give "
                "Robot.from_urdf(..., acceleration_limit=...), or Limits(..., acceleration=...))"
            )
        if not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0):
            raise LimitError(
                f"resolve: dt must be a positive number of seconds (one control step), got {h!r}"
            )
        return StepBox(limits, h)

    # --- first order ------------------------------------------------------------------------------------
    def natural_gradient(self, q) -> NaturalGradient:
        """The natural gradient at q: A = Σ JᵀBᵢJ (+ C), g = Σ Jᵀ∇ψᵢ, direction = −A⁺g (seed Eq. 8, 11)."""
        q = self._state(q, "q")
        if not math.isfinite(_sum(q)):
            _check_finite(q, "q")
        plan = self._plan if self._plan is not None else self.plan()
        if plan.leaves and not plan.has_potential:
            raise NoPotentialError(
                f"natural_gradient: no leaf of this tree has a potential ({', '.join(plan.leaf_paths)}); a "
                "first-order solve descends "
                "the leaves' potentials: add one (e.g. a GoalAttractor), or resolve to second order"
            )
        evaluation = self.evaluate(q, np.zeros(self.dim), order=1)
        root = evaluation.pull.root
        A, g = root.matrix(), root.force
        x, singular, method = solve_metric(A, g, self.rcond, self.damping, evaluation.pull.floor)
        direction = -x
        if not math.isfinite(_sum(direction)) and not np.isfinite(direction).all():
            evaluation.diagnose()
        return NaturalGradient(q, A, g, direction, singular, method, evaluation)

    # --- one evaluation ---------------------------------------------------------------------------------
    def evaluate(self, q: np.ndarray, qd: np.ndarray, order: int = 2) -> Evaluation:
        """The two passes at (q, q̇), checked arrays of shape (dim,): the pushforward (every node's x, ẋ, J,
        J̇ẋ), then the pullback to the root (``order`` 2: metrics and forces; 1: metrics at rest and
        gradients). ``resolve`` and ``natural_gradient`` solve its root term."""
        plan = self._plan if self._plan is not None else self.plan()
        if not plan.leaves:
            raise RmpTreeError("the tree has no leaves: add at least one leaf before resolving")
        push = pushforward(plan, q, qd)
        return Evaluation(plan, push, pullback(plan, push, order), order)

    def descend(self, q0, **kwargs):
        """First-order descent from q0; see :func:`rmptree.rollout.descend` for the options."""
        from .rollout import descend

        return descend(self, q0, **kwargs)
