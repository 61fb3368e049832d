"""``eha-cosim run`` and ``eha-cosim check`` (registered by :func:`register`).

    eha-cosim run SCENARIO.yaml|ARCHIVE.ssp [--out DIR] [--monolithic] [--set FMU.var=VALUE ...]
        [--parameters P.yaml] [--stop-time T] [--step H] [--algorithm NAME] [--record A.y,B.z]
    eha-cosim check [PATHS ...]          # files or directories, default scenarios/

``run`` writes ``DIR/`` (default ``<project>/out/<scenario>/<mode>/``, mode ``cosim``,
``monolithic`` or ``ssp``: the three never share a folder), prints the checks and exits
with :data:`RUN_EXIT_CODES`.  ``check`` runs every scenario's checks and exits 1 on any
failure: a failed check, an incomplete run, a scenario that cannot be loaded, or a check
declared ``known_miss`` that passes (a strict xfail) or lands further outside its limits
than the value it was declared with plus its margin; a ``known_miss`` check that fails
is fine.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

from ..errors import InputError
from .collect import estimated_cost, find_scenarios
from .formatting import format_checks

__all__ = ["register", "cmd_run", "cmd_check", "RUN_EXIT_CODES", "format_timing"]

#: ``eha-cosim run``'s exit codes
RUN_EXIT_CODES = {
    0: "the run is complete (failed checks too, unless --strict)",
    1: "bad input (an 'error:' line names file, line and key), or the run is incomplete "
    "(diverged, an FMU error), or with --strict a check is not acceptable",
    130: "interrupted (Ctrl-C); 143: terminated (SIGTERM); no partial file is left",
}


# ---------------------------------------------------------------------------------------
# commands


def _progress(label: str, quiet: bool):
    if quiet:
        return None
    from .progress import ProgressBar

    return ProgressBar(label)


def format_timing(summary) -> str:
    """``0.5 s simulated; whole run 2.31 s wall; master stepping 1.02 s wall = 0.49x
    real time`` (the whole run and the master's share, each named)."""
    s = summary
    text = (
        f"{s['t_end'] or 0:g}/{s['stop_time']:g} s simulated; whole run {s['wall_time']:.2f} s wall"
    )
    mw = s.get("master_wall_time")
    if mw:
        text += f"; master stepping {mw:.2f} s wall"
        rtf = s.get("real_time_factor")
        if rtf and math.isfinite(rtf):
            text += f" = {rtf:.3g}x real time"
    return text


def cmd_run(args) -> int:
    from .core import default_out_dir, load_scenario, run_options, run_scenario

    opts = run_options(args)
    scenario = load_scenario(args.scenario)
    mode = "monolithic" if args.monolithic or scenario.system.startswith("monolithic:") else "cosim"
    out_dir = Path(args.out) if args.out else default_out_dir(scenario, mode)
    bar = _progress(Path(args.scenario).stem, args.quiet)
    if bar is not None:
        bar.start()
    try:
        out = run_scenario(
            scenario,
            out_dir,
            monolithic=args.monolithic,
            progress=bar,
            plots=not args.no_plots,
            overwrite=args.overwrite,
            mode=mode,
            **opts,
        )
    finally:
        if bar is not None:
            bar.close()
    s = out.summary
    print(
        f"{s['scenario']}: {out.status}"
        + ("" if out.complete else " (INCOMPLETE)")
        + f" — {s['settings']['system']}{' (monolithic)' if s['settings']['monolithic'] else ''}, "
        f"{s['settings']['algorithm']}, step {s['settings']['step']:g} s; " + format_timing(s)
    )
    if out.status != "ok":
        print(f"  {s.get('message')}")
    if out.checks:
        print(format_checks(out.checks, out.scenario, units=out.result.units))
        n_ok = sum(1 for c in out.checks if c.get("ok"))
        print(f"{n_ok}/{len(out.checks)} checks acceptable")
    print(f"results: {out.out_dir}/")
    if not out.complete:
        return 1
    if args.strict and out.failed_checks:
        print(f"--strict: {len(out.failed_checks)} check(s) not acceptable", file=sys.stderr)
        return 1
    return 0


def _check_one(
    path: Path, out_root: str | None, overwrite: bool, quiet: bool, parameters: dict | None = None
) -> dict:
    """Run one scenario's checks; plain data back (it may come from a worker process)."""
    from ..fmubuild.errors import BuildError
    from .core import run_scenario

    bar = _progress(path.stem, quiet)
    if bar is not None:
        bar.start()
    try:
        out = run_scenario(
            path,
            None if out_root is None else Path(out_root) / path.stem / "cosim",
            progress=bar,
            overwrite=overwrite,
            parameters=parameters,
        )
    except (InputError, BuildError) as e:
        return {"name": path.stem, "path": str(path), "error": str(e)}
    finally:
        if bar is not None:
            bar.close()
    s = out.summary
    return {
        "name": s["scenario"],
        "path": str(path),
        "error": None,
        "status": out.status,
        "complete": out.complete,
        "message": s.get("message"),
        "wall": s["wall_time"],
        "master": s.get("master_wall_time"),
        "n_bad": len(out.failed_checks),
        "n_ok": sum(1 for c in out.checks if c.get("ok")),
        "n": len(out.checks),
        "table": format_checks(
            out.checks, out.scenario, prefix=f"{s['scenario']}::", units=out.result.units
        )
        if out.checks
        else "",
    }


def cmd_check(args) -> int:
    from .core import load_parameters_file

    files = find_scenarios(args.paths)
    overrides = load_parameters_file(args.parameters) if args.parameters else None
    jobs = max(1, int(args.jobs or 1))
    t_all = time.perf_counter()
    if jobs > 1 and len(files) > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        # forked workers inherit the loaded modules; the longest scenarios start first
        # (by their macro steps), so that no long one is left running alone at the end;
        # the report keeps the file order
        order = sorted(range(len(files)), key=lambda i: -estimated_cost(files[i]))
        with ProcessPoolExecutor(min(jobs, len(files)), mp_context=mp.get_context("fork")) as ex:
            futures = {
                i: ex.submit(_check_one, files[i], args.out, args.overwrite, True, overrides)
                for i in order
            }
            outcomes = [futures[i].result() for i in range(len(files))]
    else:
        outcomes = [_check_one(p, args.out, args.overwrite, args.quiet, overrides) for p in files]
    all_rows = []
    bad = 0
    for o in outcomes:
        if o["error"] is not None:
            print(f"error: {o['error']}", file=sys.stderr)
            bad += 1
            all_rows.append((o["name"], "ERROR", 0.0, 0, 0))
            continue
        state = o["status"] if o["complete"] else f"{o['status']} (INCOMPLETE)"
        master = f", master stepping {o['master']:.1f} s" if o.get("master") else ""
        print(f"{o['name']} ({o['path']}): {state}, whole run {o['wall']:.1f} s wall{master}")
        if not o["complete"]:
            print(f"  {o['message']}")
        if o["table"]:
            print(o["table"])
        print()
        if not o["complete"] or o["n_bad"]:
            bad += 1
        all_rows.append((o["name"], o["status"], o["wall"], o["n_ok"], o["n"]))
    print(
        f"{len(files)} scenarios in {time.perf_counter() - t_all:.1f} s wall"
        + (f" ({jobs} jobs)" if jobs > 1 else "")
        + ":"
    )
    for name, st, wt, n_ok, n in all_rows:
        print(f"  {name:32s} {st:10s} {wt:6.1f} s  {n_ok}/{n} checks acceptable")
    print("all checks acceptable" if bad == 0 else f"{bad} scenario(s) with failures")
    return 0 if bad == 0 else 1


def register(subparsers) -> None:
    """Add ``run`` and ``check`` to the ``eha-cosim`` parser."""
    import argparse

    codes = "\n".join(f"  {k:3d}  {v}" for k, v in RUN_EXIT_CODES.items())
    r = subparsers.add_parser(
        "run",
        help="run one scenario (.yaml) or SSP archive (.ssp/.ssd): files, plots, checks",
        description="Run a scenario (.yaml), or import and run an SSP archive (.ssp) or system "
        "description (.ssd). Writes result.csv, result.mat, summary.json and the "
        "PNG plots into --out (default <project>/out/<scenario>/<mode>/, mode "
        "cosim, monolithic or ssp) and prints the checks.",
        epilog="exit codes:\n" + codes,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    r.add_argument("scenario", help="the scenario YAML file, or an SSP archive .ssp / .ssd")
    r.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="output directory (default <project>/out/<scenario>/<mode>/)",
    )
    r.add_argument(
        "--overwrite",
        action="store_true",
        help="write into DIR even if it holds another command's results",
    )
    r.add_argument(
        "--monolithic",
        action="store_true",
        help="run on the system FMU (ClosedLoop/OpenLoop) instead of the co-simulation",
    )
    r.add_argument(
        "--set",
        metavar="FMU.var=VALUE",
        action="append",
        default=[],
        help="override a parameter (repeatable; units allowed: 'LoadBench.J_load=0.32 kg.m2')",
    )
    r.add_argument(
        "--parameters",
        metavar="P.yaml",
        help="parameter overrides from a file ('parameters: {FMU.var: value}', e.g. "
        "the parameters.yaml of eha-cosim identify); --set wins",
    )
    r.add_argument(
        "--stop-time",
        metavar="T",
        default=None,
        help="stop time (default: the scenario's; for an SSD without one, the "
        "FMUs' DefaultExperiment)",
    )
    r.add_argument(
        "--step",
        metavar="H",
        default=None,
        help="communication step (default: the scenario's or SSD's, else the "
        "smallest DefaultExperiment stepSize of the FMUs)",
    )
    r.add_argument(
        "--algorithm",
        choices=("jacobi", "gauss-seidel", "adaptive-gauss-seidel", "iterative"),
        default=None,
        help="coupling algorithm (default: the scenario's, else gauss-seidel)",
    )
    r.add_argument(
        "--record",
        metavar="A.y,B.z",
        action="append",
        default=[],
        help="variables to record (repeatable, comma-separated; default for a "
        "small system: every output)",
    )
    r.add_argument(
        "--strict",
        action="store_true",
        help="exit 1 when a check is not acceptable (default: only an incomplete run)",
    )
    r.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_run)
    c = subparsers.add_parser("check", help="run the checks of scenarios; exit 1 on any failure")
    c.add_argument("paths", nargs="*", help="scenario files or directories (default scenarios/)")
    c.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="also write each scenario's files into DIR/<scenario>/cosim/",
    )
    c.add_argument(
        "--overwrite",
        action="store_true",
        help="write into DIR/<scenario>/cosim/ even if another command wrote there",
    )
    c.add_argument(
        "-j",
        "--jobs",
        type=int,
        default=1,
        metavar="N",
        help="run N scenarios at a time in worker processes (default 1)",
    )
    c.add_argument(
        "--parameters",
        metavar="P.yaml",
        help="parameter overrides for every scenario, from a file as for run",
    )
    c.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    c.set_defaults(func=cmd_check)
