"""Command line: `python -m analysis profiles RUN.h5 -o PROF.h5` and
`python -m analysis report PROF.h5 [PROF.h5 ...] -o REPORT_DIR`."""

from __future__ import annotations

import argparse
import math
import os
import sys

from contract import steady
from contract.profile_file import SCHEMA_VERSION, ProfileFileError

from analysis.errors import AnalysisError

UNITS = ("Units are the paper's (Tripathi & Khakhar 2010, Table I): m = d = g = 1, so lengths in "
         "particle diameters d, times in √(d/g), velocities in √(gd), stresses in mg/d², heat flux "
         "in m g^{3/2} d^{-3/2}, dissipation in m g^{3/2} d^{-5/2}, k in mg/d. Files follow "
         f"docs/data-format.md (schema_version {SCHEMA_VERSION}).")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m analysis", description="bumpychute analysis. " + UNITS)
    sub = p.add_subparsers(dest="command", required=True)
    pr = sub.add_parser("profiles", help="soft run file (§2) → profile file (§3)",
                        description="Compute the §3 profile file of a soft run: strips of 0.1 d and "
                        "1 d from y = 0 to --y-top, block means and standard errors over --n-blocks "
                        "equal time blocks of [t_avg_start, t_end], /timeseries and /diffusion. " + UNITS)
    pr.add_argument("run", help="soft run file written by yade_scripts/chute.py")
    pr.add_argument("-o", "--output", required=True, help="profile file to write (HDF5)")
    pr.add_argument("--n-blocks", type=int, default=steady.DEFAULT_N_BLOCKS,
                    help=f"time blocks for the standard errors (default {steady.DEFAULT_N_BLOCKS})")
    pr.add_argument("--y-top", type=float, default=None,
                    help="top of the strips in d, an integer (default ceil(2.5·layers))")
    from analysis.studies.window.cli import add_parser as add_window
    add_window(sub)
    from analysis.studies.accuracy.cli import add_parser as add_accuracy
    add_accuracy(sub)
    from analysis.studies.error_budget import add_parser as add_budget
    add_budget(sub)
    rp = sub.add_parser("report", help="profile files → REPORT_DIR/index.html + PNG figures",
                        description="Validation report from any mix of hard, soft and continuum "
                        "profile files: Figs. 4–17 of the paper where inputs exist, each with numbers "
                        "(max and RMS relative deviation over the bulk, error-bar verdict). " + UNITS)
    rp.add_argument("profiles", nargs="+", help="profile files (§3)")
    rp.add_argument("-o", "--output", required=True, help="report directory (replaced when complete)")
    rp.add_argument("--msd-fit-window", type=float, nargs=2, default=(1.0, 5.0), metavar=("T_MIN", "T_MAX"),
                    help="lag window in √(d/g) for D_yy = ½ slope of the MSD (default 1 5)")
    rp.add_argument("--window", nargs="+", metavar="JSON", default=None,
                    help="results of `python -m analysis window` (JSON): adds the section 'Steady window in θ'")
    rp.add_argument("--basins", nargs=2, metavar=("FILE_A", "FILE_B"), default=None,
                    help="two hard or soft run/profile files at the same θ, one from the dense start "
                    "(spin_up_ke = 0) and one from the energetic start: adds the section 'Two basins' "
                    "(KE/N against t in √(d/g) of both)")
    rp.add_argument("--accuracy", nargs="+", metavar="MAP", default=None,
                    help="map files of `python -m analysis accuracy` (JSON, or directories holding them): adds "
                    "the section 'Accuracy and stability maps'")
    rp.add_argument("--thick", nargs="+", metavar="PROF", default=None,
                    help="soft profile files of thick layers (Sec. VI: H = 15 d, 20 d): adds the section "
                    "'thick layers' (profiles, the density bump near y = 10, closures at ν > 0.5)")
    rp.add_argument("--continuum-validation", nargs="+", metavar="TABLE.json", default=None,
                    help="tables of `python -m continuum.validation --json` (closures x base conditions "
                    "against hard runs: windows in theta in degrees, bulk RMS deviations in per cent, base "
                    "strip slip in sqrt(g d) and T in g d): adds the section 'Continuum from theta alone'")
    rp.add_argument("--heldout", nargs="+", metavar="HELDOUT.json", default=None,
                    help="tables of `python -m continuum heldout` (the calibrated continuum on particle profiles "
                    "left out of its calibration: pointwise RMS deviations of v_x, T, nu in per cent, given the "
                    "base and from theta alone, windows in theta in degrees): adds the section 'Calibrated "
                    "continuum, held out'; its windows are scored against the particles' window of a "
                    "--continuum-validation table at the same hold-up")
    rp.add_argument("--calibration", nargs="+", metavar="CAL.json", default=None,
                    help="calibration files of `python -m continuum calibrate` (dimensionless f1 = P/(rho_p T), "
                    "f2 = mu/(rho_p T^1/2), f3/L, f4 = kappa/(rho_p T^1/2) against nu): adds the section "
                    "'Closures measured from the particles' (the closure figure, the nearest theory, the fit)")
    rp.add_argument("--browser-check", action="store_true",
                    help="open the finished report in headless Chromium: check that every figure loads and "
                    "every local link resolves, and keep REPORT_DIR/screenshot.png of the first screen")
    # gone: Fig. 4 now shows the verdict each run records (docs/data-format.md §4.3)
    rp.add_argument("--steady-tol", default=None, help=argparse.SUPPRESS)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "window":
            from analysis.studies.window.cli import run as run_window
            return run_window(args)
        if args.command == "accuracy":
            from analysis.studies.accuracy.cli import run as run_accuracy
            return run_accuracy(args)
        if args.command == "budget":
            from analysis.studies.error_budget import main as run_budget
            return run_budget(args)
        if args.command == "profiles":
            from analysis.estimators.profiles import profiles_from_run
            from analysis.schema import read_run, write_profile

            if args.n_blocks < 2:
                raise AnalysisError("--n-blocks must be at least 2 for a standard error")
            if args.y_top is not None and not (math.isfinite(args.y_top) and args.y_top > 0
                                               and args.y_top == int(args.y_top)):
                raise AnalysisError(f"--y-top {args.y_top} must be a positive integer number of diameters")
            out_dir = os.path.dirname(os.path.abspath(args.output))
            if not os.path.isdir(out_dir):
                raise AnalysisError(f"{args.output}: {out_dir} " + ("is not a directory" if os.path.exists(out_dir)
                                                                     else "does not exist"))
            if not os.access(out_dir, os.W_OK):
                raise AnalysisError(f"{args.output}: directory {out_dir} is not writable")
            if os.path.isdir(args.output):
                raise AnalysisError(f"{args.output}: is a directory, not a profile file to write")
            if os.path.realpath(args.output) == os.path.realpath(args.run):
                raise AnalysisError(f"{args.output}: -o is the run file itself (it would be overwritten)")
            run = read_run(args.run)
            prof = profiles_from_run(run, n_blocks=args.n_blocks, y_top=args.y_top)
            write_profile(args.output, prof)
            above = prof.attrs["fraction_above_y_top"]
            if above > 0:
                print(f"analysis: warning: {above:.2%} of the sphere samples lie above y_top and are not in "
                      "any strip", file=sys.stderr)
            if not prof.attrs["complete"]:
                print(f"analysis: warning: {args.run} is not marked complete; profile written with complete = 0",
                      file=sys.stderr)
            from analysis.report.sections.steadiness import held_text
            print(f"{args.output}: {prof.attrs['n_frames']} frames, {args.n_blocks} blocks, "
                  f"surface height {prof.attrs['surface_height']:g}, contacts per volume "
                  f"{prof.attrs['contacts_per_volume_mean']:.4g}; verdict "
                  f"{prof.attrs.get('steady_verdict', 'not recorded')}, held: {held_text(prof.attrs)}")
        else:
            from analysis.report.build import build_report

            lo, hi = args.msd_fit_window
            if not (0 <= lo < hi and math.isfinite(hi)):
                raise AnalysisError(f"--msd-fit-window {lo} {hi}: need 0 ≤ T_MIN < T_MAX")
            if args.steady_tol is not None:
                raise AnalysisError("--steady-tol is no longer an option of report: Fig. 4 shows the steady "
                                    "verdict each run file records (docs/data-format.md §4.3; the tolerance "
                                    "is the run's own --steady-tol, recorded as steady_tol)")
            ids = build_report(args.profiles, args.output, (lo, hi), window=args.window, basins=args.basins,
                               accuracy=args.accuracy, thick=args.thick,
                               continuum_tables=args.continuum_validation, heldout_tables=args.heldout,
                               calibration_files=args.calibration)
            print(f"report: {os.path.join(args.output, 'index.html')} ({len(ids)} sections)")
            if args.browser_check:
                from analysis.report.browser import check_report
                c = check_report(args.output)
                print(f"report: Chromium displayed {c.images_loaded} of {c.images_total} figures; "
                      f"{len(c.broken_links)} broken local link(s); screenshot {c.screenshot or 'not written'}")
                if c.images_loaded != c.images_total or c.broken_links or not c.screenshot:
                    raise AnalysisError(f"{args.output}: the report does not display completely in a browser "
                                        f"(broken: {', '.join(c.broken_links) or 'none'})")
    except (AnalysisError, ProfileFileError) as exc:
        print(f"analysis: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"analysis: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
