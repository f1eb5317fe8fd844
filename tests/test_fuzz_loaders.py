"""Fuzzing the loaders (issue 6, section 2): sphere files, robot catalogue entries and URDF text.

Every input either loads, into something that holds up (finite spheres with positive radii, a robot with
finite kinematics at its q0), or raises rmptree's own error (a RmpTreeError). Nothing else escapes, pinocchio
prints nothing to stderr (rmptree checks the URDF before pinocchio sees it), nothing crashes the interpreter
and nothing hangs (each example has a deadline). The inputs are valid files with 0-3 random mutations (a value
replaced by a wrong type, NaN, ±inf, a negative or huge number, a deleted key or element, a retargeted
parent, a loop), random bytes, truncations, and a few pathological files written by hand.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
from datetime import timedelta
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st
from lxml import etree

import rmptree as rt
from rmptree._tiny import TINY_URDF
from rmptree.errors import RmpTreeError, RobotError, SphereFileError
from rmptree.robot import Robot
from rmptree.spheres import SphereSet

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
PLANAR3_URDF = (ROBOTS / "planar3.urdf").read_text()
PLANAR3_SPHERES = json.loads((ROBOTS / "planar3.spheres.json").read_text())
PLANAR3_ENTRY = json.loads((ROBOTS / "planar3.json").read_text())

# Derandomised: the same examples on every run, so CI does not pass or fail by luck (a random run found a NUL in
# a sphere path that escaped as ValueError: now a SphereFileError, and a case below).
FUZZ = settings(
    derandomize=True,
    max_examples=120,
    deadline=timedelta(seconds=3),
    suppress_health_check=[HealthCheck.too_slow],
)


def loads_or_refuses(load, *args, **kwargs):
    """``load(...)``'s result, or None when it raised an RmpTreeError; any other exception fails the test."""
    try:
        return load(*args, **kwargs)
    except RmpTreeError:
        return None


@contextlib.contextmanager
def captured_fd2():
    """What C++ code (urdfdom, pinocchio) writes to the process's stderr, as ``out[0]``."""
    out = [""]
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        sys.stderr.flush()
        saved = os.dup(2)
        os.dup2(tmp.fileno(), 2)
        try:
            yield out
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            out[0] = tmp.read().decode("utf-8", "replace")


# --- mutating JSON documents -------------------------------------------------------------------------------

WEIRD_NUMBERS = st.sampled_from(
    [float("nan"), float("inf"), float("-inf"), -1.0, 0.0, -0.0, 1e308, 5e-324, 10**400, -(10**30), True]
)
LEAF = st.one_of(
    st.none(), st.booleans(), st.integers(-5, 5), st.floats(), WEIRD_NUMBERS, st.text(max_size=6)
)
JSON_ANY = st.recursive(
    LEAF,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=8,
)


def _paths(doc, prefix=()):
    """Every (path to a value) in a JSON document."""
    yield prefix
    if isinstance(doc, dict):
        for key, value in doc.items():
            yield from _paths(value, prefix + (key,))
    elif isinstance(doc, list):
        for i, value in enumerate(doc):
            yield from _paths(value, prefix + (i,))


def _set(doc, path, value):
    if not path:
        return value
    doc[path[0]] = _set(doc[path[0]], path[1:], value)
    return doc


def _delete(doc, path):
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    del parent[path[-1]]
    return doc


@st.composite
def mutated(draw, doc, replacements=JSON_ANY):
    """``doc`` with 0-3 mutations: a value replaced, a key or element deleted, an element duplicated."""
    doc = json.loads(json.dumps(doc))
    for _ in range(draw(st.integers(0, 3))):
        paths = list(_paths(doc))
        path = draw(st.sampled_from(paths))
        how = draw(st.sampled_from(["replace", "replace", "delete", "duplicate"]))
        if how == "delete" and path:
            doc = _delete(doc, path)
        elif how == "duplicate" and path and isinstance(doc, dict):
            parent = doc
            for key in path[:-1]:
                parent = parent[key]
            if isinstance(parent, list):
                parent.append(json.loads(json.dumps(parent[path[-1]])))
        else:
            doc = _set(doc, path, draw(replacements))
    return doc


def dump(doc) -> str:
    return json.dumps(doc)  # NaN and Infinity are written as the literals Python's json reads back


PATHOLOGICAL_JSON = [
    "",
    "\ufeff{}",
    "[" * 100_000 + "]" * 100_000,  # json recurses once per level
    '{"links": ' + "[" * 50_000 + "]" * 50_000 + "}",
    '{"links": {"a": {"centers": [[0, 0, 0]], "radii": [' + "9" * 5000 + "]}}}",  # Python's int digit limit
    '{"links": {"a": {"centers": [[1' + "0" * 400 + ', 0, 0]], "radii": [0.1]}}}',  # overflows a float
    '{"links": {"a": {"centers": [[0, 0, 0]], "radii": [0.1]}}, "count": 1e999}',
    '{"links": {"a": {"centers": "abc", "radii": "abc"}}}',
    '{"links": {"a": {"centers": [[0, 0, 0]], "radii": {"r": 1}}}}',
    '{"links": {"a": {"centers": [[[0, 0, 0]]], "radii": [[0.1]]}}}',
    '{"links": {"a": {"centers": [], "radii": []}}}',
    '{"links": {"": {"centers": [[0, 0, 0]], "radii": [0.1]}}}',
    '{"links": {"a": {"centers": [[0, 0, 0]], "radii": [0.1]}}, "links": 5}',
]


# --- sphere files --------------------------------------------------------------------------------------------


PLANAR3 = rt.robots.load("planar3", spheres=False)


def check_sphere_file(path: Path) -> None:
    spheres = loads_or_refuses(SphereSet.load, path)
    event("loaded" if spheres is not None else "refused")
    if spheres is not None:
        assert len(spheres) >= 1 and spheres.centers.shape == (len(spheres), 3)
        assert np.isfinite(spheres.centers).all() and np.isfinite(spheres.radii).all()
        assert (spheres.radii > 0).all()
        # On a robot: the file's links must be the robot's (else SphereFileError listing them).
        try:
            PLANAR3.set_spheres(path)
        except SphereFileError as exc:
            unknown = set(spheres.link_names()) - set(PLANAR3.link_names())
            assert unknown and all(name in str(exc) for name in unknown)
    try:
        SphereSet.load(path)
    except SphereFileError as exc:
        assert str(path) in str(exc)  # the message names the file
    except RmpTreeError as exc:  # pragma: no cover - would be a wrong error class
        pytest.fail(f"SphereSet.load raised {type(exc).__name__}, not SphereFileError: {exc}")


@FUZZ
@given(mutated(PLANAR3_SPHERES))
def test_sphere_files_with_random_values_load_or_raise_sphere_file_error(doc):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "s.spheres.json"
        path.write_text(dump(doc))
        check_sphere_file(path)


@FUZZ
@given(st.binary(max_size=300) | st.text(max_size=200).map(lambda t: t.encode("utf-8", "surrogatepass")))
def test_sphere_files_of_random_bytes_raise_sphere_file_error(data):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "s.spheres.json"
        path.write_bytes(data)
        check_sphere_file(path)


@settings(FUZZ, max_examples=40)
@given(st.integers(0, len(dump(PLANAR3_SPHERES))), st.binary(max_size=3))
def test_truncated_sphere_files_raise_sphere_file_error(cut, junk):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "s.spheres.json"
        path.write_bytes(dump(PLANAR3_SPHERES).encode()[:cut] + junk)
        check_sphere_file(path)


@pytest.mark.parametrize("text", PATHOLOGICAL_JSON, ids=range(len(PATHOLOGICAL_JSON)))
def test_pathological_sphere_files_raise_sphere_file_error(tmp_path, text):
    path = tmp_path / "s.spheres.json"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(SphereFileError):
        SphereSet.load(path)


def test_a_folder_or_a_missing_sphere_file_raises_sphere_file_error(tmp_path):
    with pytest.raises(SphereFileError):
        SphereSet.load(tmp_path)
    with pytest.raises(SphereFileError):
        SphereSet.load(tmp_path / "nope.json")


# --- robot catalogue entries ---------------------------------------------------------------------------------

PATH_VALUES = st.sampled_from(
    [
        "planar3.urdf",
        "planar3.spheres.json",
        "missing.urdf",
        "",
        ".",
        "..",
        "/",
        "a\x00b",
        "package://nowhere/x.urdf",
        "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf",
        "fuzzbot.json",
    ]
)


@contextlib.contextmanager
def catalogue(entry_text: str | bytes):
    """A catalogue folder holding planar3's files and the entry ``fuzzbot``; RMPTREE_ROBOTS points at it."""
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        shutil.copy(ROBOTS / "planar3.urdf", folder)
        shutil.copy(ROBOTS / "planar3.spheres.json", folder)
        entry = folder / "fuzzbot.json"
        entry.write_bytes(entry_text if isinstance(entry_text, bytes) else entry_text.encode("utf-8"))
        with mock.patch.dict(os.environ, {"RMPTREE_ROBOTS": str(folder)}):
            yield folder


def check_catalogue_load() -> None:
    assert "fuzzbot" in rt.robots.names()
    robot = loads_or_refuses(rt.robots.load, "fuzzbot")
    event("loaded" if robot is not None else "refused")
    if robot is not None:
        assert robot.dof >= 1 and np.isfinite(robot.q0).all()
        assert ((robot.lower <= robot.q0) & (robot.q0 <= robot.upper)).all()
        robot.frame_id(robot.ee_frame)
        state = robot.state(robot.q0, np.ones(robot.dof))
        assert np.isfinite(state.T).all() and np.isfinite(state.J).all()


ENTRY_VALUES = JSON_ANY | PATH_VALUES | st.lists(st.floats(-3, 3), min_size=0, max_size=4)


@FUZZ
@given(mutated(PLANAR3_ENTRY, ENTRY_VALUES))
@example({**PLANAR3_ENTRY, "spheres": "a\x00b"})  # found by a random run: a NUL in a path
def test_catalogue_entries_with_random_values_load_or_raise_our_error(doc):
    with catalogue(dump(doc)):
        check_catalogue_load()


@settings(FUZZ, max_examples=40)
@given(st.binary(max_size=200) | st.sampled_from([t.encode() for t in PATHOLOGICAL_JSON]))
def test_catalogue_entries_of_random_bytes_raise_robot_error(data):
    with catalogue(data):
        assert "fuzzbot" in rt.robots.names()
        if loads_or_refuses(rt.robots.load, "fuzzbot") is not None:
            assert json.loads(data)  # it loaded: then it was an entry


def test_an_unreadable_catalogue_is_named(tmp_path):
    with mock.patch.dict(os.environ, {"RMPTREE_ROBOTS": str(tmp_path / "nowhere")}):
        with pytest.raises(RobotError, match="no robot catalogue"):
            rt.robots.names()


# --- URDF text ---------------------------------------------------------------------------------------------

BAD_NUMBERS = [
    "nan", "inf", "-inf", "abc", "1e400", "-1", "0", "", " ", "1 2", "0 0 0", "1e-320", "0x10", "1,2,3",
    "+.5", "5.", "1_0", "-0", "1e308 1e308 1e308", "0 0 0 0",
]  # fmt: skip
XML_TEXT = st.text(st.characters(codec="utf-8", exclude_categories=("Cs", "Cc")), max_size=8)  # XML-safe
TEXT_VALUES = st.sampled_from(BAD_NUMBERS) | st.floats(-1e6, 1e6).map(repr) | XML_TEXT
JOINT_TYPES = ["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "weird", ""]


@st.composite
def mutated_urdf(draw) -> str:
    """The tiny arm's or planar3's URDF with 0-3 mutations of its XML tree, sometimes truncated after."""
    root = etree.fromstring(draw(st.sampled_from([TINY_URDF, PLANAR3_URDF])).encode())
    for _ in range(draw(st.integers(0, 3))):
        elements = [el for el in root.iter() if isinstance(el.tag, str)]
        el = draw(st.sampled_from(elements))
        links = [link.get("name") for link in root.findall("link") if link.get("name") is not None]
        how = draw(
            st.sampled_from(
                ["delete", "attribute", "unset", "retarget", "type", "duplicate", "move", "empty"]
            )
        )
        if how == "delete" and el is not root:
            el.getparent().remove(el)
        elif how == "attribute" and el.attrib:
            el.set(draw(st.sampled_from(sorted(el.attrib))), draw(TEXT_VALUES))
        elif how == "unset" and el.attrib:
            del el.attrib[draw(st.sampled_from(sorted(el.attrib)))]
        elif how == "retarget":  # a parent or child link: missing parents, loops, two roots
            ends = root.findall("joint/parent") + root.findall("joint/child")
            if ends:
                end = draw(st.sampled_from(ends))
                end.set("link", draw(st.sampled_from(links + ["ghost"])))
        elif how == "type":
            joints = root.findall("joint")
            if joints:
                draw(st.sampled_from(joints)).set("type", draw(st.sampled_from(JOINT_TYPES)))
        elif how == "duplicate" and el is not root:
            el.getparent().append(etree.fromstring(etree.tostring(el)))
        elif how == "move" and el is not root:
            target = draw(st.sampled_from([e for e in root.iter() if isinstance(e.tag, str)]))
            if el not in target.iterancestors() and target is not el:
                target.append(el)
        elif how == "empty":
            for child in list(root):
                root.remove(child)
    text = etree.tostring(root, encoding="unicode")
    if draw(st.integers(0, 9)) == 0:
        text = text[: draw(st.integers(0, len(text)))]
    return text


def check_urdf(text: str) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzz.urdf"
        path.write_text(text, encoding="utf-8")
        with captured_fd2() as printed:
            robot = loads_or_refuses(Robot.from_urdf, path)
        assert printed[0] == "", f"pinocchio printed (rmptree's check let it through):\n{printed[0]}\n{text}"
        event("loaded" if robot is not None else "refused")
        if robot is not None:
            assert robot.dof >= 1 and (robot.lower <= robot.upper).all()
            assert np.isfinite(robot.q0).all() and (robot.velocity_limit >= 0).all()
            state = robot.state(robot.q0, np.ones(robot.dof))
            assert np.isfinite(state.T).all() and np.isfinite(state.J).all() and np.isfinite(state.Bc).all()
            M = robot.mass_matrix(robot.q0)
            assert np.isfinite(M).all()


@settings(FUZZ, max_examples=400)
@given(mutated_urdf())
def test_mutated_urdfs_load_or_raise_robot_error_and_pinocchio_prints_nothing(text):
    check_urdf(text)


@FUZZ
@given(st.binary(max_size=300).map(lambda b: b.decode("latin-1")) | st.text(max_size=300))
def test_random_text_as_urdf_raises_robot_error(text):
    check_urdf(text)


PATHOLOGICAL_URDF = {
    "empty robot": '<robot name="e"></robot>',
    "links only": '<robot name="e"><link name="a"/></robot>',
    "no robot": "<foo/>",
    "deep nesting": '<robot name="x"><link name="a">' + "<b>" * 5000 + "</b>" * 5000 + "</link></robot>",
    "entity expansion": '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;'
    '&a;&a;&a;&a;&a;&a;"><!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">]><robot name="&c;"><link name="l"/>'
    "</robot>",
    "external entity": '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
    '<robot name="&x;"><link name="l"/></robot>',
    "self loop": TINY_URDF.replace(
        '<parent link="l1"/><child link="l2"/>', '<parent link="l2"/><child link="l2"/>'
    ),
    "zero axis": TINY_URDF.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>'),
    "NaN mass": TINY_URDF.replace('<mass value="1.0"/>', '<mass value="nan"/>'),
    "inverted limits": TINY_URDF.replace('lower="-2.5" upper="2.5"', 'lower="2.5" upper="-2.5"'),
    "bad collision box": TINY_URDF.replace(
        '<link name="tip"/>',
        '<link name="tip"><collision><geometry><box size="a b c"/></geometry></collision></link>',
    ),
}


@pytest.mark.parametrize("name", PATHOLOGICAL_URDF)
def test_pathological_urdfs_raise_robot_error_quietly(name):
    text = PATHOLOGICAL_URDF[name]
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "bad.urdf"
        path.write_text(text, encoding="utf-8")
        with captured_fd2() as printed:
            with pytest.raises(RobotError, match="bad.urdf|no movable joint"):
                Robot.from_urdf(path)
    assert printed[0] == ""


def _chain(n: int) -> str:
    links = "".join(
        f'<link name="l{i}"/><joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
        f'<origin xyz="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        for i in range(1, n + 1)
    )
    return f'<robot name="chain"><link name="l0"/>{links}</robot>'


def test_a_very_deep_chain_is_refused_instead_of_crashing_the_interpreter(tmp_path):
    """pinocchio's URDF parser recurses once per link: a chain of ~3,700 links overflows an 8 MB stack and
    kills the process (SIGSEGV). rmptree refuses more than 1,000 links before pinocchio sees the file. Run in a
    subprocess, so that a regression fails this test instead of killing the test run."""
    path = tmp_path / "chain.urdf"
    path.write_text(_chain(5000))
    script = textwrap.dedent(
        f"""
        from rmptree.errors import RobotError
        from rmptree.robot import Robot
        try:
            Robot.from_urdf({str(path)!r})
        except RobotError as exc:
            print("RobotError:", exc)
        """
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"the interpreter died (return code {done.returncode}): {done.stderr[-500:]}"
    assert "RobotError" in done.stdout and "at most 1000" in done.stdout


def test_a_long_chain_under_the_limit_loads():
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "chain.urdf"
        path.write_text(_chain(200))
        robot = Robot.from_urdf(path)
    assert robot.dof == 200
