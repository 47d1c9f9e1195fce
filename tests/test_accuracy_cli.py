"""`python -m analysis accuracy`: one subcommand per registered map, each with its --help; bad
input gives one clear line and exit 2, before any run."""
import argparse
import os
import re
from pathlib import Path

import pytest

from analysis.__main__ import build_parser, main
from contract import commands
from analysis.studies.accuracy.registry import MAPS

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("argv,msg", [
    (["tc", "--init", "NOPE.h5", "--theta", "13", "-o", "{d}"], "no such file"),
    (["tc", "--init", "{f}", "--theta", "95", "-o", "{d}"], "below 90"),
    (["tc", "--init", "{f}", "--theta", "abc", "-o", "{d}"], "expected a number"),
    (["tc", "--init", "{f}", "--theta", "13", "--tc", "-1", "-o", "{d}"], "positive"),
    (["soft-dt", "--init", "{f}", "--theta", "13", "--k", "2e5", "--t-avg-start", "50", "--t-end", "20",
      "-o", "{d}"], "must be after"),
    (["soft-dt", "--init", "{f}", "--theta", "13", "--k", "nan", "-o", "{d}"], "positive finite"),
    (["soft-dt", "--init", "{f}", "--theta", "13", "--k", "2e5", "--block-calibration", "NOPE.json", "-o", "{d}"],
     "--block-calibration"),
    (["soft-dt", "--init", "{f}", "--theta", "13", "--k", "2e5", "--block-calibration", "{f}", "-o", "{d}"],
     "--block-calibration"),
    (["stiffness", "--hard", "{f}", "--soft", "NOPE.h5", "-o", "{d}"], "no such file"),
    (["stiffness", "--hard", "{f}", "--soft", "{f}", "--block-calibration", "NOPE.json", "-o", "{d}"],
     "--block-calibration"),
    (["averaging", "--init", "{f}", "--theta", "13", "-o", "{f}"], "not a directory"),
    (["binary", "--k", "0", "-o", "{d}"], "positive"),
])
def test_bad_input(tmp_path, capsys, argv, msg):
    f = tmp_path / "f.h5"
    f.write_bytes(b"")
    d = tmp_path / "maps"
    argv = [a.replace("{f}", str(f)).replace("{d}", str(d)) for a in argv]
    try:
        code = main(["accuracy"] + argv)
    except SystemExit as exc:        # argparse's own refusals
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert msg in err and "Traceback" not in err
    assert not d.exists()



def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices


def test_the_registry_is_the_cli():
    """One subcommand per registered map, in the registry's order, and nothing else."""
    accuracy = _subcommands(build_parser())["accuracy"]
    assert list(_subcommands(accuracy)) == list(MAPS)
    assert all(name == m.name and m.help and m.description for name, m in MAPS.items())


@pytest.mark.parametrize("name", list(MAPS))
def test_every_map_has_a_help(capsys, name):
    with pytest.raises(SystemExit) as exc:
        main(["accuracy", name, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: python -m analysis accuracy {name} ") and "-o OUTPUT, --output OUTPUT" in out
    assert "issue" not in out and "map 1" not in out


def test_every_map_the_workflow_and_make_accuracy_call_is_registered():
    used = set()
    for f in ("workflow/Snakefile", "tools/accuracy.sh"):
        used |= set(re.findall(r"-m analysis accuracy ([a-z-]+)", (ROOT / f).read_text()))
    assert used and used <= set(MAPS), used - set(MAPS)


def _args(argv: list[str]) -> argparse.Namespace:
    return build_parser().parse_args(["accuracy", *argv])


def test_runs_lists_each_maps_runs_without_starting_them(tmp_path):
    d, f = str(tmp_path / "maps"), str(tmp_path / "start.h5")
    runs = os.path.join(d, "runs")
    tc = MAPS["tc"].runs(_args(["tc", "--init", f, "--theta", "13", "--tc", "1e-2", "1e-4", "-o", d]))
    assert [os.path.basename(r.out) for r in tc] == ["tc_particle_0.01.h5", "tc_particle_0.0001.h5",
                                                      "tc_pair_0.01.h5", "tc_pair_0.0001.h5",
                                                      "tc_spinup_particle_0.01.h5", "tc_spinup_particle_0.001.h5"]
    assert all(r.command[0].endswith("ed_c/edchute") and r.out in r.command for r in tc)
    assert [r.continues for r in MAPS["soft-dt"].runs(_args(["soft-dt", "--init", f, "--theta", "13", "--k", "2e5",
                                                             "-o", d]))] == [True] * 6
    # on LAMMPS: its chute, and run files named for it beside YADE's
    sd = MAPS["soft-dt"].runs(_args(["soft-dt", "--init", f, "--theta", "13", "--k", "2e5", "--engine", "lammps",
                                     "--divisors", "10", "140", "-o", d]))
    assert [os.path.basename(r.out) for r in sd] == ["soft_dt_lammps_k2e5_div10.h5", "soft_dt_lammps_k2e5_div140.h5"]
    assert all(list(r.command[:2]) == commands.lammps_chute()[:2] for r in sd)
    dem = MAPS["dem-stability"].runs(_args(["dem-stability", "--init", f, "--theta", "13", "-o", d]))
    assert [(r.command[0], os.path.dirname(r.out)) for r in dem] == [("yade", runs)] * 10
    assert len(MAPS["binary"].runs(_args(["binary", "--k", "2e5", "-o", d]))) == 2 * 10
    (av,) = MAPS["averaging"].runs(_args(["averaging", "--init", f, "--theta", "13", "-o", d]))
    assert "--n-blocks" in av.command and av.command[av.command.index("--n-blocks") + 1] == "1000"
    assert MAPS["stiffness"].runs(_args(["stiffness", "--hard", f, "--soft", f, "-o", d])) == []
    assert not os.path.exists(d)
