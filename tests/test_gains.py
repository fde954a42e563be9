"""Gain validation names the field, the value and the range; presets hold the paper's tables."""

import math

import pytest

from gcs.control import PAPER_CASE1, PAPER_CASE2, AxisGains, GainError


def test_presets_are_tables_3_and_4():
    assert PAPER_CASE1.depth.b_p == 70 and math.isinf(PAPER_CASE1.depth.d_p)
    assert PAPER_CASE1.yaw.b_d == 1.5
    assert PAPER_CASE2.depth.to_json() == {
        "b_p": 20.0, "d_p": 0.05, "mu_p": 0.1, "b_d": 13.0, "d_d": 0.25, "mu_d": 0.2,
        "k_i": 0.0, "i_limit": 0.0,
    }
    # docs/paper.md §3: Table 4's yaw d values are degrees
    assert PAPER_CASE2.yaw.d_p == pytest.approx(0.09983, abs=1e-5)
    assert PAPER_CASE2.yaw.d_d == pytest.approx(0.24993, abs=1e-5)


@pytest.mark.parametrize(
    "field,value,allowed",
    [("mu_p", 1.5, "[0, 1]"), ("mu_d", -0.1, "[0, 1]"), ("b_p", 0.0, "[0.001, 10000]"),
     ("d_p", -1.0, "[0.0001, 1000] (null for inf)"), ("b_d", math.nan, "[0.001, 10000]"),
     ("k_i", -2.0, "[0, 10000]"),
     # beyond any thrust, under any resolution, a linear region no sensor resolves, a boolean
     ("b_p", 1e308, "[0.001, 10000]"), ("b_d", 1e-320, "[0.001, 10000]"),
     ("d_d", 1e-9, "[0.0001, 1000] (null for inf)"), ("mu_p", True, "[0, 1]")],
)
def test_bad_gain_names_field_value_and_range(field, value, allowed):
    good = PAPER_CASE2.depth.to_json()
    good[field] = value
    with pytest.raises(GainError) as info:
        AxisGains.from_json(good)
    msg = str(info.value)
    assert field in msg and str(value) in msg and allowed in msg
    assert info.value.field == field


def test_null_d_round_trips_as_infinity():
    g = AxisGains.from_json(PAPER_CASE1.yaw.to_json())
    assert g == PAPER_CASE1.yaw
    assert PAPER_CASE1.yaw.to_json()["d_p"] is None
