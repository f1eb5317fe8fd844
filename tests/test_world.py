"""World: every obstacle kind's signed distance against brute force (dense surface samples, an independent
inside test) and against python-fcl, normals against finite differences, the sparse query against the dense
one, moving obstacles (trajectories, in-place updates, the distance's time derivative) and bad input."""

from __future__ import annotations

import warnings

import fcl
import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from rmptree.errors import NonFiniteError, RmpTreeError, ShapeError
from rmptree.world import (
    Box,
    Capsule,
    Cylinder,
    Mesh,
    ObstacleError,
    Plane,
    Proximity,
    SignedDistance,
    Sphere,
    TrajectoryError,
    UnknownObstacleError,
    World,
    WorldError,
)


def rot(seed: int) -> np.ndarray:
    return Rotation.random(random_state=seed).as_matrix()


def pose(R, p) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


# --- reference geometry, written independently of the module (all in the shape's own frame) ---------------


def _grid(lo, hi, step):
    return np.linspace(lo, hi, max(2, int(np.ceil((hi - lo) / step)) + 1))


def box_surface(h, step):
    out = []
    for axis in range(3):
        i, j = (k for k in range(3) if k != axis)
        U, V = np.meshgrid(_grid(-h[i], h[i], step), _grid(-h[j], h[j], step), indexing="ij")
        for side in (-1.0, 1.0):
            P = np.empty((U.size, 3))
            P[:, axis], P[:, i], P[:, j] = side * h[axis], U.ravel(), V.ravel()
            out.append(P)
    return np.vstack(out)


def _rings(radii, z, step):
    """Points on circles of the given radii at heights z, spaced at most ``step`` along each circle."""
    out = []
    for r, zz in zip(radii, z):
        n = max(1, int(np.ceil(2 * np.pi * r / step)))
        phi = np.arange(n) * 2 * np.pi / n
        out.append(np.column_stack([r * np.cos(phi), r * np.sin(phi), np.full(n, zz)]))
    return np.vstack(out)


def sphere_surface(R, step):
    theta = _grid(0.0, np.pi, step / R)
    return _rings(R * np.sin(theta), R * np.cos(theta), step)


def cylinder_surface(r, hh, step):
    z = _grid(-hh, hh, step)
    rho = _grid(0.0, r, step)
    side = _rings(np.full(len(z), r), z, step)
    caps = [_rings(rho, np.full(len(rho), s * hh), step) for s in (-1.0, 1.0)]
    return np.vstack([side, *caps])


def capsule_surface(L, r, step):
    side = _rings(np.full(len(_grid(-L, L, step)), r), _grid(-L, L, step), step)
    ball = sphere_surface(r, step)
    ball[:, 2] += np.where(ball[:, 2] >= 0, L, -L)
    return np.vstack([side, ball])


def inside_local(kind, q, p):
    if kind == "sphere":
        return np.linalg.norm(q, axis=1) <= p["radius"]
    if kind == "box":
        return (np.abs(q) <= p["half"]).all(axis=1)
    if kind == "cylinder":
        return (np.hypot(q[:, 0], q[:, 1]) <= p["radius"]) & (np.abs(q[:, 2]) <= p["height"] / 2)
    seg = np.clip(q[:, 2], -p["L"], p["L"])
    return np.linalg.norm(q - np.outer(seg, [0, 0, 1]), axis=1) <= p["radius"]


def make_shape(kind, rng, scale=1.0):
    """An obstacle of ``kind`` at a random pose, its parameters, local frame (R, c) and fcl geometry."""
    R, c = rot(int(rng.integers(1 << 30))), rng.normal(size=3)
    s = scale * rng.uniform(0.3, 1.0, size=3)
    if kind == "sphere":
        p = {"radius": s[0]}
        return Sphere(c, s[0]), p, np.eye(3), c, fcl.Sphere(s[0])
    if kind == "box":
        p = {"half": s / 2}
        return Box(c, s, R), p, R, c, fcl.Box(*s)
    if kind == "cylinder":
        p = {"radius": s[0] / 2, "height": s[1]}
        return Cylinder(c, s[0] / 2, s[1], R), p, R, c, fcl.Cylinder(s[0] / 2, s[1])
    p = {"radius": s[0] / 3, "L": s[1] / 2}
    a, b = c - R[:, 2] * p["L"], c + R[:, 2] * p["L"]
    return Capsule(a, b, p["radius"]), p, R, c, fcl.Capsule(p["radius"], 2 * p["L"])


def surface(kind, p, step):
    if kind == "sphere":
        return sphere_surface(p["radius"], step)
    if kind == "box":
        return box_surface(p["half"], step)
    if kind == "cylinder":
        return cylinder_surface(p["radius"], p["height"] / 2, step)
    return capsule_surface(p["L"], p["radius"], step)


def query_points(obstacle, rng, n):
    """Half inside the bounding sphere (many of them inside the shape), half up to 0.5 m beyond it."""
    c, rho = obstacle.bounding_center, obstacle.bounding_radius
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = np.concatenate([rng.uniform(0, rho, n // 2), rng.uniform(0, rho + 0.5, n - n // 2)])
    return c + u * r[:, None]


def fcl_signed(geom, R, c, points):
    obj = fcl.CollisionObject(geom, fcl.Transform(R, c))
    request = fcl.DistanceRequest(enable_nearest_points=True, enable_signed_distance=True)
    out = []
    for x in points:
        point = fcl.CollisionObject(fcl.Sphere(0.0), fcl.Transform(x))
        out.append(fcl.distance(point, obj, request, fcl.DistanceResult()))
    return np.array(out)


KINDS = ["sphere", "box", "capsule", "cylinder"]


def assert_matches_fcl(d, f, scale=1.0, deep_must_match=False):
    """fcl 0.7 runs GJK/EPA against a zero-radius sphere (boxes mostly come out exact). Inside, EPA is ~1e-6
    off, or fails and says (nearly) touching, ~0 or slightly positive: half the time in a 5 mm ball, up to
    8 mm deep in a 5 cm one, only within ~3 mm of the surface for shapes of 0.3 m or more. Outside, GJK stops
    early: its distance is that of two surface points, never below the true one, usually < 4e-4 above it,
    but about once in 10⁴ points it hits its iteration limit ("max distance iterations" on stderr) and is
    off by up to 3 cm (checked against dense sampling: ours was right)."""
    tol = max(scale, 1.0)  # fcl's tolerances are absolute
    inside = d < 0
    match = np.abs(f - d) <= 5e-6 * tol
    touching = ~match & (f >= d) & (np.abs(f) <= 1e-3 * tol)  # an EPA failure
    assert (match | touching)[inside].all(), (d[inside], f[inside])
    if deep_must_match:
        assert not (inside & touching & (d < -3e-3)).any(), (d[touching], f[touching])
    gap = f[~inside] - d[~inside]
    assert (gap >= -1e-12 * tol).all() and (gap > 1e-3 * tol).sum() <= 1, gap


def fcl_safe(kind, obstacle, x):
    """The points fcl can be asked about: its sphere-sphere signed distance never returns for a point within
    ~0.3 % of the radius of a sphere's centre (seen at 1 m and 5 cm)."""
    if kind != "sphere":
        return x
    return x[np.linalg.norm(x - obstacle.center, axis=1) > 0.05 * obstacle.radius]


# --- distances ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_matches_dense_surface_sampling(kind):
    rng = np.random.default_rng(KINDS.index(kind))
    obstacle, p, R, c, _ = make_shape(kind, rng, scale=0.6)
    step = 0.004
    tree = cKDTree(surface(kind, p, step))
    x = query_points(obstacle, rng, 400)
    q = (x - c) @ R
    d, n = obstacle.signed_distance(x)
    sampled = tree.query(q)[0]
    # Samples lie on the surface, so they are never closer than the surface; each surface point has a sample
    # within the grid's covering radius (< step).
    assert (sampled >= np.abs(d) - 1e-12).all()
    assert (sampled - np.abs(d) <= step).all()
    inside = inside_local(kind, q, p)
    sure = sampled > step
    assert inside[sure].any() and (~inside[sure]).any()
    assert ((d[sure] < 0) == inside[sure]).all()


@pytest.mark.parametrize("kind", KINDS)
def test_matches_fcl_signed_distance(kind):
    rng = np.random.default_rng(10 + KINDS.index(kind))
    for _ in range(3):
        obstacle, _, R, c, geom = make_shape(kind, rng)
        x = fcl_safe(kind, obstacle, query_points(obstacle, rng, 60))
        d, _ = obstacle.signed_distance(x)
        assert_matches_fcl(d, fcl_signed(geom, R, c, x), deep_must_match=True)
        assert (d < 0).sum() >= 10


@pytest.mark.parametrize("kind", KINDS + ["plane", "mesh"])
def test_normals_are_gradients(kind):
    rng = np.random.default_rng(20 + len(kind))
    if kind == "plane":
        obstacle = Plane(rng.normal(size=3), rng.normal(size=3))
        x = rng.normal(size=(100, 3))
    elif kind == "mesh":
        obstacle = Mesh(trimesh.creation.icosphere(2, radius=0.5), pose(rot(3), [0.1, 0.2, 0.3]))
        x = query_points(obstacle, rng, 100)
    else:
        obstacle = make_shape(kind, rng)[0]
        x = query_points(obstacle, rng, 100)
    d, n = obstacle.signed_distance(x)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    h, checked = 1e-6, 0
    for i in range(len(x)):
        fd = np.empty(3)
        for j in range(3):
            e = np.zeros(3)
            e[j] = h
            plus, minus = obstacle.signed_distance([x[i] + e, x[i] - e])[0]
            if abs((plus - d[i]) - (d[i] - minus)) > 1e-9:  # a kink (medial axis, edge): no gradient to check
                break
            fd[j] = (plus - minus) / (2 * h)
        else:
            np.testing.assert_allclose(n[i], fd, atol=1e-6)
            checked += 1
    assert checked >= 0.7 * len(x)


@pytest.mark.parametrize("kind", KINDS + ["plane"])
def test_witness_is_on_the_surface(kind):
    rng = np.random.default_rng(30 + len(kind))
    if kind == "plane":
        obstacle, x = Plane([0, 0, 0.2], [0.1, 0.3, 1.0]), rng.normal(size=(50, 3))
    else:
        obstacle = make_shape(kind, rng)[0]
        x = query_points(obstacle, rng, 50)
    result = World([obstacle]).signed_distance(x)
    w = result.witness[:, 0]
    np.testing.assert_allclose(w, x - result.distance * result.normal[:, 0], atol=1e-15)
    np.testing.assert_allclose(obstacle.signed_distance(w)[0], 0.0, atol=1e-12)


def test_plane_is_a_half_space():
    plane = Plane([0, 0, 1.0], [0, 0, 2.0])
    d, n = plane.signed_distance([[3, 4, 1.5], [0, 0, 0], [1, 1, 1]])
    np.testing.assert_allclose(d, [0.5, -1.0, 0.0])
    np.testing.assert_allclose(n, np.tile([0, 0, 1.0], (3, 1)))
    plane.pose = pose(rot(1), [1, 2, 3])  # turning the plane turns its normal (its frame's z)
    np.testing.assert_allclose(plane.normal, rot(1)[:, 2])
    assert plane.bounding_radius == np.inf


def test_normals_are_unit_at_the_singular_points():
    R = rot(5)
    cases = [
        (Sphere([1, 2, 3], 0.5), [[1, 2, 3]]),
        (Capsule([0, 0, 0], [1, 1, 0], 0.2), [[0.5, 0.5, 0.0], [0, 0, 0], [1, 1, 0]]),
        (Capsule([1, 1, 1], [1, 1, 1], 0.2), [[1, 1, 1]]),  # a = b: a ball
        (Cylinder([0, 0, 0], 0.3, 2.0, R), [[0, 0, 0], R @ [0, 0, 1.0], R @ [0, 0, 0.5]]),
        (Cylinder([0, 0, 0], 0.3, 0.4), [[0, 0, 0], [0.3, 0, 0.2], [0.1, 0.1, 0.1]]),
    ]
    h = np.array([0.2, 0.3, 0.4])
    corners = np.array(np.meshgrid(*[[-1, 0, 1]] * 3)).reshape(3, -1).T * h  # centre, faces, edges, corners
    cases.append((Box([0, 0, 0], 2 * h), corners))
    cases.append((Box([0.5, 0, 0], 2 * h, R), 0.5 * np.array([1, 0, 0]) + corners @ R.T))
    for obstacle, x in cases:
        d, n = obstacle.signed_distance(x)
        assert np.isfinite(d).all() and np.isfinite(n).all(), obstacle
        np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12, err_msg=repr(obstacle))
    d, n = Sphere([1, 2, 3], 0.5).signed_distance([1, 2, 3])
    assert d[0] == -0.5
    d, _ = Box([0, 0, 0], 2 * h).signed_distance(corners)
    np.testing.assert_allclose(d[np.abs(corners).sum(1) == 0], -0.2)  # the centre: the nearest face
    assert (np.abs(d[(np.abs(corners) > 0).all(1)]) < 1e-15).all()  # corners on the surface


# --- meshes ------------------------------------------------------------------------------------------------


def test_watertight_box_mesh_equals_the_box():
    R, c, size = rot(7), np.array([0.3, -0.2, 0.5]), np.array([0.4, 0.6, 0.2])
    box = Box(c, size, R)
    mesh = Mesh(trimesh.creation.box(extents=size), pose(R, c))
    assert mesh.watertight and not mesh.uses_hull
    x = query_points(box, np.random.default_rng(8), 300)
    d_box, n_box = box.signed_distance(x)
    d_mesh, n_mesh = mesh.signed_distance(x)
    assert (d_box < 0).sum() > 50
    np.testing.assert_allclose(d_mesh, d_box, atol=1e-12)
    outside = d_box > 1e-9  # inside, ties between faces may pick another (equally valid) face
    np.testing.assert_allclose(n_mesh[outside], n_box[outside], atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(n_mesh, axis=1), 1.0, atol=1e-12)


def test_mesh_matches_trimesh_and_fcl():
    ico = trimesh.creation.icosphere(2, radius=0.5)
    R, c = rot(9), np.array([0.1, 0.0, -0.3])
    mesh = Mesh(ico, pose(R, c))
    x = query_points(mesh, np.random.default_rng(10), 200)
    d, _ = mesh.signed_distance(x)
    q = (x - c) @ R
    reference = -trimesh.proximity.signed_distance(ico, q)  # trimesh's is positive inside
    np.testing.assert_allclose(d, reference, atol=1e-9)
    bvh = fcl.BVHModel()
    bvh.beginModel(len(ico.vertices), len(ico.faces))
    bvh.addSubModel(ico.vertices, ico.faces)
    bvh.endModel()
    np.testing.assert_allclose(np.abs(d), fcl_signed(bvh, R, c, x), atol=1e-9)  # hollow: unsigned
    assert (d < 0).sum() > 30


def test_open_mesh_uses_its_convex_hull(tmp_path):
    size = np.array([0.4, 0.3, 0.2])
    whole = trimesh.creation.box(extents=size)
    open_box = trimesh.Trimesh(whole.vertices, whole.faces[2:], process=False)  # one side missing
    assert not open_box.is_watertight
    with pytest.warns(UserWarning, match="convex hull"):
        mesh = Mesh(open_box, name="crate")
    assert mesh.uses_hull and "uses_hull=True" in repr(mesh)
    x = query_points(mesh, np.random.default_rng(11), 100)
    d_hull = mesh.signed_distance(x)[0]
    np.testing.assert_allclose(d_hull, Box([0, 0, 0], size).signed_distance(x)[0], atol=1e-12)
    path = tmp_path / "box.stl"
    whole.export(path)
    from_file = Mesh(path)
    assert str(path) in repr(from_file)
    np.testing.assert_allclose(from_file.signed_distance(x)[0], d_hull, atol=1e-6)  # STL stores float32


def test_bad_meshes_raise():
    with pytest.raises(ObstacleError, match="empty"):
        Mesh(trimesh.Trimesh())
    flat = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2]])
    with warnings.catch_warnings(), pytest.raises(ObstacleError, match="flat|hull"):
        warnings.simplefilter("ignore")
        Mesh(flat)
    with pytest.raises(ObstacleError, match="no such file"):
        Mesh("/nonexistent/part.stl")
    with pytest.raises(ObstacleError, match="trimesh"):
        Mesh(np.zeros((3, 3)))
    with pytest.raises(ObstacleError, match="last row"):
        Mesh(trimesh.creation.box(), np.ones((4, 4)))


# --- the world: dense, sparse, membership ---------------------------------------------------------------


def mixed_world(rng, moving=True):
    ico = trimesh.creation.icosphere(1, radius=0.3)
    obstacles = [
        Box([0.5, 0, 0.2], [0.3, 0.2, 0.4], rot(1)),
        Sphere([0, 0.5, 0.3], 0.2),
        Plane([0, 0, -0.1], [0.1, 0, 1]),
        Capsule([-0.5, 0, 0], [-0.3, 0.4, 0.5], 0.1),
        Mesh(ico, pose(rot(2), [0, -0.6, 0.2])),
        Cylinder([0.3, 0.5, -0.2], 0.15, 0.4, rot(3)),
        Sphere([2, 2, 2], 0.1),
        Box([-3, 0, 0], [1, 1, 1]),
    ]
    if moving:
        for o in obstacles:
            o.velocity, o.angular_velocity = rng.normal(size=3), rng.normal(size=3)
    return World(obstacles)


def test_sparse_equals_dense_filtered():
    rng = np.random.default_rng(12)
    world = mixed_world(rng)
    x = rng.uniform(-1, 1, size=(60, 3))
    dense = world.signed_distance(x)
    assert isinstance(dense, SignedDistance) and dense.distance.shape == (60, len(world))
    for m in (-0.05, 0.0, 0.1, 0.3, 1.0, np.inf):
        sparse = world.signed_distance(x, max_distance=m)
        assert isinstance(sparse, Proximity)
        i, k = np.nonzero(dense.distance < m)
        order = np.lexsort((sparse.obstacle, sparse.point))
        np.testing.assert_array_equal(sparse.point[order], i)
        np.testing.assert_array_equal(sparse.obstacle[order], k)
        np.testing.assert_allclose(sparse.distance[order], dense.distance[i, k], atol=1e-12)
        for field in ("normal", "witness", "velocity"):
            np.testing.assert_allclose(getattr(sparse, field)[order], getattr(dense, field)[i, k], atol=1e-12)
    assert len(world.signed_distance(x, 1.0).distance) < 60 * len(world)  # something was pruned


def test_dense_columns_are_the_obstacles_own_distances():
    world = mixed_world(np.random.default_rng(13), moving=False)
    x = np.random.default_rng(14).uniform(-1, 1, size=(20, 3))
    dense = world.signed_distance(x)
    for k, obstacle in enumerate(world):
        d, n = obstacle.signed_distance(x)
        np.testing.assert_allclose(dense.distance[:, k], d, atol=1e-14)
        np.testing.assert_allclose(dense.normal[:, k], n, atol=1e-14)
    assert not dense.velocity.any()
    centers, radii = world.bounding_spheres()
    assert (np.linalg.norm(dense.witness - centers, axis=2) <= radii + 1e-12).all()


@pytest.mark.parametrize(
    "K", [30, 400]
)  # without and with the coarse pass against the points' bounding sphere
def test_pruning_never_drops_a_near_pair(K):
    # Far from the origin, the expansion ‖x‖² − 2x·c + ‖c‖² loses digits: the slack must cover it.
    rng = np.random.default_rng(15)
    base = np.array([1e4, -2e4, 5e3])
    spread = 1.0 if K < 100 else 4.0
    world = World(
        [Sphere(base + spread * rng.normal(size=3), 0.1) for _ in range(K)] + [Plane(base, [0, 0, 1])]
    )
    x = base + rng.normal(size=(40, 3))
    dense = world.signed_distance(x).distance
    for m in (0.05, 0.5, np.inf):
        sparse = world.signed_distance(x, m)
        assert len(sparse.distance) == (dense < m).sum()
        np.testing.assert_array_equal(dense[sparse.point, sparse.obstacle], sparse.distance)


def test_empty_world_and_no_points():
    world = World()
    assert world.signed_distance(np.zeros((5, 3))).distance.shape == (5, 0)
    assert len(world.signed_distance(np.zeros((5, 3)), 1.0).point) == 0
    world.add(Sphere([0, 0, 0], 1.0))
    assert world.signed_distance(np.zeros((0, 3))).normal.shape == (0, 1, 3)
    assert len(world.signed_distance(np.zeros((0, 3)), 1.0).distance) == 0
    assert world.signed_distance([2.0, 0, 0]).distance.shape == (1, 1)  # a single point


def test_names_membership_and_repr():
    a, b, c = Sphere([0, 0, 0], 0.1), Box([1, 0, 0], [1, 1, 1]), Sphere([2, 0, 0], 0.2, name="ball")
    world = World([a, b, c])
    assert world.names == ["sphere_0", "box_0", "ball"]
    assert world["ball"] is c and world[1] is b and "box_0" in world and c in world
    assert list(world) == [a, b, c] and len(world) == 3
    assert "Sphere(center=[2, 0, 0], radius=0.2, name='ball')" in repr(world)
    assert world.remove("box_0") is b and world.names == ["sphere_0", "ball"]
    assert world.signed_distance([[1.0, 0, 0]]).distance.shape == (1, 2)
    world.add(Sphere([5, 0, 0], 0.1))
    assert world.names[-1] == "sphere_2"  # the third sphere ("ball" is the second)
    with pytest.raises(WorldError, match="taken"):
        world.add(Sphere([0, 0, 0], 1.0, name="ball"))
    with pytest.raises(WorldError, match="already"):
        world.add(a)
    with pytest.raises(UnknownObstacleError, match="ball"):  # the message lists the names there are
        world["nothing"]
    with pytest.raises(UnknownObstacleError):
        world[7]
    with pytest.raises(WorldError, match="obstacle"):
        world.add("sphere")
    assert repr(World()) == "World([])"


# --- motion ------------------------------------------------------------------------------------------------


def rigid_trajectory(R0, p0, v, omega):
    """t → (pose, v, ω) for a constant-velocity screw motion: R(t) = exp([ω]× t) R0, p(t) = p0 + v t."""

    def trajectory(t):
        return pose(Rotation.from_rotvec(omega * t).as_matrix() @ R0, p0 + v * t), v, omega

    return trajectory


def test_distance_rate_is_minus_normal_dot_surface_velocity():
    rng = np.random.default_rng(16)
    world = mixed_world(rng, moving=False)
    for o in world:
        o.trajectory = rigid_trajectory(o.rotation, o.position, rng.normal(size=3), rng.normal(size=3))
    x, xd = rng.uniform(-1, 1, size=(40, 3)), rng.normal(size=(40, 3))
    t, h = 0.3, 1e-6
    world.update(t)
    assert world.time == t
    now = world.signed_distance(x)
    sparse = world.signed_distance(x, 0.5)

    def d_at(s):
        world.update(s)
        return world.signed_distance(x + xd * (s - t)).distance

    rate_fd = (d_at(t + h) - d_at(t - h)) / (2 * h)
    smooth = np.abs(d_at(t + h) + d_at(t - h) - 2 * now.distance) < 1e-8  # skip pairs at a kink
    assert smooth.mean() > 0.9
    np.testing.assert_allclose(now.rate(xd)[smooth], rate_fd[smooth], atol=1e-5)
    np.testing.assert_allclose(sparse.rate(xd), now.rate(xd)[sparse.point, sparse.obstacle], atol=1e-12)


def test_in_place_updates_are_seen():
    rng = np.random.default_rng(17)
    world = mixed_world(rng, moving=False)
    x = rng.uniform(-1, 1, size=(30, 3))
    world.signed_distance(x, 0.3)  # packs the world
    box, sphere, plane, capsule, mesh, cylinder = list(world)[:6]
    box.pose, box.size = pose(rot(20), [0.1, 0.1, 0.1]), [0.5, 0.5, 0.1]
    sphere.center, sphere.radius = [0, 0, 0], 0.4
    plane.normal = [1, 0, 0]
    capsule.a = [0.2, 0.2, 0.2]
    mesh.position = [0.3, 0, 0]
    cylinder.height, cylinder.velocity = 0.1, [1, 0, 0]
    fresh = World(
        [
            Box([0.1, 0.1, 0.1], [0.5, 0.5, 0.1], rot(20)),
            Sphere([0, 0, 0], 0.4),
            Plane(plane.point, [1, 0, 0]),
            Capsule([0.2, 0.2, 0.2], capsule.b, capsule.radius),
            Mesh(trimesh.creation.icosphere(1, radius=0.3), pose(mesh.rotation, [0.3, 0, 0])),
            Cylinder(cylinder.center, cylinder.radius, 0.1, cylinder.rotation, velocity=[1, 0, 0]),
            Sphere([2, 2, 2], 0.1),
            Box([-3, 0, 0], [1, 1, 1]),
        ]
    )
    a, b = world.signed_distance(x), fresh.signed_distance(x)
    for got, want in zip(a, b):
        np.testing.assert_allclose(got, want, atol=1e-12)
    sa, sb = world.signed_distance(x, 0.3), fresh.signed_distance(x, 0.3)
    np.testing.assert_allclose(sa.distance, sb.distance, atol=1e-12)


def test_set_positions_moves_everything_at_once():
    rng = np.random.default_rng(18)
    world, twin = mixed_world(rng, moving=False), mixed_world(rng, moving=False)
    x = rng.uniform(-1, 1, size=(30, 3))
    world.signed_distance(x, 0.5)
    twin.signed_distance(x, 0.5)
    P, V = rng.uniform(-1, 1, size=(len(world), 3)), rng.normal(size=(len(world), 3))
    world.set_positions(P, V)
    for o, p, v in zip(twin, P, V):
        o.position, o.velocity = p, v
    np.testing.assert_allclose(np.array([o.position for o in world]), P)
    for got, want in zip(world.signed_distance(x), twin.signed_distance(x)):
        np.testing.assert_allclose(got, want, atol=1e-12)
    a, b = world.signed_distance(x, 0.5), twin.signed_distance(x, 0.5)
    np.testing.assert_allclose(a.distance, b.distance, atol=1e-12)
    with pytest.raises(WorldError, match="shape"):
        world.set_positions(P[:-1])
    with pytest.raises(WorldError, match="NaN"):
        world.set_positions(P * np.nan)


def test_one_obstacle_in_two_worlds():
    ball = Sphere([0, 0, 0], 0.1)
    w1, w2 = World([ball]), World([Box([3, 0, 0], [1, 1, 1]), ball])
    w1.signed_distance([[1.0, 0, 0]]), w2.signed_distance([[1.0, 0, 0]])
    ball.center = [0.5, 0, 0]
    assert w1.signed_distance([[1.0, 0, 0]]).distance[0, 0] == pytest.approx(0.4)
    assert w2.signed_distance([[1.0, 0, 0]]).distance[0, 1] == pytest.approx(0.4)
    w1.remove(ball)
    ball.center = [0.8, 0, 0]
    assert w2.signed_distance([[1.0, 0, 0]]).distance[0, 1] == pytest.approx(0.1)


def test_set_positions_tells_the_other_worlds_of_a_shared_obstacle():
    ball = Sphere([0, 0, 0], 0.1)
    w1, w2 = World([ball]), World([Box([3, 0, 0], [1, 1, 1]), ball])
    x = [[1.0, 0, 0]]
    w1.signed_distance(x), w2.signed_distance(x)
    before = w1.version, w2.version
    w1.set_positions([[0.5, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    assert w1.version > before[0] and w2.version > before[1]
    assert ball.listeners == (w1, w2)
    assert w2.signed_distance(x).distance[0, 1] == pytest.approx(0.4)
    np.testing.assert_array_equal(w2.signed_distance(x).velocity[0, 1], [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(ball.velocity, [0.0, 1.0, 0.0])


def test_version_moves_on_every_change_and_only_then():
    ball, box = (
        Sphere([0, 0, 0], 0.1),
        Box([1, 0, 0], [0.2, 0.2, 0.2], trajectory=lambda t: ([1, t, 0], [0, 1, 0])),
    )
    world = World([ball])
    changes = [
        lambda: world.add(box),
        lambda: setattr(ball, "radius", 0.2),
        lambda: setattr(ball, "velocity", [1.0, 0.0, 0.0]),
        lambda: setattr(box, "rotation", Rotation.from_euler("z", 0.3).as_matrix()),
        lambda: world.update(0.5),
        lambda: world.set_positions([[0, 0, 0], [1, 0, 0]]),
        lambda: world.remove(ball),
    ]
    for change in changes:
        version = world.version
        change()
        assert world.version > version
    version = world.version
    world.signed_distance([[0.0, 0.0, 0.0]]), world.signed_distance([[0.0, 0.0, 0.0]], 0.5), len(world)
    ball.radius = 0.3  # no longer in this world
    assert world.version == version


def test_a_snapshot_is_read_only_and_the_same_until_a_change():
    box = Box(
        [0.1, 0.2, 0.3], [0.2, 0.4, 0.6], rotation=Rotation.from_euler("x", 0.2).as_matrix(), name="crate"
    )
    snap = box.snapshot()
    assert snap.kind == "box" and snap.name == "crate"
    np.testing.assert_array_equal(snap.position, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(snap.pose, box.pose)
    np.testing.assert_array_equal(snap.shape["size"], [0.2, 0.4, 0.6])
    for value in (snap.position, snap.rotation, snap.velocity, snap.angular_velocity, snap.shape["size"]):
        with pytest.raises(ValueError):
            value[0] = 1.0
    with pytest.raises(TypeError):
        snap.shape["size"] = None
    assert box.snapshot() is snap
    box.velocity = [1.0, 0.0, 0.0]  # a new snapshot, the same shape; the old one as it was
    assert box.snapshot() is not snap and box.snapshot().shape is snap.shape
    assert not snap.velocity.any() and snap.position is box.snapshot().position
    box.size = [0.3, 0.3, 0.3]  # a new shape
    assert box.snapshot().shape is not snap.shape
    np.testing.assert_array_equal(snap.shape["size"], [0.2, 0.4, 0.6])
    box.position = [0.0, 0.0, 0.0]
    np.testing.assert_array_equal(snap.position, [0.1, 0.2, 0.3])
    shapes = {
        "sphere": (Sphere([0, 0, 0], 0.1), {"radius": 0.1}),
        "capsule": (Capsule([0, 0, 0], [0, 0, 0.4], 0.1), {"length": 0.4, "radius": 0.1}),
        "cylinder": (Cylinder([0, 0, 0], 0.1, 0.3), {"radius": 0.1, "height": 0.3}),
        "plane": (Plane([0, 0, 0], [0, 0, 1]), {}),
    }
    for kind, (obstacle, shape) in shapes.items():
        assert obstacle.snapshot().kind == kind and dict(obstacle.snapshot().shape) == pytest.approx(shape)


def test_an_obstacle_kind_must_write_the_abstract_members():
    from rmptree.world import Obstacle

    class Half(Obstacle):  # no distance(), no describe()
        kind = "half"
        bounding_radius = 1.0

        def parameters(self):
            return {"position": self.position}

    with pytest.raises(TypeError, match="distance"):
        Half([0.0, 0.0, 0.0])
    with pytest.raises(TypeError):
        Obstacle([0.0, 0.0, 0.0])


def test_trajectory_of_positions():
    ball = Sphere([0, 0, 0], 0.1, trajectory=lambda t: ([t, 0, 0], [1, 0, 0]))
    world = World([ball, Box([5, 0, 0], [1, 1, 1])])
    world.update(2.0)
    np.testing.assert_allclose(ball.center, [2, 0, 0])
    result = world.signed_distance([[2.5, 0, 0]], 1.0)
    np.testing.assert_allclose(result.velocity, [[1, 0, 0]])
    assert "trajectory=<lambda>" in repr(ball)


def test_trajectories_set_or_added_later_are_followed():
    box = Box([5, 0, 0], [1, 1, 1])
    world = World([box])
    world.update(1.0)  # nothing moves: the world keeps that no obstacle has a trajectory
    box.trajectory = lambda t: ([5, t, 0], [0, 1, 0])
    world.update(2.0)
    np.testing.assert_allclose(box.center, [5, 2, 0])
    ball = world.add(Sphere([0, 0, 0], 0.1, trajectory=lambda t: ([0, 0, t], [0, 0, 1])))
    world.update(3.0)
    np.testing.assert_allclose(ball.center, [0, 0, 3])
    box.trajectory = None
    world.remove(ball)
    world.update(4.0)
    np.testing.assert_allclose(box.center, [5, 3, 0])
    np.testing.assert_allclose(ball.center, [0, 0, 3])


def test_bad_trajectories_keep_the_last_valid_state():
    def broken(t):
        if t > 1:
            raise IndexError("no data after t = 1")
        return [t, 0, 0], [1, 0, 0]

    ball = Sphere([0, 0, 0], 0.1, trajectory=broken, name="ball")
    world = World([ball])
    world.update(0.5)
    with pytest.raises(TrajectoryError, match=r"'ball'.*IndexError"):
        world.update(2.0)
    np.testing.assert_allclose(ball.center, [0.5, 0, 0])
    for bad in ([np.nan, 0, 0], [1, 0, 0]), ([0, 0], [1, 0, 0]), ([0, 0, 0],), (np.eye(4) * 2, [0, 0, 0]), 7:
        ball.trajectory = lambda t, bad=bad: bad
        with pytest.raises(TrajectoryError, match="invalid"):
            world.update(0.7)
        np.testing.assert_allclose(ball.center, [0.5, 0, 0])
    assert np.isfinite(world.signed_distance([[1.0, 0, 0]]).distance).all()
    with pytest.raises(WorldError, match="finite"):
        world.update(np.nan)
    with pytest.raises(ObstacleError, match="callable"):
        ball.trajectory = "not a function"


# --- bad input ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "make",
    [
        lambda: Sphere([0, 0, 0], 0.0),
        lambda: Sphere([0, 0, 0], -1.0),
        lambda: Sphere([0, np.nan, 0], 1.0),
        lambda: Sphere([0, 0], 1.0),
        lambda: Sphere([0, 0, 0], np.inf),
        lambda: Box([0, 0, 0], [1, 0, 1]),
        lambda: Box([0, 0, 0], [1, 1, 1], np.ones((3, 3))),
        lambda: Box([0, 0, 0], [1, 1, 1], np.diag([1.0, 1.0, -1.0])),  # a reflection
        lambda: Box([0, 0, 0], [1, 1, 1], np.eye(3) * (1 + 1e-3)),
        lambda: Capsule([0, 0, 0], [1, 0, 0], 0.0),
        lambda: Capsule([0, 0, np.inf], [1, 0, 0], 0.1),
        lambda: Cylinder([0, 0, 0], 0.1, 0.0),
        lambda: Cylinder([0, 0, 0], -0.1, 1.0),
        lambda: Plane([0, 0, 0], [0, 0, 0]),
        lambda: Plane([0, 0, 0], [1e-20, 0, 0]),
        lambda: Sphere([0, 0, 0], "big"),
        lambda: Sphere([0, 0, 0], 1.0, name=""),
        lambda: Sphere([0, 0, 0], 1.0, velocity=[np.nan, 0, 0]),
        lambda: Sphere([1e200, 0, 0], 1.0),  # its square would overflow
        lambda: Box([0, 0, 0], [1, 1e300, 1]),
    ],
)
def test_degenerate_shapes_raise(make):
    with pytest.raises(ObstacleError) as info:
        make()
    assert isinstance(info.value, RmpTreeError) and isinstance(info.value, ValueError)


def test_bad_updates_raise_and_keep_the_world_valid():
    box = Box([0, 0, 0], [1, 1, 1], name="crate")
    world = World([box])
    x = np.array([[2.0, 0, 0]])
    before = world.signed_distance(x).distance.copy()
    for field, value in [
        ("position", [np.inf, 0, 0]),
        ("size", [1, -1, 1]),
        ("rotation", np.zeros((3, 3))),
        ("pose", np.full((4, 4), np.nan)),
        ("velocity", [1, 2]),
        ("angular_velocity", "fast"),
    ]:
        with pytest.raises(ObstacleError, match=r"'crate'"):
            setattr(box, field, value)
    np.testing.assert_array_equal(world.signed_distance(x).distance, before)
    box.rotation = rot(1) + 1e-9  # nearly a rotation: accepted, made exact
    np.testing.assert_allclose(box.rotation.T @ box.rotation, np.eye(3), atol=1e-15)


def test_bad_points_raise():
    world = World([Sphere([0, 0, 0], 1.0)])
    with pytest.raises(ShapeError):
        world.signed_distance(np.zeros((4, 2)))
    with pytest.raises(NonFiniteError):
        world.signed_distance([[0, np.nan, 0]])
    with pytest.raises(ShapeError):
        world.signed_distance("points")
    with pytest.raises(ShapeError, match="beyond"):
        world.signed_distance([[1e200, 0, 0]])
    with pytest.raises(WorldError, match="max_distance"):
        world.signed_distance(np.zeros((1, 3)), max_distance=np.nan)
    with pytest.raises(WorldError, match="max_distance"):
        world.signed_distance(np.zeros((1, 3)), max_distance="far")


# --- random shapes, poses and points ---------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(kind=st.sampled_from(KINDS), seed=st.integers(0, 2**32 - 1), scale=st.floats(0.01, 3.0))
def test_random_shapes_agree_with_fcl_and_themselves(kind, seed, scale):
    rng = np.random.default_rng(seed)
    obstacle, _, R, c, geom = make_shape(kind, rng, scale)
    x = fcl_safe(kind, obstacle, query_points(obstacle, rng, 24))
    world = World([obstacle, Sphere(c + 10 * scale, scale)])
    dense = world.signed_distance(x)
    d = dense.distance[:, 0]
    assert np.isfinite(dense.distance).all() and np.isfinite(dense.normal).all()
    np.testing.assert_allclose(np.linalg.norm(dense.normal, axis=2), 1.0, atol=1e-12)
    on_surface = obstacle.signed_distance(dense.witness[:, 0])[0]
    np.testing.assert_allclose(on_surface, 0.0, atol=1e-12 * (1 + scale))
    assert (np.abs(d) <= np.linalg.norm(x - c, axis=1) + obstacle.bounding_radius + 1e-12).all()
    assert_matches_fcl(d, fcl_signed(geom, R, c, x), scale)
    sparse = world.signed_distance(x, 0.1 * scale)
    near = np.nonzero(dense.distance < 0.1 * scale)
    assert sorted(zip(sparse.point, sparse.obstacle)) == sorted(zip(*near))
