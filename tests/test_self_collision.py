"""Self-collision distances: the candidate pairs (no same-body, adjacent or SRDF-disabled pair), contact-free
at q0 and overlapping when the arm folds onto itself, the Jacobian on the real pair set, and the pullback of an
elementwise avoidance leaf over the active pairs."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

import rmptree as rt
from rmptree._tiny import tiny_robot
from rmptree.errors import ParameterError, RobotError, ShapeError
from rmptree.maps.self_collision import link_bodies, link_pair_reasons, self_collision_pairs
from rmptree.spheres import SphereSet


@pytest.fixture(scope="module")
def panda():
    return rt.robots.load("panda")


def folded(robot, wrist=0.6):
    """The Panda's q0 with the elbow at its limit and the wrist bent: the hand comes down onto link 1."""
    q = robot.q0.copy()
    q[3] = robot.lower[3]
    q[5] = wrist
    return q


def srdf_pairs(path) -> set[frozenset]:
    """The SRDF's disabled pairs, read here independently of the module."""
    return {
        frozenset((e.get("link1"), e.get("link2")))
        for e in ET.parse(path).getroot().iter("disable_collisions")
    }


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_candidates_skip_same_body_adjacent_and_srdf_disabled_pairs(name):
    robot = rt.robots.load(name)
    m = rt.maps.SelfDistances(robot)
    bodies, parents = link_bodies(robot), robot.model.parents
    disabled = srdf_pairs(robot.srdf_path)
    i, j = m.candidate_pairs
    assert len(i) > 0 and (i < j).all()
    for a, b in {(m.links[p], m.links[q]) for p, q in zip(i, j)}:
        ba, bb = bodies[a], bodies[b]
        assert ba != bb, (a, b)
        assert parents[ba] != bb and parents[bb] != ba, (a, b)
        assert frozenset((a, b)) not in disabled, (a, b)
        assert (a, b) in m.link_pairs
    # Every sphere pair is either a candidate or excluded for exactly one reason.
    N = len(m.radii)
    assert len(i) + sum(m.excluded.values()) == N * (N - 1) // 2
    assert m.excluded["overlapping at q0"] == m.dropped_at_q0 == len(m.overlapping_at_q0[0])
    assert set(m.link_pairs) == set(self_collision_pairs(robot))


def test_panda_fixed_joints_make_one_body(panda):
    bodies = link_bodies(panda)
    # The hand and the (locked) fingers ride on joint 7 with link 7: never a self-collision pair among them.
    assert bodies["panda_hand"] == bodies["panda_leftfinger"] == bodies["panda_link7"] == 7
    reasons = link_pair_reasons(panda)
    assert reasons[("panda_link7", "panda_hand")] == "same body"
    assert reasons[("panda_link6", "panda_hand")] == "adjacent"  # body 6 is body 7's parent
    assert reasons[("panda_link3", "panda_hand")] == "srdf"
    assert reasons[("panda_link1", "panda_hand")] is None
    assert ("panda_link1", "panda_hand") in self_collision_pairs(panda)


def test_no_pair_overlaps_at_q0(panda):
    m = rt.maps.SelfDistances(panda)
    d = m.value(panda.q0)
    assert d.size > 0 and d.min() > 0 and (d < m.influence).all()
    # ``pairs`` names each coordinate: recompute the distances from the sphere centres.
    c = rt.maps.LinkSpheres(panda).value(panda.q0).reshape(-1, 3)
    i, j = m.pairs
    np.testing.assert_allclose(d, np.linalg.norm(c[i] - c[j], axis=1) - m.radii[i] - m.radii[j], atol=1e-14)


def test_folding_the_arm_onto_itself_overlaps(panda):
    m = rt.maps.SelfDistances(panda)
    q = folded(panda)
    panda.check_within_limits(q)
    d = m.value(q)
    k = int(np.argmin(d))
    assert d[k] < -0.05  # spheres overlap by centimetres (the meshes themselves touch here too)
    i, j = m.pairs
    assert {m.links[i[k]], m.links[j[k]]} == {"panda_link1", "panda_hand"}


def test_jacobian_on_the_panda_pair_set(panda):
    m = rt.maps.SelfDistances(panda, influence=10.0)  # every candidate active: the real pair set, fixed
    rng = np.random.default_rng(4)
    for _ in range(3):
        q = rng.uniform(panda.lower, panda.upper)
        result = rt.check_map(m, q, rng.normal(size=panda.dof))
        assert result.ok, str(result)
        assert result.jacobian.shape == (len(m.candidate_pairs[0]), panda.dof)


def avoidance_tree(robot, influence=0.2):
    tree = rt.Tree(robot.dof)
    node = tree.root.add(rt.maps.SelfDistances(robot, influence=influence), name="self")
    node.add(rt.leaves.CollisionAvoidance(epsilon=0.2, alpha=1e-5, eta=0.5))
    tree.root.add(rt.leaves.Damper(w=0.1))
    return tree, node


def test_avoidance_over_the_active_pairs_resolves(panda):
    tree, node = avoidance_tree(panda)
    rng = np.random.default_rng(2)
    q, qd = folded(panda, wrist=1.6), rng.normal(size=panda.dof) * 0.3
    res = tree.resolve(q, qd)
    assert np.isfinite(res.qdd).all() and np.isfinite(res.metric).all()
    d, J, a = node.map.evaluate(q, qd)
    M, f = rt.leaves.CollisionAvoidance(epsilon=0.2, alpha=1e-5, eta=0.5).evaluate(d, J @ qd)
    np.testing.assert_allclose(res.metric, J.T @ (M[:, None] * J) + 0.1 * np.eye(panda.dof), rtol=1e-10)
    np.testing.assert_allclose(res.force, J.T @ (f - M * a) - 0.1 * qd, rtol=1e-9, atol=1e-9)
    assert "self: SelfDistances" in str(tree) and "R^K (varies)" in str(tree)
    # Folded through: overlapping pairs still give a finite acceleration.
    assert np.isfinite(tree.resolve(folded(panda), qd).qdd).all()


def test_avoidance_pushes_the_closest_pair_apart(panda):
    tree, node = avoidance_tree(panda)
    q = folded(panda, wrist=1.40)  # the fingers ~1-2 cm above link 1
    res = tree.resolve(q, np.zeros(panda.dof))
    d, J, _ = node.map.evaluate(q, np.zeros(panda.dof))
    k = int(np.argmin(d))
    assert 0 < d[k] < 0.03
    assert J[k] @ res.qdd > 0  # at rest d̈ = J q̈: the closest pair accelerates apart


def test_the_srdf_can_be_given_or_left_out(panda, tmp_path):
    default = rt.maps.SelfDistances(panda)
    explicit = rt.maps.SelfDistances(panda, srdf=panda.srdf_path)
    none = rt.maps.SelfDistances(panda, srdf=False)
    np.testing.assert_array_equal(default.candidate_pairs[0], explicit.candidate_pairs[0])
    assert none.excluded["srdf"] == 0
    assert len(none.candidate_pairs[0]) + none.dropped_at_q0 == (
        len(default.candidate_pairs[0]) + default.dropped_at_q0 + default.excluded["srdf"]
    )
    with pytest.raises(RobotError, match="not found"):
        rt.maps.SelfDistances(panda, srdf=tmp_path / "missing.srdf")
    bad = tmp_path / "bad.srdf"
    bad.write_text("<robot><disable_collisions link1='a'")
    with pytest.raises(RobotError, match="cannot parse"):
        rt.maps.SelfDistances(panda, srdf=bad)
    other = tmp_path / "other.srdf"
    other.write_text('<robot name="x"><disable_collisions link1="base_link" link2="shoulder_link"/></robot>')
    with pytest.raises(RobotError, match="names none"):
        rt.maps.SelfDistances(panda, srdf=other)


def test_srdf_default_disables_with_enabled_exceptions(tmp_path):
    robot = tiny_robot()
    srdf = tmp_path / "tiny.srdf"
    srdf.write_text(
        '<robot name="tiny"><disable_default_collisions link="l1"/>'
        '<enable_collisions link1="l1" link2="tip"/></robot>'
    )
    assert self_collision_pairs(robot, srdf=srdf) == [("l1", "tip"), ("l2", "l4"), ("l2", "tip")]
    assert self_collision_pairs(robot) == [
        ("l1", "l3"),
        ("l1", "l4"),
        ("l1", "tip"),
        ("l2", "l4"),
        ("l2", "tip"),
    ]


def test_pairs_overlapping_at_q0_are_dropped():
    robot = tiny_robot()
    spheres = robot.spheres
    # A big sphere on l3 reaching l1's sphere at q0: that pair becomes an allowed contact.
    c = rt.maps.LinkSpheres(robot).value(robot.q0).reshape(-1, 3)
    big = SphereSet(
        spheres.links,
        spheres.centers,
        np.r_[spheres.radii[:3], np.linalg.norm(c[3] - c[0]), spheres.radii[4:]],
    )
    m = rt.maps.SelfDistances(robot, spheres=big)
    assert m.dropped_at_q0 >= 1 and (0, 3) in set(zip(*m.overlapping_at_q0))
    assert (0, 3) not in set(zip(*m.candidate_pairs))
    assert len(m.candidate_pairs[0]) + m.dropped_at_q0 == 7


def test_self_distances_checks_its_inputs(panda):
    with pytest.raises(ShapeError, match="Robot"):
        rt.maps.SelfDistances("panda")
    with pytest.raises(ParameterError, match="influence"):
        rt.maps.SelfDistances(panda, influence=0.0)
    with pytest.raises(ShapeError, match="dimension"):
        rt.maps.SelfDistances(panda).output_dim_for(3)
    assert repr(rt.maps.SelfDistances(panda)).startswith("SelfDistances(panda, ")
