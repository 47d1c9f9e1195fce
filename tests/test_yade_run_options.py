"""yade_scripts/run_options.py: defaults and validation (no YADE)."""
import pytest

import run_options as ro



def parse(tmp_path, *args):
    return ro.parse([*args, "--out", str(tmp_path / "x.h5")])


def test_defaults_match_the_hard_program(tmp_path):
    ns = parse(tmp_path)
    assert (ns.theta, ns.theta_start, ns.t_start, ns.e, ns.k, ns.dt_divisor) == (14.5, 30, 10, 0.9, 2e6, 70)
    assert (ns.layers, ns.lx, ns.lz, ns.seed) == (12, 10, 10, 1)
    assert (ns.t_avg_start, ns.t_end, ns.dt_series, ns.dt_snapshot, ns.checkpoint_every) == (100, 600, 0.5, 0.1, 10)
    assert not ns.overwrite and not ns.resume


BAD = [
    (["--k", "0"], "--k"), (["--k", "-2e6"], "--k"), (["--k", "nan"], "--k"),
    (["--e", "0"], "--e"), (["--e", "1.01"], "--e"),
    (["--theta", "90"], "--theta"), (["--theta", "-0.5"], "--theta"), (["--theta-start", "95"], "--theta-start"),
    (["--dt-divisor", "4.9"], "--dt-divisor"),
    (["--t-avg-start", "700"], "out of order"), (["--t-start", "200"], "out of order"),
    (["--t-start", "-1"], "out of order"), (["--dt-snapshot", "0"], "--dt-snapshot"),
    (["--layers", "0"], "--layers"), (["--theta", "abc"], "invalid float"),
]


@pytest.mark.parametrize("args,word", BAD)
def test_bad_values_are_rejected(tmp_path, args, word):
    with pytest.raises(ro.OptionError, match=word.replace("-", r"\-") if word.startswith("--") else word):
        parse(tmp_path, *args)


def test_boundary_values_are_accepted(tmp_path):
    parse(tmp_path, "--e", "1", "--theta", "0", "--dt-divisor", "5", "--t-start", "0", "--t-avg-start", "0")


def test_out_rules(tmp_path):
    existing = tmp_path / "x.h5"
    existing.write_bytes(b"x")
    with pytest.raises(ro.OptionError, match="exists"):
        ro.parse(["--out", str(existing)])
    assert ro.parse(["--out", str(existing), "--overwrite"]).overwrite
    with pytest.raises(ro.OptionError, match="does not exist"):
        ro.parse(["--out", str(tmp_path / "no" / "x.h5")])
    with pytest.raises(ro.OptionError, match="no run file"):
        ro.parse(["--out", str(tmp_path / "y.h5"), "--resume"])
    with pytest.raises(ro.OptionError, match="exclude"):
        ro.parse(["--out", str(existing), "--resume", "--overwrite"])
    with pytest.raises(ro.OptionError, match="required"):
        ro.parse([])


def test_table_argv_roundtrip(tmp_path):
    argv = ro.table_argv({"theta": 12.5, "k": 2e4, "t_avg_start": 11.0, "overwrite": True,
                          "out": str(tmp_path / "t.h5"), "description": "x", "!OMP_NUM_THREADS": 2})
    ns = ro.parse(argv)
    assert (ns.theta, ns.k, ns.t_avg_start, ns.overwrite) == (12.5, 2e4, 11.0, True)
