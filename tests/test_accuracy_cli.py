"""`python -m analysis accuracy`: bad input gives one clear line and exit 2, before any run."""
import pytest

from analysis.__main__ import main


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

