"""Benchmark (not a test): the whole user path of one run against the master's stepping,
and `eha-cosim check scenarios/` serial against `--jobs 2`.

    python bench/run_overhead.py                           # 15 s inertia chirp, plots on
    python bench/run_overhead.py --baseline DIR            # another checkout, side by side
    #   e.g. DIR from: git archive ca2302b | tar -x -C DIR; cp fmus/*.fmu DIR/fmus/
    python bench/run_overhead.py --check                   # also check scenarios/ (cold)
    python bench/run_overhead.py --scenario scenarios/step_inertia.yaml --repeats 5

"Whole run" is the wall time of a fresh `python -m eha_cosim.cli run S -q` process, from
its start to its exit (imports, loading, the master, metrics, result files, plots);
"master" is the master's own stepping as the run records it (`master_wall_time` in
summary.json). Overhead = whole - master: the part of the run that is not the
co-simulation, the one issue 14 bounds (<= 0.6 s for the 15 s chirp with plots).
"CPU" is the processor time of the run's process and its plot child (user + system):
on a loaded machine the wall times measure the other users' jobs as much as ours, the
CPU time much less. Work done while the master steps (the writers' imports) shows as
less overhead on an idle machine and as a longer master on a loaded one: read the whole
run and the CPU time as well.

Candidates (this checkout and `--baseline`) run interleaved, repetition by repetition,
so that they meet the same load: the machine is shared, absolute times vary by several
times with the other users' jobs, ratios side by side much less. The minimum over the
repetitions is reported (the least disturbed run), with the median beside it.

`--check` runs `eha-cosim check scenarios/ -q` serially and with `--jobs 2`, cold: every
scenario run in full (there is no result cache), FMUs already built.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def one_run(checkout: Path, scenario: str, out: Path, plots: bool) -> tuple[float, float, float]:
    """(whole wall, master wall, CPU seconds of the process and its plot child) of one
    fresh process running ``scenario``."""
    argv = [sys.executable, "-m", "eha_cosim.cli", "run", scenario, "-q", "--out", str(out)]
    if not plots:
        argv.append("--no-plots")
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    c0 = _children_cpu()
    t0 = time.perf_counter()
    p = subprocess.run(argv, cwd=checkout, env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    cpu = _children_cpu() - c0
    if p.returncode != 0:
        raise SystemExit(f"{checkout}: run failed ({p.returncode}): {p.stderr[-800:]}")
    s = json.loads((out / "summary.json").read_text())
    return wall, float(s["master_wall_time"]), cpu


def _knows_jobs(checkout: Path) -> bool:
    return '"--jobs"' in (checkout / "eha_cosim" / "runner" / "cli.py").read_text()


def check_wall(checkout: Path, jobs: int) -> float:
    argv = [sys.executable, "-m", "eha_cosim.cli", "check", "scenarios", "-q"]
    if jobs > 1:
        argv += ["--jobs", str(jobs)]
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    t0 = time.perf_counter()
    p = subprocess.run(argv, cwd=checkout, env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        print(f"  (check exited {p.returncode}: {p.stdout.strip().splitlines()[-1:]})")
    return wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--scenario",
        default="scenarios/chirp_inertia.yaml",
        help="scenario, relative to each checkout (default the 15 s chirp)",
    )
    ap.add_argument("--repeats", type=int, default=3, help="interleaved repetitions (default 3)")
    ap.add_argument(
        "--baseline",
        default=None,
        metavar="DIR",
        help="another checkout (with its fmus/ built) to run side by side",
    )
    ap.add_argument("--no-plots", action="store_true", help="runs without the PNG plots")
    ap.add_argument(
        "--check",
        action="store_true",
        help="also time 'eha-cosim check scenarios/' serially and with --jobs 2",
    )
    args = ap.parse_args(argv)
    candidates = [("this checkout", HERE)]
    if args.baseline:
        candidates.append(("baseline", Path(args.baseline).resolve()))
    print(
        f"load average before: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs "
        "(a shared machine: read the ratios, not the absolute times)"
    )
    times: dict[str, list[tuple[float, float, float]]] = {n: [] for n, _ in candidates}
    with tempfile.TemporaryDirectory(prefix="eha_bench_") as tmp:
        for r in range(args.repeats):
            for name, path in candidates:
                out = Path(tmp) / f"{name.replace(' ', '_')}_{r}"
                times[name].append(one_run(path, args.scenario, out, not args.no_plots))
    print(
        f"\n{args.scenario}, plots {'off' if args.no_plots else 'on'}, "
        f"{args.repeats} interleaved repetitions (min / median):"
    )
    print(
        f"  {'':16s} {'whole run [s]':>15s} {'master [s]':>13s} {'overhead [s]':>16s} "
        f"{'whole/master':>13s} {'CPU [s]':>13s}"
    )
    for name, _ in candidates:
        w = [a for a, _, _ in times[name]]
        m = [b for _, b, _ in times[name]]
        o = [a - b for a, b, _ in times[name]]
        c = [x for _, _, x in times[name]]
        print(
            f"  {name:16s} {min(w):6.2f} / {statistics.median(w):5.2f}  "
            f"{min(m):5.2f} / {statistics.median(m):5.2f}  "
            f"{min(o):6.3f} / {statistics.median(o):6.3f}  "
            f"{min(x / y for x, y, _ in times[name]):12.2f}x  "
            f"{min(c):5.2f} / {statistics.median(c):5.2f}"
        )
    if len(candidates) == 2:
        (n0, _), (n1, _) = candidates
        for what, f in (
            ("whole run", lambda r: r[0]),
            ("overhead", lambda r: r[0] - r[1]),
            ("CPU", lambda r: r[2]),
        ):
            a = min(f(r) for r in times[n0])
            b = min(f(r) for r in times[n1])
            print(f"  {what}, this checkout / baseline: {a / b:.2f}")
    if args.check:
        print("\neha-cosim check scenarios/ (cold: every scenario run in full):")
        for name, path in candidates:
            serial = check_wall(path, 1)
            parallel = check_wall(path, 2) if _knows_jobs(path) else float("nan")
            print(
                f"  {name:16s} serial {serial:6.1f} s   --jobs 2 {parallel:6.1f} s   "
                f"ratio {serial / parallel:.2f}"
            )
    print(f"\nload average after: {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
