"""The contact check on the Panda's collision meshes: contacts named by link and obstacle, clearances against
brute-force references computed with trimesh, planes, moving and changing worlds, and contacts in rollouts."""

import numpy as np
import pytest
import trimesh

import rmptree as rt
from rmptree._tiny import tiny_robot
from rmptree.errors import NotSupportedError, ParameterError, RobotError, UnknownFrameError
from rmptree.record.meshes import link_meshes
from rmptree.world import Box, Capsule, Cylinder, Mesh, Obstacle, Plane, Sphere

DT = 0.01


@pytest.fixture(scope="module")
def panda():
    return rt.robots.load("panda")


def link_mesh(robot, link, q):
    """The link's collision mesh (trimesh) in the world at q."""
    m = link_meshes(robot, collision=True)[link]
    mesh = trimesh.Trimesh(np.asarray(m.vertices, dtype=float), m.triangles, process=True)
    mesh.apply_transform(robot.frame_pose(link, q))
    return mesh


@pytest.fixture(scope="module")
def hand(panda):
    """The hand's world mesh at q0, its hull, and the largest hull triangle on its side (away from the fingers
    and the wrist): (centroid, outward normal)."""
    mesh = link_mesh(panda, "panda_hand", panda.q0)
    hull = mesh.convex_hull
    axis = panda.frame_pose("panda_hand", panda.q0)[:3, 2]  # from the wrist to the fingers
    side = np.abs(hull.face_normals @ axis) < 0.2
    f = int(np.argmax(np.where(side, hull.area_faces, 0.0)))
    return mesh, hull, hull.triangles_center[f], hull.face_normals[f]


def frame_with_z(n):
    """A rotation whose z axis is n."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, n)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(n, x), n])


def test_a_box_on_the_hand_is_a_contact_of_the_hand(panda, hand):
    _, hull, _, _ = hand
    world = rt.World([Sphere([2.0, 0.0, 0.5], 0.1, name="far"), Box(hull.centroid, [0.03] * 3, name="grab")])
    checker = rt.ContactChecker(panda, world)
    report = checker.check(panda.q0)
    assert isinstance(report, rt.ContactReport)
    assert report.in_contact and report.link == "panda_hand" and report.obstacle == "grab"
    assert report.depth > 0.01 and report.clearance == pytest.approx(-report.depth)
    assert report.distance("panda_hand", "grab") == report.clearance
    assert np.isnan(report.distance("panda_link0", "far"))  # skipped by the broad phase
    assert report.pairs < len(checker.links) * len(world)


@pytest.mark.parametrize("kind", ["box", "sphere", "capsule", "cylinder"])
def test_a_clearance_agrees_with_a_brute_force_trimesh_reference(panda, hand, kind):
    mesh, _, centroid, n = hand
    gap, R = 0.03, frame_with_z(n)
    if kind == "box":  # tilted, so that a corner or an edge is nearest
        tilt = trimesh.transformations.rotation_matrix(0.5, [1.0, 1.0, 0.0])[:3, :3]
        obstacle = Box(centroid + (gap + 0.04) * n, [0.04, 0.06, 0.05], rotation=R @ tilt, name="it")
    elif kind == "sphere":
        obstacle = Sphere(centroid + (gap + 0.02) * n + 0.01 * R[:, 0], 0.02, name="it")
    elif kind == "capsule":
        c = centroid + (gap + 0.03) * n
        obstacle = Capsule(c - 0.03 * R[:, 0] + 0.01 * n, c + 0.03 * R[:, 0], 0.02, name="it")
    else:
        obstacle = Cylinder(
            centroid + (gap + 0.03) * n,
            0.02,
            0.08,
            rotation=frame_with_z((R[:, 0] + n) / np.sqrt(2.0)),
            name="it",
        )
    report = rt.ContactChecker(panda, rt.World([obstacle]), margin=0.1).check(panda.q0)
    # The reference: the obstacle's exact signed distance at a dense sampling of the hand's real surface (its
    # minimum over the samples approaches the true distance from above).
    points, _ = trimesh.sample.sample_surface_even(mesh, 40000, seed=1)
    reference = obstacle.signed_distance(np.vstack([points, mesh.vertices]))[0].min()
    assert reference > 0.01
    assert report.distance("panda_hand", "it") == pytest.approx(reference, abs=2e-3)
    assert not report.in_contact and report.clearance <= report.distance("panda_hand", "it")


def test_a_sphere_beside_a_flat_face_is_at_its_gap_and_inside_it_at_its_depth(panda, hand):
    mesh, _, centroid, n = hand
    ball = Sphere(centroid + 0.035 * n, 0.01, name="ball")  # 25 mm off the face
    checker = rt.ContactChecker(panda, rt.World([ball]), links=["panda_hand"])
    assert checker.check(panda.q0).clearance == pytest.approx(0.025, abs=1e-9)  # exact on the hull
    # and within the hull's excess (< 0.4 mm) of the real mesh, measured by trimesh
    _, to_mesh, _ = trimesh.proximity.closest_point(mesh, ball.center[None])
    assert checker.check(panda.q0).clearance == pytest.approx(to_mesh[0] - 0.01, abs=5e-4)
    ball.center = centroid - 0.004 * n  # the centre 4 mm under the face: 14 mm deep
    report = checker.check(panda.q0)
    assert report.in_contact and report.depth == pytest.approx(0.014, abs=1e-9)


def test_a_plane_under_the_base_has_the_right_sign(panda):
    lowest = min(
        link_mesh(panda, link, panda.q0).vertices[:, 2].min() for link in ("panda_link0", "panda_link1")
    )
    floor = Plane([0.0, 0.0, -0.05], [0.0, 0.0, 1.0], name="floor")
    checker = rt.ContactChecker(panda, rt.World([floor]))
    report = checker.check(panda.q0)
    assert not report.in_contact and report.link == "panda_link0"
    assert report.clearance == pytest.approx(lowest + 0.05, abs=1e-6)
    floor.point = [0.0, 0.0, 0.02]  # raised through the base
    report = checker.check(panda.q0)
    assert report.in_contact and report.link == "panda_link0" and report.obstacle == "floor"
    assert report.depth == pytest.approx(0.02 - lowest, abs=1e-6)
    floor.normal = [0.0, 0.0, -1.0]  # the solid above z = 0.02: the whole arm is in it
    assert checker.check(panda.q0).depth > 0.6


def test_poses_are_read_at_every_check_and_the_world_may_change(panda, hand):
    _, hull, centroid, n = hand
    world = rt.World([Box(hull.centroid, [0.03] * 3, rotation=frame_with_z(n), name="box")])
    checker = rt.ContactChecker(panda, world)
    assert checker.check(panda.q0).in_contact
    world["box"].position = centroid + 0.065 * n  # its near face 50 mm off the hand's face, parallel to it
    report = checker.check(panda.q0)
    assert not report.in_contact and report.distance("panda_hand", "box") == pytest.approx(0.05, abs=1e-4)
    world["box"].size = [0.03, 0.03, 0.1]  # a shape change rebuilds its geometry: now 15 mm off
    assert checker.check(panda.q0).distance("panda_hand", "box") == pytest.approx(0.015, abs=1e-4)
    world.add(Sphere(hull.centroid, 0.01, name="inside"))  # a new obstacle is seen...
    report = checker.check(panda.q0)
    assert report.in_contact and report.obstacle == "inside" and report.obstacles == ("box", "inside")
    world.remove("inside")  # ...and a removed one forgotten
    assert not checker.check(panda.q0).in_contact
    world.remove("box")
    empty = checker.check(panda.q0)
    assert empty.clearance == np.inf and not empty.in_contact and empty.link is None


def test_checkers_of_one_robot_share_its_hulls_not_their_poses(panda, hand):
    # The link hulls are computed once per robot mesh; each checker places its own copies at each check.
    _, hull, centroid, n = hand
    world = rt.World([Box(centroid + 0.065 * n, [0.03] * 3, rotation=frame_with_z(n), name="box")])
    a, b = rt.ContactChecker(panda, world), rt.ContactChecker(panda, world)
    q = np.array(panda.q0, dtype=float)
    moved = q + 0.4
    far = a.check(moved).clearance
    near = b.check(q).distance("panda_hand", "box")
    assert near == pytest.approx(0.05, abs=1e-4) and abs(far - near) > 0.01
    assert a.check(moved).clearance == pytest.approx(far, abs=1e-9)
    assert b.check(q).distance("panda_hand", "box") == pytest.approx(near, abs=1e-9)
    assert all(pa.obj is not pb.obj for pa, pb in zip(a._parts, b._parts))


def test_a_convex_mesh_obstacle_is_a_solid_polytope(panda, hand):
    _, hull, centroid, n = hand
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = frame_with_z(n), centroid + 0.065 * n  # a 3 cm cube 50 mm off the face
    world = rt.World([Mesh(trimesh.creation.box([0.03] * 3), pose=pose, name="cube")])
    checker = rt.ContactChecker(panda, world)
    assert checker.check(panda.q0).distance("panda_hand", "cube") == pytest.approx(0.05, abs=1e-4)
    pose[:3, 3] = hull.centroid  # wholly inside the hand: a contact, though no surfaces cross
    world["cube"].pose = pose
    report = checker.check(panda.q0)
    assert report.in_contact and report.link == "panda_hand" and report.depth > 0.015


class Cube(Obstacle):
    """A kind of the user's: a cube of side s, its distance a box's, its ``collision_mesh`` a box mesh."""

    kind = "cube"

    def __init__(self, center, side: float, rotation=None, **kwargs):
        super().__init__(center, rotation, **kwargs)
        self._side = float(side)

    @property
    def side(self) -> float:
        return self._side

    @side.setter
    def side(self, value) -> None:
        self._side = float(value)
        self.notify_changed(shape=True)

    @property
    def bounding_radius(self) -> float:
        return self._side * 3**0.5 / 2.0

    def parameters(self):
        return {"position": self.position, "rotation": self.rotation, "half": np.full(3, self._side / 2.0)}

    @classmethod
    def distance(cls, x, params):
        return Box.distance(x, params)

    def describe(self):
        return [f"side={self._side:g}"]

    def collision_mesh(self):
        return trimesh.creation.box([self._side] * 3)


def test_a_kind_of_the_users_is_checked_through_its_collision_mesh(panda, hand):
    _, hull, centroid, n = hand
    cube = Cube(centroid + 0.065 * n, 0.03, rotation=frame_with_z(n), name="cube")  # 50 mm off the face
    checker = rt.ContactChecker(panda, rt.World([cube]))
    assert checker.check(panda.q0).distance("panda_hand", "cube") == pytest.approx(0.05, abs=1e-4)
    cube.side = 0.05  # reshaped: its mesh is built again
    assert checker.check(panda.q0).distance("panda_hand", "cube") == pytest.approx(0.04, abs=1e-4)
    cube.position = hull.centroid
    report = checker.check(panda.q0)
    assert report.in_contact and report.link == "panda_hand" and report.obstacle == "cube"

    class Bare(Cube):  # no mesh: the check cannot see it, and says so
        def collision_mesh(self):
            return None

    with pytest.raises(NotSupportedError, match="Bare.*collision_mesh"):
        rt.ContactChecker(panda, rt.World([Bare([1.0, 0.0, 0.0], 0.1, name="bare")])).check(panda.q0)


def test_a_non_convex_mesh_is_not_its_hull(panda):
    """A ring (a watertight, non-convex mesh) around the arm's first links: its hull would hold them."""
    ring = trimesh.creation.annulus(r_min=0.2, r_max=0.25, height=0.04, sections=64)
    world = rt.World([Mesh(ring, pose=np.diag([1.0, 1.0, 1.0, 1.0]), name="ring")])
    checker = rt.ContactChecker(panda, world)
    points = np.vstack(
        [
            trimesh.sample.sample_surface_even(link_mesh(panda, link, panda.q0), 4000, seed=2)[0]
            for link in checker.links
        ]
    )

    def reference(centre):  # the ring's cross-section is a rectangle in (ρ, z): its exact signed distance
        rho, z = np.hypot(*(points[:, :2] - centre[:2]).T), points[:, 2] - centre[2]
        a = np.stack([np.abs(rho - 0.225) - 0.025, np.abs(z) - 0.02], axis=1)
        return (np.linalg.norm(np.maximum(a, 0.0), axis=1) + np.minimum(a.max(axis=1), 0.0)).min()

    for centre in ([0.0, 0.0, 0.25], [0.0, 0.0, 0.3], [0.2, 0.05, 0.25]):
        world["ring"].position = centre
        report, expected = checker.check(panda.q0), reference(np.array(centre))
        if expected > 0:
            assert not report.in_contact and report.clearance == pytest.approx(expected, abs=2e-3)
        else:
            assert report.in_contact and report.obstacle == "ring" and report.depth > 0


def test_bad_input_raises_the_librarys_errors(panda):
    world = rt.World([Sphere([1.0, 0.0, 0.0], 0.1)])
    with pytest.raises(RobotError, match="no collision meshes"):
        rt.ContactChecker(tiny_robot(), world)
    with pytest.raises(UnknownFrameError, match="panda_hnd"):
        rt.ContactChecker(panda, world, links=["panda_hnd"])
    with pytest.raises(ParameterError, match="World"):
        rt.ContactChecker(panda, [Sphere([1.0, 0.0, 0.0], 0.1)])
    with pytest.raises(rt.errors.ShapeError):
        rt.ContactChecker(panda, world).check(np.zeros(3))


def test_a_flat_collision_piece_is_thickened_not_refused(tmp_path):
    # A stray triangle (as on the Kinova's and the SO-101's links) has no convex hull for qhull.
    from rmptree._tiny import TINY_URDF
    from rmptree.contact_check import FLAT

    (tmp_path / "flat.obj").write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n")
    collision = '<collision><geometry><mesh filename="flat.obj"/></geometry></collision>'
    urdf = TINY_URDF.replace('<link name="tip"/>', f'<link name="tip">{collision}</link>')
    (tmp_path / "robot.urdf").write_text(urdf)
    robot = rt.Robot.from_urdf(tmp_path / "robot.urdf", q0=[0.2, -0.4, 0.1, 0.5], ee_frame="tip")
    T = robot.frame_pose("tip", robot.q0)
    inside = T[:3, :3] @ [0.03, 0.03, 0.0] + T[:3, 3]  # on the triangle
    normal = T[:3, 2]
    for gap in (0.05, 0.0):
        centre = inside + (0.02 + 0.5 * FLAT + gap) * normal
        checker = rt.ContactChecker(robot, rt.World([Sphere(centre, 0.02)]))
        assert checker.geometry["tip"] == "1 convex hull (1 of a flat piece, 0.1 mm thick)"
        report = checker.check(robot.q0)
        assert report.link == "tip" and report.clearance == pytest.approx(gap, abs=1e-6)
    report = rt.ContactChecker(robot, rt.World([Sphere(inside, 0.02)])).check(robot.q0)
    assert report.in_contact and report.depth == pytest.approx(0.02 + 0.5 * FLAT, abs=1e-6)


# -- in rollouts ---------------------------------------------------------------------------------------------


def sweep(panda, hand, speed=1.0, start=0.5):
    """A ball (r = 3 cm) flying along −y through the hand at ``speed`` m/s, from ``start`` m beside it; a reach
    tree holding the arm where it is; the first contact time of the still arm by trimesh (bisection)."""
    _, hull, _, _ = hand
    through = hull.vertices.mean(axis=0)  # a point inside the hand

    def path(t):
        return through + np.array([0.0, start - speed * t, 0.0]), np.array([0.0, -speed, 0.0])

    ball = Sphere(path(0.0)[0], 0.03, name="ball", trajectory=path)
    world = rt.World([ball])
    tree = rt.presets.reach(panda, panda.frame_pose(panda.ee_frame, panda.q0)[:3, 3])
    robot_mesh = trimesh.util.concatenate(
        [link_mesh(panda, link, panda.q0) for link in link_meshes(panda, collision=True)]
    )
    lo, hi = 0.0, start / speed  # touching by the time its centre is inside the hand
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        _, d, _ = trimesh.proximity.closest_point(robot_mesh, path(mid)[0][None])
        lo, hi = (mid, hi) if d[0] > 0.03 else (lo, mid)
    return tree, world, hi


def test_a_ball_sweeping_through_the_arm_is_a_first_contact_in_its_time_window(panda, hand):
    tree, world, t_touch = sweep(panda, hand)
    checker = rt.ContactChecker(panda, world)
    traj = rt.rollout(tree, panda.q0, dt=DT, steps=70, contact=checker)
    assert traj.stopped == "steps" and len(traj) == 71 and not traj.start_in_collision
    assert 0.2 < t_touch < 0.5
    contact = traj.first_contact
    assert isinstance(contact, rt.Contact) and contact.obstacle == "ball"
    assert contact.link in ("panda_hand", "panda_leftfinger", "panda_rightfinger", "panda_link7")
    # the first recorded row at or after the touch (the arm holds still to well under a millimetre)
    assert t_touch - 1e-3 <= contact.time <= t_touch + DT + 1e-3
    k = int(round(contact.time / DT))
    assert traj.contact_clearance.shape == (71,)
    assert (traj.contact_clearance[:k] > 0).all() and traj.contact_clearance[k] <= 0
    assert traj.min_clearance == traj.contact_clearance.min() < -0.02  # it went through
    assert np.allclose(world["ball"].position, world["ball"].trajectory(traj.t[-1])[0])  # the world moved


def test_stop_on_contact_ends_the_run_at_the_first_contact(panda, hand):
    tree, world, t_touch = sweep(panda, hand)
    traj = rt.rollout(
        tree, panda.q0, dt=DT, steps=70, contact=rt.ContactChecker(panda, world), stop_on_contact=True
    )
    assert traj.stopped == "contact" and traj.t[-1] == traj.first_contact.time
    assert t_touch - 1e-3 <= traj.t[-1] <= t_touch + DT + 1e-3
    assert traj.contact_clearance[-1] <= 0 < traj.contact_clearance[:-1].min()
    assert traj.first_contact.depth == pytest.approx(-traj.contact_clearance[-1])


def test_a_start_in_collision_is_reported_not_raised(panda, hand):
    _, hull, _, _ = hand
    world = rt.World([Box(hull.centroid, [0.03] * 3, name="stuck")])
    checker = rt.ContactChecker(panda, world)
    tree = rt.presets.reach(panda, panda.frame_pose(panda.ee_frame, panda.q0)[:3, 3])
    traj = rt.rollout(tree, panda.q0, dt=DT, steps=5, contact=checker)
    assert traj.start_in_collision and traj.stopped == "steps" and len(traj) == 6
    assert traj.first_contact.time == 0.0 and traj.first_contact.link == "panda_hand"
    assert traj.first_contact.obstacle == "stuck" and traj.first_contact.depth > 0.01
    stopped = rt.rollout(tree, panda.q0, dt=DT, steps=5, contact=checker, stop_on_contact=True)
    assert stopped.stopped == "contact" and len(stopped) == 1 and stopped.start_in_collision


def test_contact_true_builds_the_check_from_the_trees_robot_and_world(panda, hand):
    target = panda.frame_pose(panda.ee_frame, panda.q0)[:3, 3]
    with pytest.raises(ParameterError, match="world"):
        rt.rollout(rt.presets.reach(panda, target), panda.q0, steps=2, contact=True)
    with pytest.raises(ParameterError, match="stop_on_contact"):
        rt.rollout(rt.presets.reach(panda, target), panda.q0, steps=2, stop_on_contact=True)
    world = rt.World([Box([0.6, 0.0, 0.1], [0.1, 0.1, 0.1], name="block")])
    tree = rt.presets.reach(panda, target, world=world)
    assert tree.world is world
    traj = rt.rollout(tree, panda.q0, dt=DT, steps=3, contact=True)
    assert traj.first_contact is None and traj.start_in_collision is False
    assert traj.min_clearance > 0.2 and traj.contact_clearance.shape == (4,)
