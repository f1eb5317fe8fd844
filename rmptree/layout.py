"""How the compiled plan (``rmptree.compiled``) evaluates a map or leaf: the kernel and its parameters by name.

Each compiled kernel has a :class:`Layout`, its parameters by name: floats, vectors of floats, and int vectors
(a map's joint indices). A map or leaf class says which kernel is its formula with its class attribute
``compiled``, a :class:`Compiled`: by default each parameter is the instance's attribute of that name; the
declaration may read it from another attribute (``brake="braking"``, dotted names too) or fix it to a number
(``cutoff=math.inf``).

The plan packs every term's parameters into its float table ``fp`` and int table ``ip`` and records, in the
int table from the term's offset ``at``, where each one starts and ends: its directory. The kernel reads a
parameter through the layout's field index, a constant numba compiles into the kernel: ``fp[ip[at + k]]``
for a float (``value(fp, ip, at, GOAL.gain)``), ``fp[ip[at + k] : ip[at + k + 1]]`` for a vector, the same in
``ip`` for ints (``part``, in :mod:`rmptree.compiled.kernel`).

A subclass inherits its base's declaration and compiles as long as it keeps the base's formula: one that
overrides a method the formula lives in (``evaluate`` and the others its base lists in ``FORMULA``, and
those its declaration adds) takes the Python passes; :func:`python_reason` says why, and
``Tree.compiled_plan()`` and ``print(tree)`` report it.
"""

from __future__ import annotations

import enum
import numbers
import operator

import numpy as np

from .errors import ParameterError, ShapeError


class MapKind(enum.IntEnum):
    """The map kernels of the compiled plan, by the formula each evaluates."""

    POINTS = 1  # points rigidly on joints (FramePosition, LinkSpheres): maps.kinematics.point_columns
    AFFINE = 2  # y = A x + b (Affine, JointLimitGaps): maps.generic.affine
    OBSTACLES = 3  # sphere-obstacle pairs within reach (ObstacleDistances): world.pairs.near_pairs
    DISTANCE = 4  # ‖x − c‖/R − 1 (Distance): maps.distance.distances
    SELF = 5  # sphere-sphere pairs of the robot (SelfDistances): maps.self_collision.sphere_pairs
    AXIS = 6  # a frame's axis in the world (FrameAxis): maps.kinematics.frame_axis
    IDENTITY = 7  # y = x (Identity)


class LeafKind(enum.IntEnum):
    """The leaf kernels of the compiled plan, by the formula each evaluates."""

    GOAL = 1  # leaves.rmpflow.attract
    POSTURE = 2  # leaves.arm.robust_pull
    BARRIER = 3  # leaves.barrier.evaluate (ObstacleAvoidance, JointLimitAvoidance)
    CAP = 4  # leaves.arm.velocity_cap
    DAMPER = 5  # leaves.rmpflow.damper
    COLLISION = 6  # leaves.rmpflow.collision_avoidance
    AXIS_TARGET = 7  # leaves.arm.axis_pull


class Layout:
    """A kernel's parameters by name: ``floats`` (one number each), ``vectors`` (floats, ``name[dim]`` of the
    node's dimension, ``name[3]`` of a fixed length, ``name`` of any) and ``ints`` (int vectors), each a
    space-separated string. ``index`` has each parameter's place in a term's directory: a vector's floats are
    ``fp[ip[at + i] : ip[at + i + 1]]``. ``elementwise``: the kernel acts on each coordinate alone, so a leaf of it may
    sit on a node whose dimension varies per evaluation (pairs)."""

    def __init__(
        self, kind: MapKind | LeafKind, floats: str = "", vectors: str = "", ints: str = "", elementwise=False
    ):
        self.kind, self.elementwise = int(kind), bool(elementwise)
        self.floats = tuple(floats.split())
        self.sizes = {}  # vector name: its length ("dim", a number, or None for any)
        for spec in vectors.split():
            name, _, size = spec.partition("[")
            size = size.rstrip("]")
            self.sizes[name] = None if not size else size if size == "dim" else int(size)
        self.vectors = tuple(self.sizes)
        self.ints = tuple(ints.split())
        names = self.floats + self.vectors + self.ints
        self.names = names
        # Two directory entries (start, end) a parameter; the index is the start's, numba reads it as a constant.
        self.index = enum.IntEnum(
            type(kind).__name__ + "." + kind.name, {n: 2 * k for k, n in enumerate(names)}
        )

    def __repr__(self) -> str:
        return f"Layout({self.index.__name__}: {', '.join(self.names)})"


class Compiled:
    """A class's compiled term: the kernel of ``layout`` is its formula. ``sources`` say where a parameter is
    read from when it is not the instance's attribute of the same name: another attribute's (dotted) name,
    or a number; ``formula`` names the methods, beyond its base's ``FORMULA``, that the Python formula
    lives in (a subclass overriding one takes the Python passes)."""

    def __init__(self, layout: Layout, *, formula: tuple[str, ...] = (), **sources):
        unknown = sorted(set(sources) - set(layout.names))
        if unknown:
            raise ParameterError(
                f"{layout.index.__name__} has no parameters {unknown}; its parameters are {list(layout.names)}"
            )
        self.layout, self.formula = layout, tuple(formula)
        self.constants = {n: float(v) for n, v in sources.items() if isinstance(v, numbers.Real)}
        attribute = {n: sources.get(n, n) for n in layout.names if n not in self.constants}
        self.attributes = attribute
        self.float_reads = tuple(attribute[n] for n in layout.floats if n in attribute)
        self.vector_reads = tuple(attribute[n] for n in layout.vectors if n in attribute)
        # The values read at every call, one C call: the floats, then the vectors (``vectors`` of them).
        self.read = _getter(self.float_reads + self.vector_reads)
        self.vectors = len(self.vector_reads)

    def values(self, obj) -> list[float]:
        """The parameters ``obj`` gives now, flattened in the order of :attr:`Packed.values`."""
        got = self.read(obj)
        out = list(got[: len(got) - self.vectors])
        for v in got[len(got) - self.vectors :]:
            out += flat(v)
        return out

    def __repr__(self) -> str:
        return f"Compiled({self.layout!r})"


def _getter(names: tuple[str, ...]):
    """A function of an object giving the tuple of its attributes ``names`` (one C call)."""
    if not names:
        return lambda obj: ()
    get = operator.attrgetter(*names)
    return get if len(names) > 1 else lambda obj: (get(obj),)


def python_reason(obj) -> str | None:
    """Why the compiled plan does not evaluate map or leaf ``obj`` (or that class), so that it takes the
    Python passes, or None when it does: its class declares no compiled term, or overrides a method its
    declaring class's formula lives in (``evaluate``, ...)."""
    cls = obj if isinstance(obj, type) else type(obj)
    term = getattr(cls, "compiled", None)
    if term is None:
        return f"{cls.__name__} has no compiled kernel"
    owner = next(c for c in cls.__mro__ if "compiled" in vars(c))
    for name in cls.FORMULA + term.formula:
        method = getattr(owner, name, None)
        if getattr(cls, name, None) is not method:
            base = next(c for c in cls.__mro__[1:] if getattr(c, name, None) is method)
            return f"{cls.__name__} overrides {base.__name__}.{name}, the formula of its compiled kernel"
    return None


class Packed:
    """One term's parameters, checked and flattened: ``values`` those read from the instance (in the order
    :meth:`Compiled.read` gives them at every call), ``constants`` the declared numbers, ``ints``; ``spans``
    each parameter's (table, start, end), table one of these three names. ``dim`` is the node's dimension
    (None: it varies, pairs); ``label`` names the term in errors."""

    def __init__(self, term: Compiled, obj, dim: int | None, label: str):
        layout = term.layout
        self.names, self.label = layout.names, label
        self.values, self.constants, self.ints, self.spans = [], [], [], {}
        for name in layout.names:  # floats, vectors, ints: the order of the values read
            if name in term.constants:
                table, value = "constants", term.constants[name]
            else:
                table, value = "ints" if name in layout.ints else "values", _attribute(obj, term, name, label)
            if name in layout.floats and (not isinstance(value, numbers.Real) or isinstance(value, bool)):
                raise ParameterError(f"{label}: compiled parameter {name} must be a number, got {value!r}")
            part = _numbers(value, label, name, np.int64 if table == "ints" else float)
            size = layout.sizes.get(name)
            want = dim if size == "dim" else size
            if want is not None and part.size != want:
                raise ShapeError(
                    f"{label}: compiled parameter {name} has {part.size} values, its kernel reads {want}"
                )
            store = getattr(self, table)
            self.spans[name] = (table, len(store), len(store) + part.size)
            store += part.tolist()

    def size(self, name: str) -> int:
        """How many values parameter ``name`` has."""
        _, start, end = self.spans[name]
        return end - start


def _attribute(obj, term: Compiled, name: str, label: str):
    """The value of ``obj``'s attribute that ``term`` reads parameter ``name`` from, else ParameterError."""
    source = term.attributes[name]
    try:
        return operator.attrgetter(source)(obj)
    except AttributeError as exc:
        raise ParameterError(
            f"{label}: its compiled parameter {name} is read from .{source}, which it does not have"
        ) from exc


def flat(value) -> list:
    """A parameter's value as a list of floats: a number as one."""
    if type(value) is np.ndarray:
        return value.ravel().tolist()
    return [value] if isinstance(value, numbers.Real) else np.ravel(value).tolist()


def _numbers(value, label: str, name: str, dtype) -> np.ndarray:
    """``value`` flattened to a vector of ``dtype``, else ParameterError naming the parameter."""
    arr = np.asarray(value)
    if not np.issubdtype(arr.dtype, np.integer if dtype is np.int64 else np.number) or arr.dtype == bool:
        raise ParameterError(f"{label}: compiled parameter {name} must be numbers, got {value!r}")
    return arr.astype(dtype).reshape(-1)
