"""The error budget (analysis/studies/error_budget.py): the plan meets its target in quadrature, is
the cheapest that does (brute force over every candidate), and reads the two maps by their columns."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from analysis.errors import AnalysisError
from analysis.studies import error_budget as eb

ROOT = Path(__file__).resolve().parents[1]


def averaging_map(rows) -> dict:
    cols = ["series", "sampled every [√(d/g)]", eb.TAU_COLUMN, "σ/mean of one sample [%]", eb.A_COLUMN]
    return {"map": "averaging", "columns": cols, "rows": [[n, 5.0, tau, 1.0, a] for n, tau, a in rows],
            "block_calibration": [{"theta_deg": 13.5}]}


def binary_map(cases) -> dict:
    """cases: (k, contact, divisor, diss_err, t_err)."""
    cols = ["k [mg/d]", "contact", "divisor", eb.BIAS_COLUMNS[0], eb.BIAS_COLUMNS[1]]
    return {"map": "binary_lammps", "columns": cols,
            "rows": [[k, c, f"{d:g}", de, te] for k, c, d, de, te in cases]}


AVG = eb.Averaging({"bulk v_x": 21.0, "bulk T": 33.7, "bulk ν": 9.0}, {"bulk v_x": 13.8, "bulk T": 10.4, "bulk ν": 30.0})
# t_col's error falls as ~1/divisor (the binary map's finding); 1 − e²'s is smaller
BIAS = {d: 9.4 / d for d in eb.CANDIDATE_DIVISORS}


def test_the_plan_meets_the_target_in_quadrature():
    for target in (1.0, 2.0, 5.0):
        p = eb.plan_k("2e5", BIAS, AVG, target)
        assert p.total_pct <= target + 1e-12
        assert math.isclose(p.total_pct, math.hypot(p.bias_pct, p.stat_pct))
        # the statistical error is the slowest quantity's A/√L
        assert math.isclose(p.stat_pct, max(AVG.amplitude.values()) / math.sqrt(p.window))
        assert p.window == p.n_blocks * p.block_length


def test_the_plan_is_the_cheapest_that_meets_it():
    """Brute force: every divisor and every window of whole 5-unit blocks; none that meets the
    target costs fewer steps than the plan."""
    target = 2.0
    p = eb.plan_k("2e5", BIAS, AVG, target, steady_window=100.0, n_blocks=5, min_block_tau=0.0)
    cost = p.dt_divisor * (100.0 + p.window)
    for d in eb.CANDIDATE_DIVISORS:
        for block in range(5, 2000, 5):
            window = 5 * block
            stat = max(AVG.amplitude.values()) / math.sqrt(window)
            if math.hypot(BIAS[d], stat) <= target:
                assert d * (100.0 + window) >= cost - 1e-9, (d, window, p)
                break


def test_a_tighter_target_needs_longer_windows_and_smaller_steps():
    loose, tight = eb.plan_k("2e5", BIAS, AVG, 4.0), eb.plan_k("2e5", BIAS, AVG, 1.0)
    assert tight.window > loose.window and tight.dt_divisor >= loose.dt_divisor
    # with no bias the window goes as target^-2
    none = {d: 0.0 for d in eb.CANDIDATE_DIVISORS}
    a, b = eb.window_for(AVG, 2.0), eb.window_for(AVG, 1.0)
    assert math.isclose(b[0], 4 * a[0]) and a[1] == "bulk T"
    assert eb.plan_k("2e5", none, AVG, 2.0).dt_divisor == min(eb.CANDIDATE_DIVISORS)


def test_blocks_are_at_least_the_asked_multiple_of_tau_int():
    p = eb.plan_k("2e5", BIAS, AVG, 5.0, min_block_tau=3.0)
    assert p.block_length >= 3.0 * 30.0 and p.block_length % 5 == 0


def test_no_divisor_below_the_target_is_an_error_that_names_the_biases():
    with pytest.raises(AnalysisError, match=r"k = 2e5: no divisor .* below the target 0\.01 %"):
        eb.plan_k("2e5", BIAS, AVG, 0.01)
    with pytest.raises(AnalysisError, match="must be > 0"):
        eb.plan_k("2e5", BIAS, AVG, 0.0)


def test_the_binary_map_is_read_as_the_worst_contact_and_quantity():
    m = binary_map([("2e5", "pair", 10, 0.02, -0.95), ("2e5", "base", 10, 0.23, -0.74),
                    ("2e5", "pair", 15, 0.12, -0.54), ("2e5", "base", 15, -0.60, -0.44)])
    m["rows"].append(["2e5", "base", "20", "collision failed", None])
    b = eb.read_bias(m)
    assert b == {"2e5": {10.0: 0.95, 15.0: 0.60, 20.0: math.inf}}
    with pytest.raises(AnalysisError, match="not a binary-collision map"):
        eb.read_bias({"map": "averaging"})
    with pytest.raises(AnalysisError, match="no column"):
        eb.read_bias({"map": "binary", "columns": ["k [mg/d]"], "rows": []})


def test_the_averaging_map_is_read_by_its_bulk_rows():
    m = averaging_map([("bulk v_x", 13.8, 21.0), ("bulk T", 10.4, 33.7), ("KE/N", 15.5, 99.0),
                       ("bulk Γ", None, None)])
    a = eb.read_averaging(m)
    assert a.amplitude == {"bulk v_x": 21.0, "bulk T": 33.7} and a.theta_deg == 13.5
    with pytest.raises(AnalysisError, match="no bulk quantity"):
        eb.read_averaging(averaging_map([("KE/N", 15.5, 99.0)]))


def _cli(tmp_path, avg, binary, *extra):
    a, b = tmp_path / "averaging.json", tmp_path / "binary.json"
    a.write_text(json.dumps(avg)); b.write_text(json.dumps(binary))
    out = tmp_path / "plan.json"
    r = subprocess.run([sys.executable, "-m", "analysis", "budget", "--averaging", str(a), "--binary", str(b),
                        "-o", str(out), *extra], capture_output=True, text=True, cwd=ROOT)
    return r, out


def test_cli_writes_the_plan_and_its_run_args(tmp_path):
    avg = averaging_map([("bulk v_x", 13.8, 21.0), ("bulk T", 10.4, 33.7)])
    cases = [(k, c, d, 0.1, -9.4 / d) for k in ("2e5", "2e6") for c in ("pair", "base") for d in eb.CANDIDATE_DIVISORS]
    r, out = _cli(tmp_path, avg, binary_map(cases), "--k", "2e5", "2e6", "--target", "2")
    assert r.returncode == 0, r.stderr
    plan = json.loads(out.read_text())
    assert set(plan["per_k"]) == {"2e5", "2e6"} and plan["target_pct"] == 2.0
    p = plan["per_k"]["2e5"]
    assert p["run_args"].split() == ["--dt-divisor", f"{p['dt_divisor']:g}", "--steady-window", "100", "--n-blocks",
                                     "5", "--block-length", f"{p['block_length']:g}", "--t-max",
                                     f"{100 + p['window'] + 300:g}"]
    assert "k = 2e5: divisor" in r.stdout


def test_cli_refuses_a_k_the_binary_map_lacks_in_one_line(tmp_path):
    avg = averaging_map([("bulk v_x", 13.8, 21.0)])
    r, out = _cli(tmp_path, avg, binary_map([("2e5", "pair", 10, 0.1, -0.9)]), "--k", "2e7")
    assert r.returncode == 2 and not out.exists()
    assert len(r.stderr.strip().splitlines()) == 1 and "no k = 2e7" in r.stderr, r.stderr
    r, out = _cli(tmp_path, avg, binary_map([("2e5", "pair", 10, 0.1, -0.9)]), "--k", "2e5", "--n-blocks", "1")
    assert r.returncode == 2 and "--n-blocks must be >= 2" in r.stderr
