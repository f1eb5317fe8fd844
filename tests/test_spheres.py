"""Collision spheres: the fitter on simple shapes (coverage on independent samples, the bulge bound), the
sphere file (round trip, bad files), the ``rmptree spheres`` command, and the committed sets of the catalogue
checked against the URDF meshes themselves."""

from __future__ import annotations

import json
import math
import sysconfig
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rmptree import cli
from rmptree.errors import RobotError, SphereFileError
from rmptree.spheres import SphereSet, _trimesh_quiet, evaluate_spheres, fit_link, link_collision_meshes

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
SHARE = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share"
FAST = {"samples": 1200, "candidates": 1200}  # enough for small shapes, and ~0.3 s a fit


def fresh_coverage(mesh, centers, radii, n=5000, seed=12345) -> float:
    """Fraction of n new surface samples inside some sphere (computed here, not by the module)."""
    P = trimesh.sample.sample_surface(mesh, n, seed=seed)[0]
    if len(radii) == 0:
        return 0.0
    return float((((P[:, None, :] - centers[None]) ** 2).sum(axis=2) <= radii[None] ** 2).any(axis=1).mean())


# --- the fitter on simple shapes ------------------------------------------------------------------------


def test_box_is_covered_with_bounded_bulge():
    box = trimesh.creation.box(extents=[0.12, 0.06, 0.04])
    centers, radii, report = fit_link(box, coverage=0.985, max_bulge=0.02, **FAST)
    assert report.coverage >= 0.985  # on the module's own independent samples
    assert fresh_coverage(box, centers, radii) >= 0.975
    assert report.spheres == len(radii) <= 16
    assert (np.abs(centers) <= [0.06, 0.03, 0.02]).all(), "centres lie inside the box"
    # A sphere of radius d(c) + δ sticks out of the solid by at most δ.
    assert report.bulge_max <= report.delta + 1e-6
    assert report.delta <= 0.02 or report.notes


def test_capsule_like_cylinder():
    rod = trimesh.creation.cylinder(radius=0.03, height=0.3, sections=64)
    centers, radii, report = fit_link(rod, coverage=0.99, max_bulge=0.015, **FAST)
    assert fresh_coverage(rod, centers, radii) >= 0.98
    assert report.bulge_max <= 0.015 + 1e-6
    assert 0 < report.bulge_mean <= report.bulge_max
    # On a rod the spheres line up along its axis, none much bigger than the rod's radius plus the bulge.
    assert np.linalg.norm(centers[:, :2], axis=1).max() < 0.03
    assert radii.max() <= 0.03 + 0.015 + 1e-6
    assert 3 <= len(radii) <= 12


def test_fewer_spheres_when_more_bulge_is_allowed():
    rod = trimesh.creation.cylinder(radius=0.02, height=0.3, sections=48)
    tight = fit_link(rod, max_bulge=0.008, **FAST)[2]
    loose = fit_link(rod, max_bulge=0.03, **FAST)[2]
    assert loose.spheres < tight.spheres
    assert tight.bulge_max <= 0.008 + 1e-6


def test_the_cap_on_spheres_raises_the_bulge_and_says_so():
    box = trimesh.creation.box(extents=[0.2, 0.2, 0.05])
    centers, radii, report = fit_link(box, max_spheres=2, max_bulge=0.005, **FAST)
    assert len(radii) <= 2
    assert report.coverage >= 0.985
    assert report.delta > 0.005 and any("bulge allowance raised" in note for note in report.notes)


def test_overlapping_bodies_are_united():
    # Two overlapping closed boxes in one mesh: ray parity alone would call the overlap outside.
    a = trimesh.creation.box(extents=[0.1, 0.04, 0.04])
    b = trimesh.creation.box(extents=[0.04, 0.1, 0.04])
    cross = trimesh.util.concatenate([a, b])
    centers, radii, report = fit_link(cross, max_bulge=0.015, **FAST)
    assert fresh_coverage(cross, centers, radii) >= 0.975
    assert report.bulge_max <= report.delta + 1e-6
    assert not report.notes


def test_open_mesh_uses_its_hull_and_says_so():
    closed = trimesh.creation.box(extents=[0.1, 0.05, 0.05])
    normals = closed.face_normals
    # Two adjacent sides removed: too big a hole for trimesh to fill.
    box = trimesh.Trimesh(closed.vertices, closed.faces[(normals[:, 0] < 0.5) & (normals[:, 1] < 0.5)])
    assert not box.is_watertight
    centers, radii, report = fit_link(box, max_bulge=0.02, **FAST)
    assert any("convex hull" in note for note in report.notes)
    assert not report.watertight
    assert fresh_coverage(box, centers, radii) >= 0.975


def test_small_holes_are_filled_quietly():
    closed = trimesh.creation.box(extents=[0.1, 0.05, 0.05])
    box = trimesh.Trimesh(closed.vertices, closed.faces[2:])  # one side (a quad) removed
    centers, radii, report = fit_link(box, max_bulge=0.02, **FAST)
    # trimesh fills a hole of one quad: the solid is the box, nothing to report but the file's watertight flag.
    assert not report.notes and not report.watertight
    assert report.bulge_max <= 0.02 + 1e-6
    assert fresh_coverage(box, centers, radii) >= 0.975


def ell(length=0.16, thick=0.04) -> trimesh.Trimesh:
    """A closed L-shaped bar (concave: its convex hull is much bigger than it)."""
    move = trimesh.transformations.translation_matrix
    a = trimesh.creation.box(extents=[length, thick, thick], transform=move([(length - thick) / 2, 0, 0]))
    b = trimesh.creation.box(extents=[thick, length, thick], transform=move([0, (length - thick) / 2, 0]))
    return trimesh.boolean.union([a, b], engine="manifold")


def seams(mesh) -> trimesh.Trimesh:
    """The mesh with each flat side on its own vertices, as a COLLADA or OBJ loader gives it (one vertex per
    normal): closed, but every side an open piece."""
    return trimesh.util.concatenate(mesh.submesh([list(f) for f in mesh.facets], append=False, repair=False))


def runtime_warnings(record) -> list[str]:
    return [str(w.message) for w in record if issubclass(w.category, RuntimeWarning)]


def test_loader_seams_are_closed_and_quiet():
    # Like the Kinova's COLLADA meshes: the sides' convex hulls are flat, so their union failed, the hull of
    # the whole L stood for it, and its spheres bulged more than max_bulge out of the L (22 mm of 20 mm).
    shape = seams(ell())
    assert not shape.is_watertight and len(shape.faces) == len(ell().faces)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        centers, radii, report = fit_link(shape, max_bulge=0.02, **FAST)
    assert not runtime_warnings(record)
    assert report.watertight and not report.notes
    assert report.bulge_max <= 0.02 + 1e-6
    assert fresh_coverage(shape, centers, radii) >= 0.975


def test_flat_open_pieces_leak_no_runtime_warning():
    # A flat open piece's convex hull has no volume: trimesh's centre of mass divides by it.
    box = trimesh.creation.box(extents=[0.1, 0.05, 0.05])
    patch = trimesh.Trimesh(
        [[0.1, 0, 0], [0.14, 0, 0], [0.14, 0.04, 0], [0.1, 0.04, 0]], [[0, 1, 2], [0, 2, 3]]
    )
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        report = fit_link(trimesh.util.concatenate([box, patch]), max_bulge=0.02, **FAST)[2]
    assert not runtime_warnings(record)
    assert report.coverage >= 0.985


def test_quieting_trimesh_keeps_other_warnings():
    with pytest.warns(RuntimeWarning, match="not trimesh's"):
        with _trimesh_quiet():
            warnings.warn("not trimesh's", RuntimeWarning, stacklevel=1)


def test_open_mesh_bulge_is_measured_to_its_hull_within_the_limit():
    # Open at the top: the hull stands for the L. Points just outside the hull lie far from the mesh (34 mm of
    # a 20 mm limit when measured to it), but the spheres were fitted to the hull and the note says so.
    closed = ell()
    shape = trimesh.Trimesh(closed.vertices, closed.faces[closed.face_normals[:, 2] < 0.5])
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        centers, radii, report = fit_link(shape, max_bulge=0.02, **FAST)
    assert not runtime_warnings(record)
    assert not report.watertight
    [note] = report.notes
    assert note.startswith("not closed: convex hulls stand for it") and "bulge is measured to them" in note
    assert report.bulge_max <= 0.02 + 1e-6
    assert fresh_coverage(shape, centers, radii) >= 0.975


def test_thin_rod_within_the_limit_up_to_the_cap_and_said_beyond():
    rod = trimesh.creation.cylinder(radius=0.005, height=0.4, sections=32)
    report = fit_link(rod, max_bulge=0.02, **FAST)[2]
    assert report.bulge_max <= 0.02 + 1e-6 and not report.notes and not report.capped
    report = fit_link(rod, max_bulge=0.02, max_spheres=3, **FAST)[2]
    assert report.capped and report.spheres <= 3 and report.bulge_max > 0.02
    [note] = report.notes
    assert f"bulge {1e3 * report.bulge_max:.1f} mm over the 20 mm limit" in note
    assert "up to 3 spheres (the cap)" in note and "raise --max-spheres-per-link" in note


def test_fit_is_deterministic():
    shape = trimesh.creation.icosphere(subdivisions=2, radius=0.05)
    first = fit_link(shape, **FAST)
    second = fit_link(shape, **FAST)
    np.testing.assert_array_equal(first[0], second[0])
    np.testing.assert_array_equal(first[1], second[1])


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.tuples(*[st.floats(0.02, 0.15)] * 3),
    st.floats(0.003, 0.03),
)
def test_bulge_never_exceeds_the_allowance(extents, max_bulge):
    box = trimesh.creation.box(extents=extents)
    centers, radii, report = fit_link(box, max_bulge=max_bulge, samples=600, candidates=600)
    measured = evaluate_spheres(box, centers, radii, samples=600)
    assert measured["bulge_max"] <= report.delta + 1e-6
    assert report.delta <= max_bulge + 1e-9 or report.notes


def test_fitter_rejects_bad_settings():
    box = trimesh.creation.box(extents=[0.1, 0.1, 0.1])
    for bad in (
        {"coverage": 0.0},
        {"coverage": 1.5},
        {"max_spheres": 0},
        {"max_bulge": -0.01},
        {"max_bulge": math.inf},
        {"samples": 10},
    ):
        with pytest.raises(ValueError):
            fit_link(box, **bad)


# --- the sphere file ------------------------------------------------------------------------------------


def small_set() -> SphereSet:
    return SphereSet(
        links=("a", "a", "b"),
        centers=np.array([[0.0, 0.0, 0.1], [0.012345, -0.5, 0.0], [1.0, 2.0, 3.0]]),
        radii=np.array([0.05, 0.0312345, 0.1]),
        robot="toy",
        meta={
            "urdf": "package://x/toy.urdf",
            "tool": "rmptree spheres toy.urdf",
            "settings": {"seed": 0},
            "links": {"a": {"coverage": 0.99, "bulge": {"max": 0.01, "mean": 0.004}}},
        },
    )


def test_round_trip(tmp_path):
    spheres = small_set()
    path = spheres.save(tmp_path / "toy.spheres.json")
    back = SphereSet.load(path)
    assert back.links == spheres.links and back.robot == "toy" and len(back) == 3
    np.testing.assert_allclose(back.centers, spheres.centers, atol=5e-5 + 1e-12)
    # Rounded outward: the saved sphere contains the original one, and is at most 0.2 mm larger.
    grow = back.radii - spheres.radii - np.linalg.norm(back.centers - spheres.centers, axis=1)
    assert (grow >= -1e-12).all() and (back.radii - spheres.radii <= 2e-4).all()
    assert back.meta["urdf"] == "package://x/toy.urdf" and back.meta["tool"] == "rmptree spheres toy.urdf"
    assert back.meta["links"]["a"]["coverage"] == 0.99
    c, r = back.for_link("a")
    assert c.shape == (2, 3) and r.shape == (2,)
    assert back.for_link("nowhere")[0].shape == (0, 3)
    assert "toy" in repr(back) and "3 spheres" in repr(back)
    # Saving what was loaded gives the same file.
    again = back.save(tmp_path / "again.json")
    assert again.read_text() == path.read_text()


def test_saved_file_is_readable(tmp_path):
    text = small_set().save(tmp_path / "s.json").read_text()
    doc = json.loads(text)
    assert {"format", "robot", "urdf", "tool", "settings", "links", "count"} <= set(doc)
    assert set(doc["links"]["a"]) >= {"centers", "radii", "coverage", "bulge"}
    assert "[0.0, 0.0, 0.1]" in text, "each centre on one line"


def test_file_urdf_path_is_relative_to_the_sphere_file(tmp_path):
    spheres = SphereSet(("a",), [[0, 0, 0]], [0.1], "toy", {"urdf": str(tmp_path / "urdf" / "toy.urdf")})
    doc = json.loads(spheres.save(tmp_path / "robots" / "toy.spheres.json").read_text())
    assert doc["urdf"] == "../urdf/toy.urdf"


GOOD = {"robot": "toy", "links": {"a": {"centers": [[0, 0, 0], [0.1, 0, 0]], "radii": [0.05, 0.04]}}}


@pytest.mark.parametrize(
    "text, problem",
    [
        ("{not json", "not JSON"),
        ("[1, 2]", "JSON object"),
        (json.dumps({"robot": "toy"}), "'links'"),
        (json.dumps({"links": {}}), "non-empty"),
        (json.dumps({"links": {"a": {"radii": [0.1]}}}), "'centers'"),
        (json.dumps({"links": {"a": {"centers": [[0, 0, 0]]}}}), "'radii'"),
        (json.dumps({"links": {"a": {"centers": [[0, 0, 0]], "radii": [-0.1]}}}), "radius"),
        (json.dumps({"links": {"a": {"centers": [[0, 0, 0]], "radii": [0.0]}}}), "radius"),
        ('{"links": {"a": {"centers": [[0, 0, 0]], "radii": [NaN]}}}', "radius"),
        ('{"links": {"a": {"centers": [[0, 0, 0]], "radii": [Infinity]}}}', "radius"),
        ('{"links": {"a": {"centers": [[0, NaN, 0]], "radii": [0.1]}}}', "not finite"),
        (json.dumps({"links": {"a": {"centers": [[0, 0]], "radii": [0.1]}}}), "[x, y, z]"),
        (json.dumps({"links": {"a": {"centers": [0, 0, 0], "radii": [0.1]}}}), "[x, y, z]"),
        (json.dumps({"links": {"a": {"centers": [[0, 0, 0]], "radii": [0.1, 0.2]}}}), "radii"),
        (json.dumps({"links": {"a": {"centers": [["x", 0, 0]], "radii": [0.1]}}}), "numbers"),
        (json.dumps({"links": {"a": [1, 2]}}), "expected an object"),
        (json.dumps({**GOOD, "count": 5}), "count"),
        (json.dumps({**GOOD, "robot": 3}), "robot"),
        (json.dumps({**GOOD, "format": "other/9"}), "format"),
    ],
)
def test_bad_files_raise_naming_file_and_problem(tmp_path, text, problem):
    path = tmp_path / "bad.spheres.json"
    path.write_text(text)
    with pytest.raises(SphereFileError) as info:
        SphereSet.load(path)
    assert str(path) in str(info.value) and problem in str(info.value)


def test_missing_file_raises(tmp_path):
    with pytest.raises(SphereFileError, match="cannot read"):
        SphereSet.load(tmp_path / "nope.json")


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_corrupted_files_raise_sphere_file_error_or_load(tmp_path_factory, data):
    text = json.dumps(GOOD)
    i = data.draw(st.integers(0, len(text) - 1))
    how = data.draw(st.sampled_from(["delete", "replace", "truncate"]))
    if how == "delete":
        text = text[:i] + text[i + 1 :]
    elif how == "truncate":
        text = text[:i]
    else:
        text = text[:i] + data.draw(st.sampled_from(list('-]}[{",:0.eN x'))) + text[i + 1 :]
    path = tmp_path_factory.mktemp("fuzz") / "s.json"
    path.write_text(text)
    try:
        spheres = SphereSet.load(path)
    except SphereFileError as exc:
        assert str(path) in str(exc)
    else:  # still a valid file: then it holds valid spheres
        assert len(spheres) >= 1 and (spheres.radii > 0).all() and np.isfinite(spheres.centers).all()


def test_check_links_lists_unknown_links(tmp_path):
    spheres = SphereSet.load(small_set().save(tmp_path / "s.json"))
    spheres.check_links(["a", "b", "c"])
    with pytest.raises(SphereFileError) as info:
        spheres.check_links(["a", "c"])
    message = str(info.value)
    assert "b (1 spheres)" in message and "s.json" in message and "a" in message


def test_constructor_checks_shapes_and_radii():
    with pytest.raises(ValueError):
        SphereSet(("a",), [[0, 0]], [0.1])
    with pytest.raises(ValueError):
        SphereSet(("a", "b"), [[0, 0, 0]], [0.1])
    with pytest.raises(ValueError):
        SphereSet(("a",), [[0, 0, 0]], [-1.0])
    with pytest.raises(ValueError):
        SphereSet(("a",), [[0, 0, np.nan]], [1.0])


# --- the command line on the planar arm -----------------------------------------------------------------


def test_cli_on_planar3(tmp_path, capsys):
    out = tmp_path / "planar3.spheres.json"
    code = cli.main(["spheres", str(ROBOTS / "planar3.urdf"), "--out", str(out), "--samples", "1000"])
    printed = capsys.readouterr().out
    assert code == 0
    for name in ("base_link", "link1", "link2", "link3", "coverage %", "bulge max mm"):
        assert name in printed
    assert "ee" in printed and "no collision geometry" in printed
    spheres = SphereSet.load(out)
    assert spheres.link_names() == ["base_link", "link1", "link2", "link3"] and spheres.robot == "planar3"
    assert "--samples 1000" in spheres.meta["tool"] and spheres.meta["settings"]["samples"] == 1000
    assert all(entry["coverage"] >= 0.985 for entry in spheres.meta["links"].values())
    doc = json.loads(out.read_text())
    assert Path(doc["urdf"]).name == "planar3.urdf" and not Path(doc["urdf"]).is_absolute()


def test_cli_links_option_and_errors(tmp_path, capsys):
    out = tmp_path / "one.json"
    assert (
        cli.main(
            [
                "spheres",
                str(ROBOTS / "planar3.urdf"),
                "--out",
                str(out),
                "--samples",
                "600",
                "--links",
                "link3",
            ]
        )
        == 0
    )
    assert SphereSet.load(out).link_names() == ["link3"]
    assert cli.main(["spheres", str(ROBOTS / "planar3.urdf"), "--links", "nope"]) == 2
    assert "nope" in capsys.readouterr().err
    assert cli.main(["spheres", str(tmp_path / "missing.urdf")]) == 2
    assert cli.main(["spheres", "package://no-such-package/robot.urdf"]) == 2
    with pytest.raises(SystemExit):
        cli.main(["spheres", str(ROBOTS / "planar3.urdf"), "--coverage", "1.5"])


def test_cli_summary_names_the_links_over_the_limit(tmp_path, capsys):
    closed = ell()
    seams(closed).export(tmp_path / "ell.obj")  # OBJ keeps a vertex per normal: the seams survive loading
    trimesh.Trimesh(closed.vertices, closed.faces[closed.face_normals[:, 2] < 0.5]).export(
        tmp_path / "open.stl"
    )
    (tmp_path / "r.urdf").write_text(
        '<robot name="r">'
        '<link name="ell"><collision><geometry><mesh filename="ell.obj"/></geometry></collision></link>'
        '<link name="open"><collision><geometry><mesh filename="open.stl"/></geometry></collision></link>'
        '<link name="rod"><collision><geometry><cylinder radius="0.005" length="0.8"/></geometry></collision></link>'
        '<joint name="j1" type="fixed"><parent link="ell"/><child link="open"/></joint>'
        '<joint name="j2" type="fixed"><parent link="ell"/><child link="rod"/></joint>'
        "</robot>"
    )
    args = ["spheres", str(tmp_path / "r.urdf"), "--out", str(tmp_path / "r.json"), "--samples", "600"]
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        assert cli.main([*args, "--max-spheres-per-link", "6"]) == 0
    assert not runtime_warnings(record)
    printed = capsys.readouterr()
    links = SphereSet.load(tmp_path / "r.json").meta["links"]
    assert links["ell"]["watertight"] and not links["ell"]["notes"] and links["ell"]["bulge"]["max"] <= 0.025
    assert links["open"]["bulge"]["max"] <= 0.025 and links["rod"]["bulge"]["max"] > 0.025
    # One line per matter, naming the links, the bulge reached and the option to raise.
    assert printed.err.splitlines() == [
        f"rmptree spheres: bulge over the 25 mm --max-bulge on rod {1e3 * links['rod']['bulge']['max']:.1f} mm "
        "(6 spheres: none of up to 6 covered it within the limit): raise --max-spheres-per-link (or --max-bulge)",
        "rmptree spheres: meshes not closed (convex hulls stand for their open parts): open",
    ]


def test_missing_collision_mesh_is_an_error(tmp_path):
    urdf = tmp_path / "broken.urdf"
    urdf.write_text(
        '<robot name="broken"><link name="a"><collision><geometry><mesh filename="package://nowhere/a.stl"/>'
        "</geometry></collision></link></robot>"
    )
    with pytest.raises(RobotError, match="link a"):
        link_collision_meshes(urdf)


# --- the committed sets, against the URDF's own collision meshes -----------------------------------------


def urdf_link_meshes(urdf: Path) -> dict[str, trimesh.Trimesh]:
    """Each link's collision mesh in its link frame, built by yourdfpy's own collision scene (so this checks
    the module's handling of origins and primitives too)."""
    import yourdfpy

    def handler(fname: str) -> str:
        return (
            str(SHARE / fname[len("package://") :])
            if fname.startswith("package://")
            else str(urdf.parent / fname)
        )

    robot = yourdfpy.URDF.load(
        str(urdf),
        build_scene_graph=False,
        build_collision_scene_graph=True,
        load_meshes=False,
        load_collision_meshes=True,
        filename_handler=handler,
    )
    scene = robot.collision_scene
    meshes: dict[str, list] = {}
    for node in scene.graph.nodes_geometry:
        link = scene.graph.transforms.parents[node]
        T, name = scene.graph.get(frame_to=node, frame_from=link)
        mesh = scene.geometry[name].copy()
        mesh.apply_transform(T)
        meshes.setdefault(link, []).append(mesh)
    return {link: trimesh.util.concatenate(parts) for link, parts in meshes.items()}


CATALOGUE = ["panda", "ur5", "planar3"]


@pytest.mark.parametrize("name", CATALOGUE)
def test_committed_sets_cover_the_collision_meshes(name):
    entry = json.loads((ROBOTS / f"{name}.json").read_text())
    uri = entry["urdf"]
    urdf = SHARE / uri[len("package://") :] if uri.startswith("package://") else ROBOTS / uri
    spheres = SphereSet.load(ROBOTS / entry["spheres"])
    assert spheres.meta["urdf"] == uri, "the set was made from the catalogue's URDF"
    meshes = urdf_link_meshes(urdf)
    assert set(spheres.link_names()) == set(meshes), "every link with collision geometry has spheres"
    for link, mesh in meshes.items():
        centers, radii = spheres.for_link(link)
        coverage = fresh_coverage(mesh, centers, radii, n=4000, seed=2024)
        assert coverage >= 0.98, f"{name} {link}: spheres cover {100 * coverage:.2f} % of its mesh"
        # And they do not balloon: no sphere sticks out of this mesh by more than 35 mm (the sets were made
        # allowing 25 mm, raised where a link's cap on spheres bound).
        bulge = evaluate_spheres(mesh, centers, radii, samples=500, seed=7)["bulge_max"]
        assert bulge <= 0.035, f"{name} {link}: a sphere reaches {1e3 * bulge:.0f} mm out of the mesh"


@pytest.mark.parametrize("name", CATALOGUE)
def test_catalogue_entries(name):
    import pinocchio as pin

    entry = json.loads((ROBOTS / f"{name}.json").read_text())
    assert list(entry) == [
        "name",
        "description",
        "urdf",
        "srdf",
        "locked_joints",
        "q0",
        "ee_frame",
        "spheres",
        "limits",
        "acceleration_limit",
        "jerk_limit",
        "control_rate",
    ] + (["gripper"] if name == "panda" else [])
    assert entry["name"] == name and entry["description"] and entry["limits"]  # where the limits come from

    def path(value):
        return SHARE / value[len("package://") :] if value.startswith("package://") else ROBOTS / value

    full = pin.buildModelFromUrdf(str(path(entry["urdf"])))
    if entry["srdf"] is not None:
        assert path(entry["srdf"]).is_file()
    ids = [full.getJointId(joint) for joint in entry["locked_joints"]]
    assert all(0 < i < full.njoints for i in ids), "locked joints exist"
    model = pin.buildReducedModel(full, ids, pin.neutral(full)) if ids else full
    q0 = np.array(entry["q0"])
    assert q0.shape == (model.nq,)
    assert ((q0 > model.lowerPositionLimit) & (q0 < model.upperPositionLimit)).all(), (
        "q0 strictly within limits"
    )
    assert model.existFrame(entry["ee_frame"])
    bodies = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
    SphereSet.load(ROBOTS / entry["spheres"]).check_links(bodies)
