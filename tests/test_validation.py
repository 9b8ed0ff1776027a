"""The shared argument checks: one rule for every number, errors that name the parameter."""

import math

import numpy as np
import pytest

from wmr_gym.validation import (
    ArgumentTypeError,
    check_choice,
    check_integer,
    check_number,
    check_range,
    check_real,
    check_real_array,
)


@pytest.mark.parametrize("value", [0.0, -1, float("nan"), float("inf"), True, "1", None, [1.0]])
def test_check_number_rejects_what_is_not_a_positive_finite_number(value):
    with pytest.raises(ValueError, match="gain must be a positive finite number"):
        check_number("gain", value)


def test_check_number_accepts_python_and_numpy_numbers_and_zero_when_non_negative():
    assert check_number("a", 2) == 2.0 and isinstance(check_number("a", np.float32(0.5)), float)
    assert check_number("a", np.int64(3)) == 3.0
    assert check_number("a", 0.0, positive=False) == 0.0
    with pytest.raises(ValueError, match="a must be a non-negative"):
        check_number("a", -0.1, positive=False)
    with pytest.raises(ValueError, match="at most 10"):
        check_number("a", 11.0, maximum=10.0)


@pytest.mark.parametrize("value", ["1", None, True, np.bool_(True), np.array(1.0), complex(1, 0), [1]])
def test_a_value_of_the_wrong_type_is_a_type_error_that_is_also_a_value_error(value):
    for check in (lambda: check_real("x", value), lambda: check_integer("x", value, 0)):
        with pytest.raises(TypeError, match="x must be") as caught:
            check()
        assert isinstance(caught.value, ArgumentTypeError) and isinstance(caught.value, ValueError)


def test_check_real_names_its_closed_or_open_interval():
    assert check_real("k", -2, -3.0, 3.0) == -2.0
    with pytest.raises(ValueError, match=r"k must be a finite number in \[-3, 3\], got 4"):
        check_real("k", 4, -3.0, 3.0)
    with pytest.raises(ValueError, match=r"in \(0, 1\]"):
        check_real("k", 0.0, 0.0, 1.0, low_open=True)
    with pytest.raises(ValueError, match="k"):
        check_real("k", math.nan)


def test_integers_are_ints_or_numpy_integers_never_floats_or_bools():
    assert check_integer("n", np.int32(4), 1, 10) == 4 and type(check_integer("n", np.int64(4), 1)) is int
    for value in (4.0, True, "4"):
        with pytest.raises(TypeError, match=r"n must be an integer in \[1, 10\]"):
            check_integer("n", value, 1, 10)
    with pytest.raises(ValueError, match=r"n must be an integer >= 1, got 0"):
        check_integer("n", 0, 1)


@pytest.mark.parametrize("bounds", [(2.0, 1.0), (0.0, 1.0), (1.0, float("inf")), (1.0,), "ab", "12", ("1", "2"), (True, 2.0), None])
def test_check_range_rejects_bad_bounds_by_name(bounds):
    with pytest.raises(ValueError, match="speed"):
        check_range("speed", bounds)


def test_check_range_returns_floats_and_honours_its_limits():
    assert check_range("speed", [1, 2]) == (1.0, 2.0)
    assert check_range("radius", np.array([0.01, 3.0]), 0.01, 1000.0) == (0.01, 3.0)
    with pytest.raises(ValueError, match=r"radius must be a range 0.01 <= low <= high <= 1000"):
        check_range("radius", (1e-100, 1.0), 0.01, 1000.0)


def test_check_choice_takes_only_strings_of_the_choices():
    assert check_choice("mode", "a", ("a", "b")) == "a"
    for value in ("c", 1, None, ["a"]):
        with pytest.raises(ValueError, match="unknown mode .*accepted: a, b"):
            check_choice("mode", value, ("a", "b"))


def test_check_real_array_refuses_other_dtypes_shapes_and_non_finite_entries():
    np.testing.assert_array_equal(check_real_array("a", [1, 2], (2,)), [1.0, 2.0])
    assert check_real_array("a", np.zeros((3, 2), dtype=np.float32), (None, 2)).dtype == np.float64
    for value in (["1", "2"], [True, False], [1j, 0], [None, 1.0]):
        with pytest.raises(TypeError, match="a must hold real numbers"):
            check_real_array("a", value, (2,))
    with pytest.raises(ValueError, match=r"a must have shape \(n, 2\), got shape \(3,\)"):
        check_real_array("a", [1.0, 2.0, 3.0], (None, 2))
    with pytest.raises(ValueError, match=r"a must be finite; got NaN or inf \(rows \[1\]\)"):
        check_real_array("a", [[0.0, 0.0], [0.0, math.inf]], (2, 2))


class _Tagged(np.ndarray):
    """An ndarray subclass whose arithmetic is not numpy's: read as the plain array of its values."""

    def __add__(self, other):
        return np.full(self.shape, np.nan)


@pytest.mark.parametrize(("action", "expected"), [
    (np.ma.array([np.nan, 1.0], mask=[True, False]), "masked array"),
    (np.ma.array([0.5, 1.0]), "masked array"),
    (np.array([0.5, 1.0], dtype=object), "must hold real numbers"),
    (np.array([0.5, 1.0], dtype=np.complex128), "must hold real numbers"),
    (np.array([np.finfo(np.longdouble).max, 1.0], dtype=np.longdouble), "must be finite"),
    (np.array([[0.5, 1.0]]).view(np.matrix), "shape"),
])  # fmt: skip
def test_numpy_corners_are_refused_by_the_env_never_nan(action, expected):
    import gymnasium as gym

    import wmr_gym  # noqa: F401 - registers the env

    env = gym.make("WMRSlip-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=expected):
        env.step(action)


def test_numpy_corners_convert_exactly_to_the_plain_float_action():
    import gymnasium as gym

    import wmr_gym  # noqa: F401 - registers the env

    def first_step(action, **kwargs):
        env = gym.make("WMRSlip-v0", **kwargs).unwrapped
        env.reset(seed=0)
        return env.step(action)[:2]

    for kwargs in ({}, {"latency": 1}, {"actuator_lag": 0.05}):  # the stressors' queues took longdouble scalars to numerics.py
        observation, reward = first_step(np.array([0.5, 1.25]), **kwargs)
        for action in (np.array([0.5, 1.25], dtype=np.longdouble), np.array([0.5, 1.25], dtype=np.float16),
                       np.array([0.5, 1.25]).view(_Tagged), np.longdouble(0.5) * np.ones(2) + np.array([0.0, 0.75])):  # fmt: skip
            converted, converted_reward = first_step(action, **kwargs)
            assert np.array_equal(converted, observation) and converted_reward == reward and np.isfinite(converted).all()
    assert check_real_array("a", np.array([1, 2], dtype=np.longdouble), (2,)).dtype == np.float64
