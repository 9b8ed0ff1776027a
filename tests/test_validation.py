"""The shared argument checks: bad values raise a ValueError naming the parameter."""

import numpy as np
import pytest

from wmr_gym.validation import check_number, check_range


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


@pytest.mark.parametrize("bounds", [(2.0, 1.0), (0.0, 1.0), (1.0, float("inf")), (1.0,), "ab", None])
def test_check_range_rejects_bad_bounds_by_name(bounds):
    with pytest.raises(ValueError, match="speed"):
        check_range("speed", bounds)


def test_check_range_returns_floats():
    assert check_range("speed", [1, 2]) == (1.0, 2.0)
