"""Maps: every registered map's Jacobian and J̇ẋ against finite differences, and the generic maps' algebra."""

import zlib

import numpy as np
import pytest

import rmptree as rt
from rmptree.errors import MapCheckError, ShapeError
from rmptree.maps import registered_maps


def test_every_builtin_map_is_registered():
    names = {cls.__name__ for cls in registered_maps()}
    assert {"Identity", "Affine", "Select", "Compose", "Stack", "Distance", "Function", "PathError"} <= names


@pytest.mark.parametrize("cls", registered_maps(), ids=lambda c: f"{c.__module__}.{c.__name__}")
def test_registered_map_matches_finite_differences(cls):
    rng = np.random.default_rng(zlib.crc32(cls.__name__.encode()))
    for _ in range(5):
        map_, n = cls.example(rng)  # a map class without example() fails here: it cannot skip the check
        x, xd = rng.normal(size=n), rng.normal(size=n)
        result = rt.check_map(map_, x, xd)
        assert result.ok, str(result)
        if hasattr(map_, "evaluate_with_rate"):  # the tree takes ẏ from it: J ẋ, nothing moving here
            y, J, a, rate = map_.evaluate_with_rate(x, xd)
            for got, want in zip((y, J, a), map_.evaluate(x, xd)):
                np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(rate, J @ xd, rtol=1e-9, atol=1e-12)


def _bad_map(wrong_jacobian=False, wrong_jdot=False):
    def value(x):
        return np.array([x[0] ** 2 * x[1], np.sin(x[1])])

    def jacobian(x):
        J = np.array([[2 * x[0] * x[1], x[0] ** 2], [0.0, np.cos(x[1])]])
        if wrong_jacobian:
            J[1, 1] *= 1.5
        return J

    def jdot_xdot(x, xd):
        a = np.array([2 * xd[0] ** 2 * x[1] + 4 * x[0] * xd[0] * xd[1], -np.sin(x[1]) * xd[1] ** 2])
        return a * (1.3 if wrong_jdot else 1.0)

    return rt.maps.Function(value, jacobian, jdot_xdot, input_dim=2, output_dim=2, name="bad")


def test_check_map_says_where_the_jacobian_is_wrong():
    x, xd = np.array([0.4, 0.9]), np.array([0.3, -0.7])
    assert rt.check_map(_bad_map(), x, xd).ok
    result = rt.check_map(_bad_map(wrong_jacobian=True), x, xd)
    assert not result.ok and result.jacobian_worst == (1, 1)
    assert "J[1,1]" in str(result)
    with pytest.raises(MapCheckError, match="J\\[1,1\\]"):
        result.raise_if_failed()


def test_check_map_catches_a_wrong_curvature_term():
    result = rt.check_map(_bad_map(wrong_jdot=True), [0.4, 0.9], [0.3, -0.7])
    assert not result.ok and result.jacobian_error < 1e-6
    assert "J̇ẋ" in str(result)


def test_function_map_without_jdot_uses_finite_differences():
    exact = _bad_map()
    fd = rt.maps.Function(exact._value, exact._jacobian, input_dim=2, output_dim=2)
    x, xd = np.array([0.4, 0.9]), np.array([0.3, -0.7])
    np.testing.assert_allclose(fd.jdot_xdot(x, xd), exact.jdot_xdot(x, xd), rtol=1e-6, atol=1e-8)


def test_function_map_infers_its_output_dimension():
    f = rt.maps.Function(lambda x: np.array([x.sum()]), lambda x: np.ones((1, x.size)))
    assert f.output_dim_for(4) == 1


def test_compose_is_the_chain_rule():
    rng = np.random.default_rng(1)
    inner = rt.maps.Affine(rng.normal(size=(3, 4)), rng.normal(size=3))
    outer = rt.maps.Distance(rng.normal(size=3), 0.8)
    chain = rt.maps.Compose(outer, inner)
    x, xd = rng.normal(size=4), rng.normal(size=4)
    y, J, a = chain.evaluate(x, xd)
    np.testing.assert_allclose(y, outer.value(inner.value(x)))
    np.testing.assert_allclose(J, outer.jacobian(inner.value(x)) @ inner.A)
    np.testing.assert_allclose(a, outer.jdot_xdot(inner.value(x), inner.A @ xd))


def test_stack_concatenates_outputs():
    A = rt.maps.Affine(np.eye(2) * 2)
    D = rt.maps.Distance([1.0, 0.0])
    s = rt.maps.Stack([A, D])
    x = np.array([3.0, 4.0])
    np.testing.assert_allclose(s.value(x), [6.0, 8.0, np.hypot(2.0, 4.0) - 1.0])
    assert s.jacobian(x).shape == (3, 2)


def test_select_and_distance_values():
    np.testing.assert_allclose(rt.maps.Select([2, 0]).value(np.array([1.0, 2.0, 3.0])), [3.0, 1.0])
    np.testing.assert_allclose(rt.maps.Distance([0, 0], radius=2.0).value(np.array([3.0, 4.0])), [1.5])


def test_distance_at_its_centre_is_finite():
    y, J, a = rt.maps.Distance([1.0, 1.0]).evaluate(np.array([1.0, 1.0]), np.array([1.0, 0.0]))
    assert np.isfinite(y).all() and np.all(J == 0) and np.all(a == 0)


@pytest.mark.parametrize(
    "make",
    [
        lambda: rt.maps.Affine(np.ones(3)),
        lambda: rt.maps.Affine(np.ones((2, 2)), b=[1.0]),
        lambda: rt.maps.Affine([[np.nan, 1.0]]),
        lambda: rt.maps.Select([]),
        lambda: rt.maps.Select([0.5]),
        lambda: rt.maps.Stack([]),
        lambda: rt.maps.Stack([rt.maps.Affine(np.ones((1, 2))), rt.maps.Affine(np.ones((1, 3)))]),
    ],
)
def test_bad_map_parameters_raise_shape_errors(make):
    with pytest.raises(rt.RmpTreeError):
        make()


def test_distance_rejects_a_non_positive_radius():
    with pytest.raises(rt.errors.ParameterError, match="radius"):
        rt.maps.Distance([0.0, 0.0], radius=0.0)


def test_select_out_of_range_is_caught_when_added():
    tree = rt.Tree(2)
    with pytest.raises(ShapeError, match="index 5"):
        tree.root.add(rt.maps.Select([5]))
