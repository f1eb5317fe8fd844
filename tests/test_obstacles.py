"""Sphere-to-obstacle distances in a tree: a node of varying dimension, the obstacles' own motion in ḋ, and
the pullback of an elementwise avoidance leaf over the active pairs."""

import numpy as np
import pytest

import rmptree as rt
from rmptree._tiny import tiny_robot
from rmptree.errors import ShapeError
from rmptree.tree import TreeError
from rmptree.world import Box, Sphere


def scene(influence=0.3):
    robot = tiny_robot()
    centres = rt.maps.LinkSpheres(robot).value(robot.q0).reshape(-1, 3)
    world = rt.World(
        [Sphere(centres[2] + [0.0, 0.12, 0.0], 0.05), Box(centres[4] + [0.0, 0.0, 0.2], [0.1, 0.1, 0.1])]
    )
    tree = rt.Tree(robot.dof)
    node = tree.root.add(rt.maps.ObstacleDistances(robot, world, influence=influence), name="obstacles")
    node.add(rt.leaves.CollisionAvoidance(epsilon=0.2, alpha=1e-5, eta=0.5))
    tree.root.add(rt.leaves.Damper(w=0.1))
    return robot, world, tree, node


def test_avoidance_over_the_active_pairs_is_the_flattened_sum():
    robot, world, tree, node = scene()
    q, qd = robot.q0, np.array([0.3, -0.2, 0.1, 0.4])
    res = tree.resolve(q, qd)
    d, J, a = node.map.evaluate(q, qd)
    assert 0 < d.size < len(node.map.radii) * len(world)  # only the pairs that matter
    M, f = rt.leaves.CollisionAvoidance(epsilon=0.2, alpha=1e-5, eta=0.5).evaluate(d, J @ qd)
    expected_M = J.T @ (M[:, None] * J) + 0.1 * np.eye(robot.dof)
    expected_f = J.T @ (f - M * a) - 0.1 * qd
    np.testing.assert_allclose(res.metric, expected_M, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res.force, expected_f, rtol=1e-10, atol=1e-12)
    assert "obstacles: ObstacleDistances" in str(tree) and "R^K (varies)" in str(tree)


def test_no_active_pair_is_no_contribution():
    robot, world, tree, node = scene()
    for obstacle in world:
        obstacle.position = obstacle.position + np.array([10.0, 0.0, 0.0])
    res = tree.resolve(robot.q0, np.zeros(robot.dof))
    assert node.map.pairs[0].size == 0
    np.testing.assert_allclose(res.metric, 0.1 * np.eye(robot.dof))


def test_a_moving_obstacle_enters_the_distance_rate():
    robot, world, tree, node = scene(influence=1.0)
    ball = world[0]
    ball.velocity = np.array([0.0, -0.4, 0.1])
    q = robot.q0
    res = tree.resolve(q, np.zeros(robot.dof))  # the robot at rest: ḋ comes from the ball alone
    rate = res.states()["root/obstacles"][1]
    i, o = node.map.pairs
    d0 = node.map.value(q)
    h, centre = 1e-6, ball.position.copy()
    ball.position = centre + h * ball.velocity
    d_plus = node.map.value(q)
    ball.position = centre - h * ball.velocity
    d_minus = node.map.value(q)
    ball.position = centre
    on_ball = o == 0
    assert on_ball.any() and d_plus.shape == d0.shape
    np.testing.assert_allclose(rate[on_ball], ((d_plus - d_minus) / (2 * h))[on_ball], atol=1e-7)
    np.testing.assert_allclose(rate[~on_ball], 0.0, atol=1e-12)


def test_a_varying_node_takes_only_elementwise_leaves():
    robot, world, tree, node = scene()
    with pytest.raises(TreeError, match="varies"):
        node.add(rt.maps.Identity())
    with pytest.raises(ShapeError, match="varies"):
        node.add(rt.leaves.Quadratic(stiffness=np.eye(2)))


def test_obstacle_distances_checks_its_inputs():
    with pytest.raises(ShapeError, match="World"):
        rt.maps.ObstacleDistances(tiny_robot(), [Sphere([0, 0, 0], 0.1)])


def test_each_shapes_curvature_term_is_the_derivative_of_its_normal():
    """vᵀ(∇n)v from the shapes' exact formulas equals a central difference of the normal along v, at random
    points inside, outside, beside edges, rims and caps (and a mesh, which takes the difference itself)."""
    import trimesh

    from rmptree.world import Capsule, Cylinder, Mesh, Plane

    rng = np.random.default_rng(4)
    turn = rt.maps.obstacles._rotation(rng)
    shapes = [
        Sphere([0.1, 0.2, 0.3], 0.2),
        Box([0.0, 0.1, 0.0], [0.3, 0.2, 0.4], rotation=turn),
        Capsule([0.0, 0.0, 0.0], [0.3, 0.1, -0.2], 0.1),
        Cylinder([0.0, 0.0, 0.1], 0.15, 0.4, rotation=turn),
        Plane([0.0, 0.0, 0.0], [0.0, 0.3, 1.0]),
        Mesh(trimesh.creation.icosphere(subdivisions=2, radius=0.2)),
    ]
    x, v = 0.4 * rng.normal(size=(3000, 3)), rng.normal(size=(3000, 3))
    for shape in shapes:
        exact = type(shape).pair_terms(x, shape.parameters(), v)[2]
        h = 1e-6
        n_plus, n_minus = shape.signed_distance(x + h * v)[1], shape.signed_distance(x - h * v)[1]
        fd = np.einsum("ij,ij->i", (n_plus - n_minus) / (2 * h), v)
        np.testing.assert_allclose(exact, fd, rtol=1e-4, atol=1e-4, err_msg=type(shape).__name__)
