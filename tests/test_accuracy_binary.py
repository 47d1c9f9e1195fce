"""The binary-collision map (analysis/accuracy_binary.py): the divisor limits from synthetic
cases, and one real YADE collision at a good and at a bad time step."""
import pytest

from analysis import accuracy_binary as b
from conftest import yade_missing


def case(div, e_err):
    return {"kind": "pair", "k": 2e5, "dt_divisor": div, "e_err": e_err, "t_err": 0.0}


def test_smallest_ok_needs_every_larger_divisor_within_the_bound():
    cases = [case(3, 20.0), case(5, 0.5), case(7, 6.0), case(10, 2.0), case(20, 0.8), case(70, 0.1)]
    assert b.smallest_ok(cases, 1.0) == 20       # 5 is good, but 7 and 10 are not
    assert b.smallest_ok(cases, 5.0) == 10
    assert b.smallest_ok([case(70, 2.0)], 1.0) is None


def test_a_failed_case_stops_the_limit():
    cases = [case(10, 0.1), {"kind": "pair", "k": 2e5, "dt_divisor": 20, "failed": "boom"}, case(70, 0.1)]
    assert b.smallest_ok(cases, 1.0) == 70


@pytest.mark.skipif(yade_missing(), reason="yade not installed")
def test_real_collisions_good_and_bad_time_step():
    good = b.one("pair", 2e5, 70.0)
    bad = b.one("pair", 2e5, 3.0)
    assert abs(b.rel(good["e_measured"], good["e_analytic"])) < 1.0
    assert abs(b.rel(bad["e_measured"], bad["e_analytic"])) > 5.0
