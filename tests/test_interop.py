"""Isaac Sim / Lula files in and out (rmptree.interop.isaac), and runs as plain arrays (rmptree.interop.export).

The tests write both files in Isaac's format: the robot description from the catalogue's Panda
(``robot_description_from``), the RMPflow parameters with the Franka values of Isaac Sim's public YAML.
"""

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rmptree as rt
from rmptree import interop, presets
from rmptree.errors import ConfigError, RmpTreeError, RobotError, UnknownFrameError
from rmptree.interop import IsaacConfigWarning, RmpflowConfig, RobotDescription
from rmptree.leaves import lula
from rmptree.world import Box, Sphere

# Isaac Sim's Franka RMPflow parameters (peers.md), in its file's layout and spelling (1e-3 without a dot is a
# string to PyYAML and a number to Isaac: the import must read it as Isaac does).
FRANKA_RMPFLOW = """\
joint_limit_buffers: [.01, .03, .01, .01, .01, .01, .01]
rmp_params:
    cspace_target_rmp:
        metric_scalar: 50.
        position_gain: 100.
        damping_gain: 50.
        robust_position_term_thresh: .5
        inertia: 1.
    cspace_trajectory_rmp:
        p_gain: 100.
        d_gain: 10.
        ff_gain: .25
        weight: 50.
    cspace_affine_rmp:
        final_handover_time_std_dev: .25
        weight: 2000.
    joint_limit_rmp:
        metric_scalar: 1000.
        metric_length_scale: .01
        metric_exploder_eps: 1e-3
        metric_velocity_gate_length_scale: .01
        accel_damper_gain: 200.
        accel_potential_gain: 1.
        accel_potential_exploder_length_scale: .1
        accel_potential_exploder_eps: 1e-2
    joint_velocity_cap_rmp:
        max_velocity: 4.
        velocity_damping_region: 1.5
        damping_gain: 1000.0
        metric_weight: 100.
    target_rmp:
        accel_p_gain: 30.
        accel_d_gain: 85.
        accel_norm_eps: .075
        metric_alpha_length_scale: .05
        min_metric_alpha: .01
        max_metric_scalar: 10000
        min_metric_scalar: 2500
        proximity_metric_boost_scalar: 20.
        proximity_metric_boost_length_scale: .02
        xi_estimator_gate_std_dev: 20000.
        accept_user_weights: false
    axis_target_rmp:
        accel_p_gain: 210.
        accel_d_gain: 60.
        metric_scalar: 10
        proximity_metric_boost_scalar: 3000.
        proximity_metric_boost_length_scale: .08
        xi_estimator_gate_std_dev: 20000.
        accept_user_weights: false
    collision_rmp:
        damping_gain: 50.
        damping_std_dev: .04
        damping_robustness_eps: 1e-2
        damping_velocity_gate_length_scale: .01
        repulsion_gain: 800.
        repulsion_std_dev: .01
        metric_modulation_radius: .5
        metric_scalar: 10000.
        metric_exploder_std_dev: .02
        metric_exploder_eps: .001
    damping_rmp:
        accel_d_gain: 30.
        metric_scalar: 50.
        inertia: 100.
canonical_resolve:
    max_acceleration_norm: 50.
    projection_tolerance: .01
    verbose: false
body_cylinders:
    - name: base
      pt1: [0,0,.333]
      pt2: [0,0,0.]
      radius: .05
body_collision_controllers:
    - name: panda_hand
      radius: .05
"""


@pytest.fixture(scope="module")
def panda():
    return rt.robots.load("panda")


@pytest.fixture(scope="module")
def description_text(panda):
    return interop.robot_description_from(panda)


@pytest.fixture()
def files(tmp_path, description_text):
    desc, cfg = tmp_path / "franka_descriptor.yaml", tmp_path / "franka_rmpflow_common.yaml"
    desc.write_text(description_text)
    cfg.write_text(FRANKA_RMPFLOW)
    return desc, cfg


def _reordered(text: str, panda) -> str:
    """The description with its c-space (and default_q) in reverse order."""
    names = panda.joint_names
    head = "cspace:\n" + "".join(f"  - {j}\n" for j in names)
    assert head in text
    text = text.replace(head, "cspace:\n" + "".join(f"  - {j}\n" for j in reversed(names)))
    q0 = "default_q: [" + ", ".join(repr(float(v)) for v in panda.q0) + "]"
    assert q0 in text
    return text.replace(q0, "default_q: [" + ", ".join(repr(float(v)) for v in panda.q0[::-1]) + "]")


# --- the robot description ------------------------------------------------------------------------------


def test_spheres_and_description_round_trip_exactly(panda, files):
    desc = interop.load_robot_description(files[0], panda)  # a Path; str paths and texts load the same
    assert isinstance(desc, RobotDescription)
    assert desc.cspace == tuple(panda.joint_names) and not desc.reordered
    np.testing.assert_array_equal(desc.default_q, panda.q0)
    assert desc.root_link == "panda_link0"
    assert desc.fixed_joints == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    s, ref = desc.spheres, panda.spheres
    assert s.links == ref.links and s.robot == "panda"
    np.testing.assert_array_equal(s.centers, ref.centers)  # bit for bit
    np.testing.assert_array_equal(s.radii, ref.radii)
    assert str(files[0]) == desc.source == s.source
    again = interop.load_robot_description(str(files[0]))
    assert again.robot is None and again.robot_order is None
    np.testing.assert_array_equal(again.spheres.centers, ref.centers)
    # Written again from a robot carrying the loaded spheres: the same text.
    other = rt.robots.load("panda", spheres=False)
    other.set_spheres(desc.spheres)
    assert interop.robot_description_from(other) == files[0].read_text()


def test_isaac_layouts_of_collision_spheres_read(panda):
    # Isaac's files quote the sphere keys, put links without spheres as null, and may repeat a link.
    text = """
cspace: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
default_q: [0.0, -1.3, 0.0, -2.87, 0.0, 2.0, 0.75]
acceleration_limits: [15, 7.5, 10, 12.5, 15, 20, 20]
jerk_limits: [7500, 3750, 5000, 6250, 7500, 10000, 10000]
collision_spheres:
  - panda_link0:
    - "center": [0.0, 0.0, 0.05]
      "radius": 0.08
  - panda_link8: null
  - panda_link0:
    - "center": [0.0, 0.0, 1e-1]
      "radius": "0.06"
"""
    desc = interop.load_robot_description(text, panda)
    assert desc.spheres.links == ("panda_link0", "panda_link0")
    np.testing.assert_array_equal(desc.spheres.centers, [[0, 0, 0.05], [0, 0, 0.1]])
    np.testing.assert_array_equal(desc.spheres.radii, [0.08, 0.06])
    np.testing.assert_array_equal(desc.acceleration_limits, [15, 7.5, 10, 12.5, 15, 20, 20])
    assert desc.jerk_limits[0] == 7500.0
    # The mapping form {link: [spheres]} is read too.
    mapping = interop.load_robot_description(
        {
            "cspace": panda.joint_names,
            "collision_spheres": {"panda_hand": [{"center": [0, 0, 0], "radius": 0.1}]},
        }
    )
    assert mapping.spheres.links == ("panda_hand",) and mapping.default_q is None


def test_written_description_names_the_package_version(panda):
    # rmptree/_version.py is the version's one home; the package's __init__ shows the same
    first = interop.robot_description_from(panda).splitlines()[0]
    assert first.endswith(f"written by rmptree {rt.__version__}.")


def test_reordered_cspace_gives_the_permutation(panda, description_text):
    desc = interop.load_robot_description(_reordered(description_text, panda), panda)
    assert desc.cspace == tuple(reversed(panda.joint_names)) and desc.reordered
    np.testing.assert_array_equal(desc.robot_order, np.arange(7)[::-1])
    np.testing.assert_array_equal(desc.to_robot(desc.default_q), panda.q0)
    np.testing.assert_array_equal(desc.from_robot(panda.q0), desc.default_q)


def test_unknown_sphere_link_raises_naming_it(panda, description_text):
    text = description_text.replace("  - panda_link3:\n", "  - panda_link33:\n")
    assert text != description_text
    interop.load_robot_description(text)  # without a robot: read, not checked
    with pytest.raises(UnknownFrameError, match=r"panda_link33.*closest: panda_link3") as info:
        interop.load_robot_description(text, panda)
    assert isinstance(info.value, RobotError)


def test_cspace_that_does_not_match_the_robot_raises(panda, description_text):
    text = description_text.replace("  - panda_joint4\n", "  - panda_joint44\n")
    with pytest.raises(UnknownFrameError, match=r"cspace joint 'panda_joint44'.*closest: panda_joint4"):
        interop.load_robot_description(text, panda)
    text = description_text.replace("  - panda_joint7\n", "")
    text = text.replace(", 0.75]", "]", 1)
    with pytest.raises(RobotError, match=r"moves joint\(s\) the cspace does not list: panda_joint7"):
        interop.load_robot_description(text, panda)
    text = description_text.replace("panda_finger_joint1", "panda_joint2")
    with pytest.raises(ConfigError, match=r"panda_joint2 is both in 'cspace' and fixed"):
        interop.load_robot_description(text)


def test_robot_from_isaac_matches_the_catalogue(panda, files):
    robot = interop.robot_from_isaac(panda.urdf_path, files[0], ee_frame="panda_hand_tcp", name="panda")
    assert robot.joint_names == panda.joint_names and robot.dof == 7
    np.testing.assert_array_equal(robot.q0, panda.q0)
    np.testing.assert_array_equal(robot.spheres.centers, panda.spheres.centers)
    q = panda.q0 + 0.1
    np.testing.assert_allclose(
        robot.frame_pose("panda_leftfinger", q), panda.frame_pose("panda_leftfinger", q)
    )
    # The fixed rules are the values the fingers are locked at: open them and the finger moves.
    opened = files[0].read_text().replace("rule: fixed, value: 0.0}", "rule: fixed, value: 0.04}")
    wide = interop.robot_from_isaac(panda.urdf_path, opened, ee_frame="panda_hand_tcp")
    gap = wide.frame_pose("panda_leftfinger", q)[:3, 3] - panda.frame_pose("panda_leftfinger", q)[:3, 3]
    assert abs(np.linalg.norm(gap) - 0.04) < 1e-9


# --- the RMPflow parameters -----------------------------------------------------------------------------


def test_franka_rmpflow_config_is_lula_defaults(files):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # every key of Isaac's Franka file is known: no warning
        cfg = interop.load_rmpflow_config(files[1])
    assert isinstance(cfg, RmpflowConfig) and cfg.source == str(files[1])
    assert cfg.params == presets.LULA_DEFAULTS  # every leaf's tuning, key for key
    np.testing.assert_array_equal(cfg.joint_limit_buffer, lula.FRANKA_JOINT_LIMIT_BUFFERS)
    assert cfg.max_acceleration == presets.LULA_MAX_ACCELERATION
    assert cfg.defaulted == ()
    ignored = dict(cfg.ignored)
    for key in (
        "rmp_params.collision_rmp.damping_robustness_eps",
        "rmp_params.target_rmp.xi_estimator_gate_std_dev",
        "rmp_params.axis_target_rmp.accept_user_weights",
        "rmp_params.cspace_trajectory_rmp",
        "canonical_resolve.projection_tolerance",
        "body_cylinders",
        "body_collision_controllers",
    ):
        assert key in ignored and not ignored[key].startswith("unknown"), key
    assert "ξ" in ignored["rmp_params.target_rmp.xi_estimator_gate_std_dev"]
    assert cfg.body_cylinders[0]["name"] == "base" and cfg.body_collision_controllers[0]["radius"] == 0.05


def test_unknown_keys_are_ignored_with_a_warning():
    text = FRANKA_RMPFLOW.replace("        inertia: 100.\n", "        inertia: 100.\n        wobble: 3\n")
    text += "robot_name: franka\n"
    with pytest.warns(IsaacConfigWarning, match=r"rmp_params.damping_rmp.wobble, robot_name"):
        cfg = interop.load_rmpflow_config(text)
    ignored = dict(cfg.ignored)
    assert ignored["rmp_params.damping_rmp.wobble"].startswith("unknown")
    assert cfg.params == presets.LULA_DEFAULTS
    # A partial file: what it leaves out is listed, and reach uses rmptree's Franka values there.
    partial = interop.load_rmpflow_config("rmp_params:\n  target_rmp:\n    accel_p_gain: 40\n")
    assert partial.params == {"target": {"kp": 40.0}} and partial.joint_limit_buffer is None
    assert "rmp_params.target_rmp.accel_d_gain" in partial.defaulted
    assert "rmp_params.damping_rmp.inertia" in partial.defaulted


# --- the tree -------------------------------------------------------------------------------------------


def _assert_same_resolve(a, b, q, qd):
    ra, rb = a.resolve(q, qd), b.resolve(q, qd)
    for name in ("qdd", "force", "metric"):
        x, y = getattr(ra, name), getattr(rb, name)
        np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(y).max()), err_msg=name)


def test_reach_from_isaac_is_the_lula_preset(panda, files):
    tree = interop.reach_from_isaac(panda, files[0], files[1])
    ref = presets.reach(panda, family="lula")
    assert str(tree) == str(ref) and tree.max_acceleration == ref.max_acceleration
    _assert_same_resolve(tree, ref, panda.q0, np.zeros(7))
    rng = np.random.default_rng(3)
    for _ in range(5):  # within the limits, fast enough for the velocity cap to brake
        q = rng.uniform(panda.lower + 0.02, panda.upper - 0.02)
        _assert_same_resolve(tree, ref, q, rng.uniform(-2.0, 2.0, 7))
    # A goal with an orientation, obstacles, and a file whose c-space is in another order: still the same.
    world = rt.World([Box([0.45, 0.0, 0.09], [0.1, 0.3, 0.18]), Sphere([0.4, -0.3, 0.35], 0.08)])
    goal = np.eye(4)
    goal[:3, :3] = np.diag([1.0, -1.0, -1.0])
    goal[:3, 3] = [0.5, 0.1, 0.3]
    reordered = _reordered(files[0].read_text(), panda)
    order = "joint_limit_buffers: [.01, .01, .01, .01, .01, .03, .01]"  # reversed with the c-space
    cfg = FRANKA_RMPFLOW.replace("joint_limit_buffers: [.01, .03, .01, .01, .01, .01, .01]", order)
    tree = interop.reach_from_isaac(panda, reordered, cfg, target=goal, world=world)
    ref = presets.reach(panda, goal, family="lula", world=world)
    assert str(tree) == str(ref)
    for q in (panda.q0, panda.q0 + 0.2):
        _assert_same_resolve(tree, ref, q, np.full(7, 0.3))


def test_reach_from_isaac_uses_the_files_tuning(panda, description_text):
    cfg = interop.load_rmpflow_config(FRANKA_RMPFLOW)
    cfg.params["target"]["kp"] = 60.0  # a user's change to the loaded values
    text = description_text.replace("default_q: [0.0, -1.3,", "default_q: [0.1, -1.3,")
    text = text.replace("radius: 0.0943", "radius: 0.1")
    fresh = rt.robots.load("panda")
    tree = interop.reach_from_isaac(fresh, text, cfg, target=[0.5, 0.2, 0.4])
    assert tree.leaves_by_name["target"].kp == 60.0
    assert tree.leaves_by_name["posture"].target[0] == 0.1
    assert fresh.spheres.radii[0] == 0.1  # the description's spheres replace the robot's
    slow = interop.load_rmpflow_config(
        "rmp_params:\n  joint_velocity_cap_rmp: {max_velocity: 1.0, velocity_damping_region: 0.3}\n"
        "canonical_resolve: {max_acceleration_norm: 20}\n"
    )
    tree = interop.reach_from_isaac(panda, description_text, slow)
    assert tree.leaves_by_name["velocity_cap"].max_velocity == 1.0 and tree.max_acceleration == 20.0
    # Lula's 4 rad/s exceeds the Panda's URDF limits: lowered there, as presets.reach does; or kept.
    kept = interop.reach_from_isaac(panda, description_text, FRANKA_RMPFLOW, cap_velocity=False)
    assert kept.leaves_by_name["velocity_cap"].max_velocity == 4.0
    with pytest.raises(rt.errors.ParameterError, match="come.*from the Isaac files"):
        interop.reach_from_isaac(panda, description_text, FRANKA_RMPFLOW, posture=panda.q0)
    short = FRANKA_RMPFLOW.replace("[.01, .03, .01, .01, .01, .01, .01]", "[.01, .03]")
    with pytest.raises(ConfigError, match=r"joint_limit_buffers' has 2 values.*7 joints"):
        interop.reach_from_isaac(panda, description_text, short)


# --- malformed files ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, match",
    [
        (
            "rmp_params:\n  target_rmp:\n    accel_p_gain: 30\n   accel_d_gain: 85\n",
            r"not valid YAML at line 4",
        ),
        ("rmp_params:\n  - target_rmp\n", r"'rmp_params' must be a mapping of keys, got a list"),
        ("rmp_params:\n  target_rmp: [30, 85]\n", r"'rmp_params.target_rmp' must be a mapping"),
        (
            "rmp_params:\n  target_rmp:\n    accel_p_gain: fast\n",
            r"'rmp_params.target_rmp.accel_p_gain' must be a n",
        ),
        ("rmp_params:\n  target_rmp:\n    accel_p_gain: -1\n", r"'rmp_params.target_rmp.accel_p_gain'.*>= 0"),
        (
            "rmp_params:\n  damping_rmp:\n    inertia: .inf\n",
            r"'rmp_params.damping_rmp.inertia' must be finite",
        ),
        ("joint_limit_buffers: {a: 1}\n", r"'joint_limit_buffers' must be a number"),
        ("joint_limit_buffers: [.01, x]\n", r"'joint_limit_buffers\[1\]' must be a number"),
        ("canonical_resolve: 50\n", r"'canonical_resolve' must be a mapping"),
        (
            "rmp_params:\n  joint_velocity_cap_rmp: {max_velocity: 1.0, velocity_damping_region: 2.0}\n",
            r"joint_velocity_cap_rmp.*region.*must not exceed max_velocity",
        ),
        ("- just\n- a list\n", r"expected a mapping of keys at the top"),
        ("", r"is empty"),
    ],
)
def test_malformed_rmpflow_config_raises_config_error(text, match):
    with pytest.raises(ConfigError, match=match):
        interop.load_rmpflow_config(text)


@pytest.mark.parametrize(
    "edit, match",
    [
        (("    - center: [", "   - center: ["), r"not valid YAML at line \d+"),  # bad indentation
        (
            ("radius: 0.0943", "radius: large"),
            r"'collision_spheres\[0\].panda_link0\[0\].radius' must be a number",
        ),
        (("radius: 0.0943", "radius: -0.01"), r"radius' must be > 0"),
        (("center: [-0.0121, -0.0009, 0.07]", "center: [1, 2]"), r"center' must be \[x, y, z\]"),
        (
            ("  - panda_link0:\n", "  - [panda_link0]\n  - panda_link00:\n"),
            r"'collision_spheres\[0\]' must be one",
        ),
        (("collision_spheres:\n", "collision_spheres: 3\nxx:\n"), r"'collision_spheres' must be a list"),
        (("default_q: [0.0, -1.3,", "default_q: [-1.3,"), r"'default_q' must have 7 values"),
        (("cspace:\n  - panda_joint1\n", "cspace:\n  - [panda_joint1]\n"), r"'cspace\[0\]' must be a name"),
    ],
)
def test_malformed_robot_description_raises_config_error(tmp_path, description_text, edit, match):
    old, new = edit
    assert old in description_text
    path = tmp_path / "bad_descriptor.yaml"
    path.write_text(description_text.replace(old, new, 1))
    with pytest.raises(ConfigError, match=match) as info:
        interop.load_robot_description(path)
    assert str(path) in str(info.value)  # the message names the file
    assert isinstance(info.value, RmpTreeError) and isinstance(info.value, ValueError)


def test_unreadable_inputs_raise_config_error(tmp_path):
    with pytest.raises(ConfigError, match=r"missing key 'cspace'"):
        interop.load_robot_description("default_q: [0.0]\n")
    with pytest.raises(ConfigError, match=r"cannot read"):
        interop.load_robot_description(tmp_path / "missing.yaml")
    with pytest.raises(ConfigError, match=r"expected a file path, YAML text or a dict"):
        interop.load_rmpflow_config(42)
    with pytest.raises(ConfigError, match=r"lists panda_joint1 more than once"):
        interop.load_robot_description("cspace: [panda_joint1, panda_joint1]\n")


# Any value under any key the loaders read: it loads, or raises the library's own error (never a bare
# KeyError/TypeError from a value of the wrong shape).
_scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-5, 5), st.floats(allow_nan=True), st.text(max_size=6)
)
_values = st.recursive(
    _scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(st.sampled_from(["center", "radius", "name", "x"]), inner),
    ),
    max_leaves=10,
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    key=st.sampled_from(
        ["cspace", "default_q", "collision_spheres", "cspace_to_urdf_rules", "root_link", "jerk_limits"]
    ),
    value=_values,
)
def test_fuzzed_robot_description_loads_or_raises_config_error(panda, key, value):
    doc = {"cspace": list(panda.joint_names), key: value}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IsaacConfigWarning)
        try:
            interop.load_robot_description(doc, panda)
        except (ConfigError, RobotError):
            pass


@settings(max_examples=150, deadline=None)
@given(
    section=st.sampled_from([*interop.isaac.RMP_SECTIONS, "canonical_resolve", "joint_limit_buffers", "x"]),
    key=st.sampled_from(["metric_scalar", "max_velocity", "accel_p_gain", "max_acceleration_norm", "y"]),
    value=_values,
)
def test_fuzzed_rmpflow_config_loads_or_raises_config_error(section, key, value):
    if section in ("canonical_resolve", "joint_limit_buffers", "x"):
        doc = {section: {key: value} if section == "canonical_resolve" else value}
    else:
        doc = {"rmp_params": {section: {key: value}}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IsaacConfigWarning)
        try:
            interop.load_rmpflow_config(doc)
        except ConfigError:
            pass


# --- export ---------------------------------------------------------------------------------------------


def test_trajectory_export_keys_shapes_and_columns(panda):
    tree = presets.reach(panda, [0.5, 0.2, 0.4])
    log = interop.StepLog(panda)
    traj = rt.rollout(tree, panda.q0, dt=0.02, steps=10, on_step=log, clearance=lambda q: 0.1)
    arrays = interop.trajectory_arrays(traj)
    assert set(arrays) == {"t", "q", "qd", "qdd", "clearance", "position_limited", "velocity_limited"}
    T = len(traj)
    assert arrays["t"].shape == (T,) and arrays["clearance"].shape == (T,)
    for name in ("q", "qd", "qdd", "position_limited", "velocity_limited"):
        assert arrays[name].shape == (T, 7), name
    assert arrays["position_limited"].dtype == bool
    arrays["q"][0, 0] = 99.0
    assert traj.q[0, 0] != 99.0  # copies
    bare = interop.trajectory_arrays(rt.rollout(tree, panda.q0, dt=0.02, steps=3, limits=None))
    assert set(bare) == {"t", "q", "qd", "qdd"}  # no NaN clearance, no limit flags

    cols = interop.trajectory_columns(traj, panda)
    assert {len(v) for v in cols.values()} == {T} and all(v.ndim == 1 for v in cols.values())
    assert "q[panda_joint1]" in cols and "velocity_limited[panda_joint7]" in cols
    np.testing.assert_array_equal(cols["qd[panda_joint3]"], traj.qd[:, 2])
    assert "q[0]" in interop.trajectory_columns(traj)

    steps = log.columns()
    assert len(log) == T and {len(v) for v in steps.values()} == {T}
    np.testing.assert_array_equal(steps["t"], traj.t)
    np.testing.assert_allclose(steps["qdd[panda_joint2]"], traj.qdd[:, 1])
    assert steps["singular"].dtype == bool


def test_resolved_export_per_leaf(panda):
    world = rt.World([Sphere([0.45, 0.0, 0.3], 0.05)])
    tree = presets.reach(panda, [0.5, 0.2, 0.4], family="lula", world=world)
    res = tree.resolve(panda.q0, np.full(7, 0.1))
    arrays = interop.resolved_arrays(res)
    assert arrays["q"].shape == (7,) and arrays["metric"].shape == (7, 7) and arrays["qdd"].shape == (7,)
    terms = res.leaf_terms()
    assert {t.path for t in terms} == {k.rsplit(".", 1)[0] for k in arrays if k.endswith(".force")}
    total = np.zeros(7)
    for term in terms:
        p = term.path
        m = term.x.shape[0]
        assert arrays[f"{p}.force"].shape == (m,) and arrays[f"{p}.metric_diag"].shape == (m,)
        assert arrays[f"{p}.metric_trace"].shape == () and arrays[f"{p}.root_force"].shape == (7,)
        np.testing.assert_allclose(arrays[f"{p}.metric_trace"], np.trace(term.metric))
        total += arrays[f"{p}.root_force"]
    np.testing.assert_allclose(total, arrays["force"], rtol=1e-9, atol=1e-9)  # the shares sum to the root's
    assert not any(k.endswith("root_force") for k in interop.resolved_arrays(res, root=False))

    other = tree.resolve(panda.q0 + 0.05, np.zeros(7))
    cols = interop.resolved_columns([res, other], panda)
    assert {len(v) for v in cols.values()} == {2} and all(v.ndim == 1 for v in cols.values())
    assert cols["qdd[panda_joint1]"][0] == res.qdd[0] and cols["qdd[panda_joint1]"][1] == other.qdd[0]
    assert any(k.endswith(".force_norm") for k in cols) and any(k.endswith(".weight") for k in cols)
    assert {len(v) for v in interop.resolved_columns(res).values()} == {1}


# --- the simulator loops of export's docstring (run where the simulator is installed) --------------------


def _docstring_loop(simulator: str) -> str:
    """The code block the export module's docstring gives for ``simulator`` (its text after "::")."""
    doc = interop.export.__doc__
    block = doc[doc.index(f"\n{simulator} (``pip install") :].split("::\n\n", 1)[1]
    lines = []
    for line in block.split("\n"):
        if line and not line.startswith("    "):
            break
        lines.append(line[4:])
    return "\n".join(lines)


def test_mujoco_loop_of_the_docs_follows_the_rollout():
    pytest.importorskip("mujoco")
    robot = rt.robots.load("planar3")  # primitives only: MuJoCo reads its URDF as it is
    tree = presets.reach(robot, [0.6, 0.5, 0.0])
    scope = {"robot": robot, "tree": tree}
    exec(compile(_docstring_loop("MuJoCo"), "export docstring", "exec"), scope)
    h = scope["model"].opt.timestep
    reached = tree.errors(scope["data"].qpos[scope["qpos"]])[0]
    ref = tree.errors(rt.rollout(tree, robot.q0, dt=h, steps=int(3 / h)).q[-1])[0]
    assert reached < 1e-3 and abs(reached - ref) < 1e-6  # the planar arm feels no gravity: as rolled out


def test_pybullet_loop_of_the_docs_reaches_the_goal(panda):
    pytest.importorskip("pybullet")
    tree = presets.reach(panda, [0.5, 0.2, 0.4])
    scope = {"robot": panda, "tree": tree}
    exec(compile(_docstring_loop("pybullet"), "export docstring", "exec"), scope)
    p, body = scope["p"], scope["body"]
    q = np.array([p.getJointState(body, scope["index"][j])[0] for j in panda.joint_names])
    p.disconnect()
    assert tree.errors(q)[0] < 2e-3


def test_self_collision_without_a_world_takes_the_collision_tuning(panda, description_text):
    cfg = FRANKA_RMPFLOW.replace("repulsion_gain: 800.", "repulsion_gain: 900.")
    tree = interop.reach_from_isaac(panda, description_text, cfg, self_collision=True)
    leaf = tree.leaves_by_name["self_collision"]
    assert leaf.repulsion_gain == 900.0 and leaf.modulation_radius == presets.SELF_INFLUENCE
    per_joint = FRANKA_RMPFLOW.replace("max_velocity: 4.", "max_velocity: [2, 2, 2]")
    with pytest.raises(ConfigError, match=r"joint_velocity_cap_rmp.max_velocity: expected 7 values"):
        interop.reach_from_isaac(panda, description_text, per_joint)
