"""rmptree extended from outside the package, as a user would, through the public abstract bases only: a new
kind of obstacle (a torus, :class:`rmptree.world.Obstacle`), a new map (a point's height above a plane,
:class:`rmptree.maps.Map`) and a new leaf (a soft floor on it, :class:`rmptree.leaves.Leaf`).

Each is checked as a user would check their own: the torus's distances against brute force and its normals
against finite differences, the sphere-pair query against the kind's own formulas, the obstacle map over it
and the height map with ``rt.check_map``; then all three in one Panda reach tree, with the mesh contact check
(which sees the torus through its ``collision_mesh()``)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import rmptree as rt
from rmptree.world import Box, Obstacle, ObstacleError, Sphere, SpherePairQuery, World, WorldError
from rmptree.world.checks import fmt, positive

_TINY = 1e-100  # [m]: below this a direction is undefined


class Torus(Obstacle):
    """The points within r (the tube's radius) of a circle of radius R (the core) about the torus's own z
    axis. In its frame, q = Rᵀ(x − p), ρ = ‖(q_x, q_y)‖ and u = (q_x, q_y, 0)/ρ the radial direction
    (e_x on the axis), the nearest core point is R u, so exactly

        d = ‖w‖ − r,  w = q − R u = (ρ − R) u + q_z e_z,  n = R_obstacle w/‖w‖  (u on the core itself).

    Only the four abstract members are written, plus ``collision_mesh`` for the contact check; the
    curvature term comes from the base's default (a central difference of the normal).
    """

    kind = "torus"

    def __init__(self, center, major: float, minor: float, rotation=None, **kwargs):
        """center (3,) [m]; major R > minor r > 0 [m]; rotation (3, 3) or None (axis z)."""
        super().__init__(center, rotation, **kwargs)
        self._major = positive(major, "Torus.major")
        self._minor = positive(minor, "Torus.minor")
        if not self._minor < self._major:
            raise ObstacleError(f"Torus: minor ({minor}) must be below major ({major}): no self-crossing")

    @property
    def minor(self) -> float:
        """r [m], the tube's radius."""
        return self._minor

    @minor.setter
    def minor(self, value) -> None:
        self._minor = positive(value, "Torus.minor")
        self.notify_changed(shape=True)

    @property
    def bounding_radius(self) -> float:
        return self._major + self._minor

    def parameters(self):
        return {
            "position": self.position,
            "rotation": self.rotation,
            "major": np.asarray(self._major),
            "minor": np.asarray(self._minor),
        }

    @classmethod
    def distance(cls, x, params):
        R = params["rotation"]
        q = np.einsum("...j,...ji->...i", x - params["position"], R)  # any of the layouts: broadcast
        rho = np.hypot(q[..., 0], q[..., 1])
        on_axis = rho < _TINY
        u = np.zeros(q.shape)
        safe = np.where(on_axis, 1.0, rho)
        u[..., 0] = np.where(on_axis, 1.0, q[..., 0] / safe)
        u[..., 1] = np.where(on_axis, 0.0, q[..., 1] / safe)
        w = (rho - params["major"])[..., None] * u
        w[..., 2] = q[..., 2]
        s = np.sqrt(np.einsum("...i,...i->...", w, w))
        g = np.where((s < _TINY)[..., None], u, w / np.maximum(s, _TINY)[..., None])
        return s - params["minor"], np.einsum("...ij,...j->...i", R, g)

    def describe(self):
        return [f"center={fmt(self.position)}", f"major={fmt(self._major)}", f"minor={fmt(self._minor)}"]

    def collision_mesh(self):
        # Inscribed in the torus (its vertices on the surface): within r(1 − cos(π/48)) ≈ 0.2 % of r.
        return trimesh.creation.torus(self._major, self._minor, major_sections=64, minor_sections=48)


def turn(rng):
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    return Q if np.linalg.det(Q) > 0 else -Q


def surface(torus: Torus, n: int = 300) -> np.ndarray:
    """Samples (n², 3) of the torus's surface, world frame, from its parametrisation."""
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    a, b = np.meshgrid(angles, angles)
    R, r = torus.bounding_radius - torus.minor, torus.minor
    local = np.stack([(R + r * np.cos(b)) * np.cos(a), (R + r * np.cos(b)) * np.sin(a), r * np.sin(b)], -1)
    return local.reshape(-1, 3) @ torus.rotation.T + torus.position


def core(torus: Torus, n: int) -> np.ndarray:
    """Samples (n, 3) of the core circle (radius R about the axis), world frame."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    R = torus.bounding_radius - torus.minor
    local = np.stack([R * np.cos(a), R * np.sin(a), np.zeros(n)], -1)
    return local @ torus.rotation.T + torus.position


def inside(torus: Torus, x: np.ndarray) -> np.ndarray:
    """An independent inside test: (ρ − R)² + q_z² < r²."""
    q = (x - torus.position) @ torus.rotation
    R, r = torus.bounding_radius - torus.minor, torus.minor
    return (np.hypot(q[:, 0], q[:, 1]) - R) ** 2 + q[:, 2] ** 2 < r * r


def test_the_world_distances_equal_brute_force_and_the_normals_finite_differences():
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(0)
    torus = Torus([0.2, -0.1, 0.3], 0.25, 0.08, rotation=turn(rng), name="ring")
    world = World([torus, Sphere([1.0, 1.0, 1.0], 0.1)])
    x = torus.position + rng.uniform(-0.45, 0.45, size=(3000, 3))
    sd = world.signed_distance(x)
    d, n = sd.distance[:, 0], sd.normal[:, 0]
    # Brute force: the sign from an independent inside test; the distance as the distance to the nearest of
    # 40 000 samples of the core circle (spacing s = 39 µm) less r, within s/2, and within s²/8D ≤ 1e-8 m
    # where the core is D ≥ 2 cm away; and never more than the distance to any sample of the surface.
    sign = np.where(inside(torus, x), -1.0, 1.0)
    assert (np.sign(d) == sign).all()
    assert (d < 0).sum() > 100 and (d > 0).sum() > 100
    to_core, _ = cKDTree(core(torus, 40_000)).query(x)
    assert np.abs(d - (to_core - torus.minor)).max() < 2e-5
    far = to_core > 0.02
    np.testing.assert_allclose(d[far], to_core[far] - torus.minor, atol=1e-8)
    to_surface, _ = cKDTree(surface(torus)).query(x)
    assert (np.abs(d) <= to_surface + 1e-12).all()
    # Normals: unit, ∇d by central differences, and the witness x − d n on the surface.
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)

    def to_torus(points):
        return world.signed_distance(points).distance[:, 0]

    h = 1e-6
    fd = np.stack([(to_torus(x + h * e) - to_torus(x - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
    np.testing.assert_allclose(n, fd, atol=1e-6)
    np.testing.assert_allclose(to_torus(sd.witness[:, 0]), 0.0, atol=1e-12)
    # The sparse query is the dense one, cut at its reach; one obstacle alone says the same.
    close = world.signed_distance(x, max_distance=0.05)
    rows = close.point[close.obstacle == 0]
    assert set(rows) == set(np.flatnonzero(d < 0.05))
    np.testing.assert_allclose(close.distance[close.obstacle == 0], d[rows], atol=1e-15)
    np.testing.assert_allclose(torus.signed_distance(x)[0], d, atol=1e-15)
    assert repr(torus).startswith("Torus(center=[0.2, -0.1, 0.3], major=0.25, minor=0.08, name='ring'")


def test_the_sphere_pair_query_gives_the_kinds_own_terms_moving_and_reshaped():
    rng = np.random.default_rng(1)
    torus = Torus(
        [0.0, 0.0, 0.0],
        0.3,
        0.1,
        rotation=turn(rng),
        velocity=[0.1, -0.2, 0.3],
        angular_velocity=[1.0, 0.0, 0.5],
    )
    world = World([Box([0.5, 0.5, 0.0], [0.2, 0.2, 0.2]), torus])
    x, r, v = rng.uniform(-0.5, 0.5, (200, 3)), rng.uniform(0.0, 0.05, 200), rng.normal(size=(200, 3))
    a = rng.normal(size=(200, 3))
    query = SpherePairQuery(world, r, 0.1)
    for _ in range(2):  # as built, then after a shape change
        got = query.query(np.stack([x.T, v.T, a.T]))
        mine = got.obstacle == 1
        i = got.sphere[mine]
        d, n = torus.signed_distance(x)
        assert set(i) == set(np.flatnonzero(d - r < 0.1))
        u = v[i] - torus.surface_velocity(x[i])
        _, _, c = Torus.pair_terms(x[i], torus.parameters(), u)
        np.testing.assert_allclose(got.distance[mine], d[i] - r[i], atol=1e-14)
        np.testing.assert_allclose(got.normal[:, mine].T, n[i], atol=1e-14)
        np.testing.assert_allclose(got.rate[mine], np.einsum("ij,ij->i", n[i], u), atol=1e-13)
        np.testing.assert_allclose(got.curvature[mine], c, atol=1e-12)
        np.testing.assert_allclose(got.acceleration[mine], np.einsum("ij,ij->i", n[i], a[i]) + c, atol=1e-12)
        torus.minor = 0.12  # a shape setter: the world and its query see it
    snap = torus.snapshot()
    assert snap.kind == "torus" and snap.shape == {"major": 0.3, "minor": 0.12}


@pytest.fixture(scope="module")
def panda():
    return rt.robots.load("panda")


# The hand at q0 reaches down and forward; the ring stands across its straight path, the hole too small
# for the hand.
GOAL = [0.55, 0.1, 0.3]


def ring():
    side = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # its axis along the world x
    return Torus([0.45, 0.0, 0.45], 0.07, 0.035, rotation=side, name="ring")


def test_the_obstacle_map_over_it_passes_check_map(panda):
    torus = ring()
    m = rt.maps.ObstacleDistances(panda, World([torus]), influence=5.0)  # every pair active: a fixed output
    spheres = rt.maps.LinkSpheres(panda)
    checked = 0
    for seed in range(8):
        rng = np.random.default_rng(seed)
        q = np.clip(panda.q0 + 0.2 * rng.normal(size=panda.dof), panda.lower, panda.upper)
        local = (spheres.value(q).reshape(-1, 3) - torus.position) @ torus.rotation
        if np.hypot(local[:, 0], local[:, 1]).min() < 0.02:
            continue  # near the axis the normal turns at a rate ~1/ρ, past what the check's differences resolve
        check = rt.check_map(m, q, rng.normal(size=panda.dof))
        assert check, str(check)
        assert len(m.pairs[0]) == len(panda.spheres.radii)
        checked += 1
    assert checked >= 4


def test_a_panda_reach_avoids_it_and_the_contact_check_sees_it(panda):
    world = World([ring()])
    blind = rt.rollout(
        rt.presets.reach(panda, GOAL),
        panda.q0,
        dt=1 / 120,
        steps=240,
        contact=rt.ContactChecker(panda, world),
    )
    assert blind.first_contact is not None and blind.first_contact.obstacle == "ring"  # it is in the way
    tree = rt.presets.reach(panda, GOAL, world=world)
    traj = rt.rollout(tree, panda.q0, dt=1 / 120, steps=240, contact=True)
    assert traj.first_contact is None and traj.min_clearance > 0.0
    assert np.isfinite(traj.contact_clearance).all()


def test_it_is_planned_around_simulated_drawn_and_written_as_a_built_in_kind_is(panda, tmp_path):
    """The torus in every other consumer of obstacles: planned around by ``rmptree.plan`` (on the validity's
    numpy path: it has no compiled formula), placed in MuJoCo, drawn by the recorder and written to a MoveIt
    scene, each through the solid its ``collision_mesh()`` gives (``Obstacle.solid()``)."""
    from rmptree.interop.moveit import load_scene, save_scene
    from rmptree.record import Recorder
    from rmptree.sim import SimModel

    world = World([ring()])
    reached = rt.rollout(rt.presets.reach(panda, GOAL, world=world), panda.q0, dt=1 / 120, steps=240)
    goal = reached.q[-1]
    validity = rt.plan.StateValidity(panda, world)
    assert not validity.uses_kernels and validity.valid(goal) and not validity.motion_valid(panda.q0, goal)
    planned = rt.plan.plan(panda, world, panda.q0, goal, time_limit=2.0)
    assert planned.success and planned.status != "direct"
    assert validity.path_valid(planned.path.samples(60))

    model = SimModel(panda, world)
    assert "obstacle/ring" in {model.model.geom(i).name for i in range(model.model.ngeom)}
    with Recorder(tmp_path / "ring.rrd") as rec:
        rec.log_world(world)
    assert (tmp_path / "ring.rrd").stat().st_size > 0
    scene = load_scene(save_scene(world, tmp_path / "ring.scene.yaml"))
    back = scene["ring"]  # load_scene gives the World
    assert back.kind == "mesh" and len(back.geometry.faces) == len(ring().collision_mesh().faces)


def test_a_kind_without_a_solid_is_refused_by_each_consumer_by_name(panda, tmp_path):
    """A torus with no ``collision_mesh()`` still has distances (the tree avoids it) but no solid: the contact
    check, MuJoCo, the recorder and the MoveIt writer each refuse it with the kind and the missing method."""
    from rmptree.errors import NotSupportedError
    from rmptree.interop.moveit import UnsupportedShapeError, save_scene
    from rmptree.record import Recorder, RecorderError
    from rmptree.sim import SimError, SimModel

    class Bare(Torus):
        def collision_mesh(self):
            return None

    world = World([Bare([0.45, 0.0, 0.45], 0.07, 0.035, name="bare")])
    assert rt.presets.reach(panda, GOAL, world=world).resolve(panda.q0, np.zeros(panda.dof)).qdd.shape == (7,)
    named = r"'bare' is a Bare \(kind 'torus'\).*solid\(\) or collision_mesh\(\)"
    with pytest.raises(NotSupportedError, match="ContactChecker: obstacle " + named):
        rt.ContactChecker(panda, world)
    with pytest.raises(SimError, match=named):
        SimModel(panda, world)
    with pytest.raises(RecorderError, match=named), Recorder(tmp_path / "bare.rrd") as rec:
        rec.log_world(world)
    with pytest.raises(UnsupportedShapeError, match=named):
        save_scene(world, tmp_path / "bare.scene.yaml")


def test_a_kind_whose_parameters_disagree_is_refused_by_name():
    class Lumpy(Torus):
        def parameters(self):
            params = super().parameters()
            if self.name == "second":
                params["minor"] = np.full(2, self.minor)  # another shape than the first one's
            return params

    world = World([Lumpy([0, 0, 0], 0.2, 0.05), Lumpy([1, 0, 0], 0.2, 0.05, name="second")])
    with pytest.raises(WorldError, match=r"second.*parameters\(\).*minor"):
        world.signed_distance([[0.0, 0.0, 0.0]])


class Height(rt.maps.Map):
    """h = n·p − c: a point's height above the plane n·p = c (n a unit normal). J = nᵀ, J̇ẋ = 0."""

    is_linear = True

    def __init__(self, normal, offset):
        n = np.asarray(normal, dtype=float)
        self.n, self.c = n / np.linalg.norm(n), float(offset)
        self.input_dim = 3

    def output_dim_for(self, n):
        self.check_input_dim(n)
        return 1

    def evaluate(self, x, xd):
        return np.array([self.n @ x - self.c]), self.n[None, :], np.zeros(1)

    def __repr__(self):
        return f"Height(offset={self.c:g})"


class Floor(rt.leaves.Leaf):
    """Keeps h ≥ 0: a constant metric μ and the force f = κ/(h + δ)² − ηḣ (the gradient of Φ = κ/(h + δ)
    plus damping), so the leaf alone asks for ḧ = f/μ, strong near h = 0."""

    dim = 1

    def __init__(self, weight=5.0, gain=0.02, soften=0.02, damping=5.0):
        self.weight, self.gain, self.soften, self.damping = weight, gain, soften, damping

    def evaluate(self, x, xd):
        h = max(float(x[0]), 0.0)
        return np.array([self.weight]), np.array(
            [self.weight * (self.gain / (h + self.soften) ** 2 - self.damping * xd[0])]
        )

    def potential(self, x):
        return self.weight * self.gain / (max(float(x[0]), 0.0) + self.soften)

    def gradient(self, x):
        return np.array([-self.weight * self.gain / (max(float(x[0]), 0.0) + self.soften) ** 2])

    def params(self):
        return dict(weight=self.weight, gain=self.gain)


def test_a_base_class_without_its_methods_cannot_be_built():
    class NoEvaluate(rt.maps.Map):
        def output_dim_for(self, n):
            return n

    class NoLeafEvaluate(rt.leaves.Leaf):
        pass

    with pytest.raises(TypeError, match="evaluate"):
        NoEvaluate()
    with pytest.raises(TypeError, match="evaluate"):
        NoLeafEvaluate()


def test_a_users_map_passes_the_jacobian_check():
    check = rt.check_map(Height([0.1, 0.0, 1.0], 0.2), np.array([0.3, -0.2, 0.5]), np.array([0.5, 1.0, -0.3]))
    assert check.ok, check


def test_a_users_obstacle_map_and_leaf_in_one_panda_reach_tree_with_the_contact_check(panda):
    table_top = 0.12  # m: the goal is above it, beside the ring; the floor keeps the hand 5 cm over the table
    world = World([ring(), Box([0.6, -0.1, table_top / 2], [0.3, 0.4, table_top], name="table")])
    tree = rt.presets.reach(panda, [0.6, -0.05, table_top + 0.12], world=world)
    floor = tree.nodes_by_name["ee"].add(Height([0, 0, 1], table_top + 0.05), name="height")
    floor.add(Floor(), name="floor")
    assert "height: Height(offset=0.17) → R^1" in str(tree) and "Floor(weight=5, gain=0.02)" in str(tree)
    traj = rt.rollout(tree, panda.q0, dt=1 / 120, steps=360, contact=True)
    assert traj.first_contact is None and traj.min_clearance > 0.0
    heights = np.array([panda.frame_pose(panda.ee_frame, q)[2, 3] for q in traj.q])
    assert heights.min() > table_top + 0.05 - 0.01  # the floor held (a soft barrier: within 1 cm)
    assert tree.errors(traj.q[-1])[0] < 0.01
    # The user's leaf and map are inspected like built-in ones.
    terms = {t.path: t for t in tree.resolve(traj.q[-1], traj.qd[-1]).leaf_terms()}
    assert terms["root/ee/height/floor"].metric.shape == (1, 1)


class Pebbles(Obstacle):
    """Balls of one radius r about points of its own (P, 3) [m], P differing between obstacles: a kind whose
    parameters are large arrays, packed on its own (``stackable = False``). d = min_j ‖x − p_j‖ − r through a
    k-d tree (scipy's cKDTree), n the unit direction from the nearest point."""

    kind = "pebbles"
    stackable = False

    def __init__(self, points, radius: float, **kwargs):
        self._set(points)
        super().__init__(self._points.mean(axis=0), None, **kwargs)
        self._radius = positive(radius, "Pebbles.radius")

    def _set(self, points):
        from scipy.spatial import cKDTree

        self._points = np.asarray(points, dtype=float).reshape(-1, 3)
        self._tree = cKDTree(self._points)

    @property
    def points(self) -> np.ndarray:
        return self._points

    @points.setter
    def points(self, value) -> None:
        self._set(value)
        self.notify_changed(shape=True)

    @property
    def bounding_radius(self) -> float:
        return float(np.linalg.norm(self._points - self._p, axis=1).max()) + self._radius

    def local_center(self):
        return self._points.mean(axis=0) - self._p

    def parameters(self):
        return {"tree": np.array(self._tree, dtype=object), "radius": np.asarray(self._radius)}

    @classmethod
    def distance(cls, x, params):
        tree = params["tree"][()]
        assert np.ndim(params["radius"]) == 0, "its own parameters, never gathered"
        r, j = tree.query(x)
        diff = x - tree.data[j]
        return r - params["radius"], diff / np.maximum(r, _TINY)[..., None]

    def describe(self):
        return [f"{len(self._points)} points", f"radius={fmt(self._radius)}"]


def test_a_kind_whose_parameters_are_large_arrays_is_packed_and_evaluated_on_its_own(panda):
    """Two point sets of different sizes in one world with a Box: World.signed_distance (dense and sparse) and
    the sphere-pair query equal brute force, the tree avoids them, and a new cloud of another size is seen."""
    rng = np.random.default_rng(11)
    a = Pebbles(rng.uniform([0.4, -0.3, 0.2], [0.6, 0.3, 0.5], size=(500, 3)), 0.01, name="a")
    b = Pebbles(rng.uniform([0.2, 0.3, 0.0], [0.4, 0.5, 0.3], size=(120, 3)), 0.02, name="b")
    world = World([a, Box([0.5, 0.0, -0.02], [0.6, 1.0, 0.04], name="table"), b])

    def brute(x, cloud):
        return np.linalg.norm(x[:, None] - cloud.points[None], axis=2).min(axis=1) - cloud._radius

    x = rng.uniform([0.0, -0.6, -0.1], [0.9, 0.6, 0.8], size=(300, 3))
    dense = world.signed_distance(x)
    np.testing.assert_allclose(dense.distance[:, 0], brute(x, a), atol=1e-12)
    np.testing.assert_allclose(dense.distance[:, 2], brute(x, b), atol=1e-12)
    near = world.signed_distance(x, max_distance=0.05)
    for k, cloud in ((0, a), (2, b)):
        mine = near.obstacle == k
        np.testing.assert_allclose(near.distance[mine], brute(x[near.point[mine]], cloud), atol=1e-12)
        assert mine.sum() == (brute(x, cloud) < 0.05).sum() > 0
    tree = rt.presets.reach(panda, GOAL, world=world)
    traj = rt.rollout(tree, panda.q0, dt=1 / 120, steps=60)
    assert np.isfinite(traj.q).all()
    radii = panda.spheres.radii
    query = SpherePairQuery(world, radii, 0.3)
    c = rt.maps.LinkSpheres(panda).value(traj.q[-1]).reshape(-1, 3)
    pairs = query.query(np.stack([c.T, np.zeros((3, len(c))), np.zeros((3, len(c)))]))
    for k, cloud in ((0, a), (2, b)):
        mine = pairs.obstacle == k
        expect = brute(c[pairs.sphere[mine]], cloud) - radii[pairs.sphere[mine]]
        np.testing.assert_allclose(pairs.distance[mine], expect, atol=1e-12)
    b.points = rng.uniform([0.2, 0.3, 0.0], [0.4, 0.5, 0.3], size=(40, 3))  # another size: its own block
    np.testing.assert_allclose(world.signed_distance(x).distance[:, 2], brute(x, b), atol=1e-12)
