"""The hot path of ObstacleDistances, ``SpherePairQuery.query``: the same pairs, distances, normals, curvature
terms and obstacle velocities as each obstacle's own formulas, for every kind, moving and spinning, after
in-place changes, and with the coarse pass of large worlds."""

import numpy as np
import pytest
import trimesh

from rmptree.errors import ShapeError
from rmptree.world import (
    SKIN,
    Box,
    Capsule,
    Cylinder,
    Mesh,
    Plane,
    Sphere,
    SpherePairQuery,
    World,
    WorldError,
)


def turn(rng):
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    return Q if np.linalg.det(Q) > 0 else -Q


def mixed(rng, moving=True):
    def motion():
        if not moving:
            return {}
        return {"velocity": rng.normal(size=3), "angular_velocity": rng.normal(size=3)}

    return World(
        [
            Box(rng.uniform(-0.5, 0.5, 3), rng.uniform(0.1, 0.5, 3), rotation=turn(rng), **motion()),
            Sphere(rng.uniform(-0.5, 0.5, 3), 0.2, **motion()),
            Cylinder(rng.uniform(-0.5, 0.5, 3), 0.15, 0.4, rotation=turn(rng), **motion()),
            Capsule(rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.5, 0.5, 3), 0.1, **motion()),
            Plane([0, 0, -0.6], rng.normal(size=3) * 0.1 + [0, 0, 1], **motion()),
            Mesh(trimesh.creation.icosphere(1, radius=0.25), **motion()),
            Box(rng.uniform(-0.5, 0.5, 3), rng.uniform(0.1, 0.5, 3), **motion()),
            Sphere(rng.uniform(-0.5, 0.5, 3), 0.05, **motion()),
            Capsule([0.1, 0.1, 0.1], [0.1, 0.1, 0.1], 0.1, **motion()),  # a = b: a ball
        ]
    )


def reference(world, x, r, v, m):
    """Brute force: every (sphere, obstacle) pair from the obstacle's own formulas, sorted by pair."""
    rows = []
    for k, o in enumerate(world):
        d, n = o.signed_distance(x)
        d = d - r
        for i in np.flatnonzero(d < m):
            vo = o.surface_velocity(x[i])[0]
            u = (v[i] - vo)[None]
            _, _, c = type(o).pair_terms(x[i][None], o.parameters(), u)
            rows.append((i, k, d[i], n[i], float(np.squeeze(c)), float(n[i] @ u[0])))
    rows.sort(key=lambda row: (row[0], row[1]))
    return rows


def check(world, x, r, v, m, query=None):
    """The query's pairs (a new query unless one is given) against the brute-force reference."""
    a = np.cos(7.0 * x) - v  # the centres' accelerations: any smooth field
    query = SpherePairQuery(world, r, m) if query is None else query
    got = query.query(np.stack([x.T, v.T, a.T]))
    want = reference(world, x, r, v, m)
    order = np.lexsort((got.obstacle, got.sphere))
    assert len(order) == len(want)
    if not want:
        return got
    i, k, d, n, c, rate = (np.array(col) for col in zip(*want))
    np.testing.assert_array_equal(got.sphere[order], i)
    np.testing.assert_array_equal(got.obstacle[order], k)
    np.testing.assert_allclose(got.distance[order], d, atol=1e-12)
    np.testing.assert_allclose(got.normal[:, order].T, n, atol=1e-12)
    np.testing.assert_allclose(got.curvature[order], c, rtol=1e-6, atol=1e-6)  # meshes: a difference
    np.testing.assert_allclose(got.rate[order], rate, atol=1e-12)  # ḋ = nᵀ(v − v_o)
    # d̈ at the centres' accelerations (the obstacles' own left out): nᵀa + uᵀ(∇n)u
    acceleration = np.einsum("kj,kj->k", n, a[i]) + c
    np.testing.assert_allclose(got.acceleration[order], acceleration, rtol=1e-6, atol=1e-6)
    return got


@pytest.mark.parametrize("moving", [False, True])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sphere_pairs_equal_each_obstacles_own_formulas(seed, moving):
    rng = np.random.default_rng(seed)
    world = mixed(rng, moving)
    x = rng.uniform(-0.8, 0.8, size=(80, 3))  # many inside boxes, spheres, capsules: the masked branch
    r = rng.uniform(0.0, 0.1, size=80)
    v = rng.normal(size=(80, 3))
    for m in (0.0, 0.1, 0.3, 2.0):
        got = check(world, x, r, v, m)
    assert (got.distance < -0.05).any() and len(got.sphere) > 100  # deep overlaps were among them


@pytest.mark.parametrize("moving", [False, True])
def test_sphere_pairs_are_right_while_their_candidates_are_kept_and_when_found_again(moving):
    # The candidates are kept while no sphere has moved SKIN from where they were found (a Verlet list).
    rng = np.random.default_rng(11)
    world = mixed(rng, moving)
    x, r, v = rng.uniform(-0.8, 0.8, (60, 3)), rng.uniform(0.0, 0.1, 60), rng.normal(size=(60, 3))
    query = SpherePairQuery(world, r, 0.2)
    kept = found = 0
    for step in range(40):
        before = query.searches
        check(world, x, r, v, 0.2, query)
        kept += query.searches == before
        found += query.searches > before
        x = x + rng.uniform(-1.0, 1.0, x.shape) * 0.3 * SKIN  # a few steps within the skin, then past it
        if step % 10 == 9:
            world.signed_distance(x, max_distance=0.1)  # a query of points between changes nothing
    assert kept >= 15 and found >= 5
    for change in (
        lambda: setattr(world[1], "radius", 0.3),
        lambda: setattr(world[0], "position", world[0].position + 0.01),
        lambda: world.set_positions([o.position for o in world]),
        lambda: world.add(Sphere([0.0, 0.0, 0.0], 0.05)),
        lambda: world.remove(world[-1]),
    ):  # any change of the world: found again
        before = query.searches
        change()
        check(world, x, r, v, 0.2, query)
        assert query.searches == before + 1
        check(world, x, r, v, 0.2, query)
        assert query.searches == before + 1  # and kept again


def test_sphere_pair_query_refuses_bad_input():
    world = World([Sphere([0.0, 0.0, 0.0], 0.1)])
    with pytest.raises(WorldError, match="influence"):
        SpherePairQuery(world, [0.1, 0.2], -1.0)
    with pytest.raises(WorldError, match="radii"):
        SpherePairQuery(world, [0.1, np.nan], 0.3)
    with pytest.raises(ShapeError, match="radii"):
        SpherePairQuery(world, [[0.1]], 0.3)
    query = SpherePairQuery(world, [0.1, 0.2], 0.3)
    with pytest.raises(ShapeError, match=r"\(3, 3, 2\)"):
        query.query(np.zeros((3, 3, 3)))
    assert "2 spheres" in repr(query)


def test_sphere_pairs_follow_changes_in_place_and_set_positions():
    rng = np.random.default_rng(5)
    world = mixed(rng, moving=False)
    x, r, v = rng.uniform(-0.8, 0.8, (50, 3)), rng.uniform(0, 0.1, 50), rng.normal(size=(50, 3))
    check(world, x, r, v, 0.3)
    box, sphere, _, capsule = list(world)[:4]
    box.size, box.rotation = [0.6, 0.1, 0.2], turn(rng)
    sphere.radius = 0.35
    capsule.b = [0.4, -0.3, 0.2]
    check(world, x, r, v, 0.3)
    world.set_positions(rng.uniform(-0.5, 0.5, (len(world), 3)), rng.normal(size=(len(world), 3)))
    check(world, x, r, v, 0.3)
    world.add(Box([0.0, 0.0, 0.0], [0.3, 0.3, 0.3]))
    world.remove(sphere)
    check(world, x, r, v, 0.3)


@pytest.mark.parametrize("K", [30, 400])  # without and with the coarse pass
def test_sphere_pairs_never_drop_a_near_pair_far_from_the_origin(K):
    rng = np.random.default_rng(6)
    base = np.array([1e4, -2e4, 5e3])
    obstacles = [Sphere(base + 4.0 * rng.normal(size=3), 0.1) for _ in range(K // 2)]
    obstacles += [Box(base + 4.0 * rng.normal(size=3), [0.2, 0.1, 0.3]) for _ in range(K // 2)]
    world = World(obstacles)
    x = base + 2.0 * rng.normal(size=(40, 3))
    r, v = rng.uniform(0.0, 0.2, 40), rng.normal(size=(40, 3))
    for m in (0.05, 0.5, 3.0):
        check(world, x, r, v, m)


def test_a_kind_that_says_it_is_a_rounded_box_takes_the_compiled_formula():
    """A kind of the user's that writes only ``rounded_box()`` (and a numpy distance of its own) is evaluated by
    the compiled rounded-box formula in the World's queries and the sphere pairs, the same as a Box."""
    from rmptree.world import Obstacle

    class Slab(Obstacle):
        kind = "slab"

        def __init__(self, center, half, **kw):
            super().__init__(center, None, **kw)
            self.half = np.asarray(half, dtype=float)

        bounding_radius = property(lambda self: float(np.linalg.norm(self.half)))

        def parameters(self):
            return {"position": self._p, "half": self.half}

        @classmethod
        def distance(cls, x, params):
            raise AssertionError("the compiled formula, not this, evaluates a rounded box")

        def rounded_box(self):
            return self.half, 0.0

        def describe(self):
            return [f"half={self.half}"]

    rng = np.random.default_rng(7)
    slab, box = Slab([0.1, 0.2, 0.3], [0.1, 0.2, 0.05]), Box([0.1, 0.2, 0.3], [0.2, 0.4, 0.1])
    x = 0.4 * rng.normal(size=(200, 3))
    ours, ref = World([slab]).signed_distance(x), World([box]).signed_distance(x)
    np.testing.assert_array_equal(ours.distance, ref.distance)
    np.testing.assert_array_equal(ours.normal, ref.normal)
    r, xv = np.full(200, 0.01), np.stack([x.T, rng.normal(size=(3, 200)), np.zeros((3, 200))])
    got = SpherePairQuery(World([slab]), r, 0.2).query(xv)
    want = SpherePairQuery(World([box]), r, 0.2).query(xv)
    assert len(got.distance) > 10
    for a, b in zip(got, want):
        np.testing.assert_array_equal(a, b)
