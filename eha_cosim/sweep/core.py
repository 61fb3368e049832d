"""Run a sweep: plan -> preflight -> engine -> log -> table, summary, plot.

    from eha_cosim.sweep import run_sweep
    out = run_sweep("scenarios/sweeps/step_inertia_mc.yaml", workers=2)    # local pool
    out = run_sweep(..., engine="dask")                    # a dask LocalCluster
    out = run_sweep(..., scheduler="tcp://host:8786")      # an existing dask cluster
    out.rows, out.stats, out.out_dir

In order:

1. the sweep YAML and its base scenario are loaded and validated (line-numbered errors);
2. the plan is made (:meth:`Sweep.plan`: every run with its parameters and key);
3. **preflight**: one very short run of the first point, in this process, so that a
   bad name (an axis that is no parameter, a metric signal the system lacks, a missing
   FMU) is an :class:`InputError` at the sweep's line before anything is distributed;
4. the output directory is opened (:class:`~eha_cosim.sweep.store.SweepStore`): runs
   already in its log are not run again;
5. the missing runs go to the engine, at most ``2 x workers`` in flight; each finished
   run is appended to the log at once, the progress bar redrawn, and the table rewritten
   every 30 s;
6. at the end — also after Ctrl-C or an error — the table (CSV, Parquet), the summary
   (``summary.json``) and the plot (``summary.png``) are written from the log.
"""

from __future__ import annotations

import collections
import dataclasses
import hashlib
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from .engines import WorkerLost, make_engine
from .schema import METRIC_PREFIX, Sweep, load_sweep
from .store import SweepStore, fixed_columns, write_table
from .task import Payload

__all__ = ["run_sweep", "SweepOutcome", "prepare", "default_out_dir", "metric_stats"]

TABLE_EVERY = 30.0


def default_out_dir(sweep: Sweep) -> Path:
    """``<project>/out/sweeps/<name>/`` (the project of the sweep's file)."""
    from ..paths import find_project

    return find_project(sweep.path).out / "sweeps" / sweep.name


@dataclass
class SweepOutcome:
    """What :func:`run_sweep` returns.

    rows:      the table, one dict per planned run (plan order); runs not done yet
               (interrupted, ``limit``) are absent
    columns:   the table's columns
    executed:  runs executed in this call; ``reused``: found done in the directory
    failed:    rows whose status is not ``ok``
    stats:     per metric column over the ok runs: n, mean, std, min, p05, p50, p95, max
    """

    sweep: Sweep
    out_dir: Path
    rows: list[dict]
    columns: list[str]
    total: int
    executed: int = 0
    reused: int = 0
    wall_time: float = 0.0
    engine: str = ""
    complete: bool = True
    startup_time: float = 0.0  # engine start (pool / cluster, payload to the workers)
    run_time: float = 0.0  # from the engine ready to the last result
    stats: dict = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.rows if r.get("status") != "ok"]

    @property
    def missing(self) -> int:
        return self.total - len(self.rows)

    @property
    def runs_per_minute(self) -> float | None:
        return 60.0 * self.executed / self.wall_time if self.executed and self.wall_time else None


# ---------------------------------------------------------------------------------------


def _scenario_for_runs(sweep: Sweep):
    """The base scenario with the sweep's metrics appended as checks (so the runner
    records their signals and validates their names)."""
    sc = sweep.scenario
    checks = list(sc.checks)
    if sweep.metrics:
        checks += [m.check for m in sweep.metrics]
    return dataclasses.replace(sc, checks=checks)


def _sha256_file(p) -> str | None:
    try:
        return hashlib.sha256(Path(p).read_bytes()).hexdigest()
    except OSError:
        return None


def prepare(sweep: Sweep) -> tuple[Payload, dict]:
    """The payload the workers get, and what the runs depend on besides their
    parameters (hashed into the manifest's fingerprint)."""
    from ..runner import build_system

    scenario = _scenario_for_runs(sweep)
    try:
        sysd = build_system(scenario)
    except InputError as e:
        raise _locate(e, sweep) from None
    payload = Payload(
        scenario,
        dict(sysd.fmus),
        fixed=sweep.parameters,
        metrics=sweep.metrics,
        scenario_checks=sweep.scenario_checks,
    )
    depends = {
        "scenario_sha256": _sha256_file(sweep.scenario_path),
        "fmus": payload.fmu_hashes,
        "metrics": sweep.definition.get("metrics"),
        "stop_time": sweep.stop_time,
        "scenario_checks": sweep.scenario_checks,
    }
    return payload, depends


def _locate(e: InputError, sweep: Sweep) -> InputError:
    """An error the runner raised about a sweep's name, at the sweep's line."""
    key = e.key or ""
    sweep_file = None if sweep.path is None else str(sweep.path)
    if e.file is None:
        for section in ("axes", "parameters"):
            if sweep.lines.get(f"{section}.{key}") is not None:
                return InputError(
                    e.message, sweep_file, sweep.lines[f"{section}.{key}"], f"{section}.{key}"
                )
    if key.startswith("checks: " + METRIC_PREFIX):
        return InputError(
            e.message, e.file, e.line, "metrics: " + key[len("checks: " + METRIC_PREFIX) :]
        )
    return e


def _preflight(sweep: Sweep, payload: Payload, first) -> dict:
    """One very short run of the first point in this process: bad names are errors at
    the sweep's line before anything is distributed.  Returns its row."""
    from ..runner import DEFAULT_STEP, run_scenario

    sc = payload.scenario
    step = sc.master.step or DEFAULT_STEP
    short = dataclasses.replace(sc, stop_time=min(sc.stop_time, sc.start_time + 20 * step))
    params = dict(payload.fixed)
    params.update(first.params if first is not None else {})
    try:
        run_scenario(
            short,
            parameters=params,
            write_files=False,
            fmu_overrides={n: p for n, p in payload_paths(payload).items()},
        )
    except InputError as e:
        raise _locate(e, sweep) from None


def payload_paths(payload: Payload) -> dict[str, Path]:
    return payload.materialize()


def metric_stats(rows: list[dict], columns: list[str]) -> dict[str, dict]:
    out = {}
    ok = [r for r in rows if r.get("status") == "ok"]
    for c in columns:
        vals = np.array(
            [
                float(r[c])
                for r in ok
                if isinstance(r.get(c), (int, float))
                and not isinstance(r.get(c), bool)
                and r.get(c) is not None
            ],
            float,
        )
        vals = vals[np.isfinite(vals)]
        if vals.size == 0:
            out[c] = {"n": 0}
            continue
        q = np.quantile(vals, [0.05, 0.5, 0.95])
        out[c] = {
            "n": int(vals.size),
            "mean": float(vals.mean()),
            "std": float(vals.std(ddof=1)) if vals.size > 1 else 0.0,
            "min": float(vals.min()),
            "p05": float(q[0]),
            "p50": float(q[1]),
            "p95": float(q[2]),
            "max": float(vals.max()),
        }
    return out


def _failure_row(run, message: str) -> dict:
    row = {"run": run.index, "key": run.key, "status": "error", "error": message}
    row.update(run.params)
    row["checks_ok"] = False
    return row


# ---------------------------------------------------------------------------------------


def run_sweep(
    sweep_or_path,
    out_dir=None,
    *,
    engine: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    restart: bool = False,
    retry_failed: bool = False,
    limit: int | None = None,
    progress: bool = True,
    plot: bool = True,
    stream=None,
    overwrite: bool = False,
) -> SweepOutcome:
    """Run a sweep (a path or a :class:`Sweep`) into ``out_dir`` (default
    ``<project>/out/sweeps/<name>/``), resuming what that directory already holds; a
    directory that holds another command's results is an error unless ``overwrite``.

    engine/workers/scheduler: see :func:`~eha_cosim.sweep.engines.make_engine`.
    restart:       discard the directory's earlier results first.
    retry_failed:  run again the runs recorded as failed.
    limit:         execute at most this many of the missing runs (then stop: the sweep
                   can be resumed later).
    progress:      draw the progress bar on ``stream`` (default stderr).
    """
    t_start = time.perf_counter()
    sweep = sweep_or_path if isinstance(sweep_or_path, Sweep) else load_sweep(sweep_or_path)
    plan = sweep.plan()
    payload, depends = prepare(sweep)
    _preflight(sweep, payload, plan[0] if plan else None)
    out = Path(out_dir) if out_dir is not None else default_out_dir(sweep)
    from ..paths import claim_output_dir

    claim_output_dir(out, f"sweep {sweep.name}", overwrite=overwrite)
    fingerprint = hashlib.sha256(
        json.dumps(depends, sort_keys=True, default=str).encode()
    ).hexdigest()
    manifest = {
        "sweep": sweep.name,
        "sweep_file": None if sweep.path is None else str(sweep.path),
        "scenario_file": str(sweep.scenario_path),
        "fingerprint": fingerprint,
        "depends": depends,
        "method": sweep.method,
        "seed": sweep.seed,
        "runs": sweep.runs,
        "total": len(plan),
        "axes": {a.name: a.describe() for a in sweep.axes},
        "parameters": sweep.parameters,
    }
    store = SweepStore(out)
    done = store.open(manifest, restart=restart)
    planned = {r.key for r in plan}
    done = {k: v for k, v in done.items() if k in planned}
    todo = [
        r for r in plan if r.key not in done or (retry_failed and done[r.key].get("status") != "ok")
    ]
    reused = len(plan) - len(todo)
    if limit is not None:
        todo = todo[: max(0, int(limit))]

    # the table's columns
    param_cols = [a.name for a in sweep.axes]
    if sweep.metrics is None:
        metric_cols = None  # from the rows (the runner's standard metrics)
    else:
        metric_cols = [m.column for m in sweep.metrics]
    check_cols = []
    if sweep.metrics:
        check_cols += [f"check:{m.name}" for m in sweep.metrics if m.has_limits]
    if sweep.scenario_checks:
        check_cols += [f"check:{c.name}" for c in sweep.scenario.checks]

    rows = dict(done)
    startup = 0.0
    t_ready = t_last = None
    bar = None
    executed = 0
    complete = False
    eng = None
    try:
        if todo:
            eng = make_engine(engine, workers, scheduler)
            t_eng = time.perf_counter()
            eng.start(payload)
            t_ready = time.perf_counter()
            startup = t_ready - t_eng
            capacity = eng.workers if eng.workers else max(1, eng.n_workers())
            if progress:
                failed0 = sum(1 for k, r in rows.items() if r.get("status") != "ok")
                bar = SweepProgressFactory(sweep.name, len(plan), len(rows), failed0, stream)
                print(
                    f"sweep {sweep.name}: {len(plan)} runs ({reused} done before, "
                    f"{len(todo)} to run) on {eng.describe()} -> {out}",
                    file=stream or sys.stderr,
                    flush=True,
                )
            pending = collections.deque((r, 0) for r in todo)
            inflight: dict[Any, tuple] = {}
            window = max(2, 2 * capacity)
            last_table = time.perf_counter()
            while pending or inflight:
                while pending and len(inflight) < window:
                    r, att = pending.popleft()
                    h = eng.submit({"index": r.index, "key": r.key, "params": r.params})
                    inflight[h] = (r, att)
                for h in eng.wait(list(inflight), 0.5):
                    r, att = inflight.pop(h)
                    try:
                        row = eng.result(h)
                    except WorkerLost as e:
                        if att < 1:
                            pending.appendleft((r, att + 1))
                            continue
                        row = _failure_row(r, f"WorkerLost: {e}")
                    except Exception as e:  # the engine could not run the task at all
                        row = _failure_row(r, f"{type(e).__name__}: {e}")
                    store.append(row)
                    rows[r.key] = row
                    executed += 1
                    t_last = time.perf_counter()
                    if bar is not None:
                        bar.update(row.get("status") != "ok")
                if bar is not None:
                    bar.draw()
                if time.perf_counter() - last_table > TABLE_EVERY:
                    _write_outputs(
                        out, sweep, plan, rows, param_cols, metric_cols, check_cols, plot=False
                    )
                    last_table = time.perf_counter()
        complete = True
    finally:
        interrupted = not complete
        if interrupted:
            # an interrupt between the log's append and `rows[...] = row` leaves a run
            # recorded only in the log: the log is the record, so the table follows it
            for k, row in store.read_log().items():
                if k in planned and k not in rows:
                    rows[k] = row
        if bar is not None:
            bar.close()
        if eng is not None:
            try:
                eng.close(cancel=interrupted)
            except Exception:
                if complete:
                    raise
        wall = time.perf_counter() - t_start
        table_rows, columns, files = _write_outputs(
            out, sweep, plan, rows, param_cols, metric_cols, check_cols, plot=plot
        )
        mcols = metric_cols if metric_cols is not None else _std_metric_columns(table_rows)
        stats = metric_stats(table_rows, mcols)
        outcome = SweepOutcome(
            sweep=sweep,
            out_dir=out,
            rows=table_rows,
            columns=columns,
            total=len(plan),
            executed=executed,
            reused=reused,
            wall_time=wall,
            engine=eng.describe() if eng else "",
            complete=len(table_rows) == len(plan),
            stats=stats,
            startup_time=startup,
            run_time=(t_last - t_ready) if t_last and t_ready else 0.0,
            files=files,
        )
        _write_summary(out, outcome, manifest, interrupted)
    return outcome


def SweepProgressFactory(label, total, done, failed, stream):
    from .progress import SweepProgress

    return SweepProgress(label, total, done, failed, stream=stream)


def _std_metric_columns(rows) -> list[str]:
    cols = []
    for r in rows:
        for k in r:
            if (
                "[" in k
                and k not in cols
                and k not in ("wall_time [s]",)
                and not k.startswith("check:")
                and "." not in k.split(" [")[0]
            ):
                cols.append(k)
    return cols


def _write_outputs(out, sweep, plan, rows, param_cols, metric_cols, check_cols, *, plot):
    table_rows = [rows[r.key] for r in plan if r.key in rows]
    for r, row in zip([r for r in plan if r.key in rows], table_rows):
        row["run"] = r.index  # the plan's numbering (an extended sweep renumbers)
    mcols = metric_cols if metric_cols is not None else _std_metric_columns(table_rows)
    columns = fixed_columns(param_cols, mcols, check_cols)
    files = write_table(out, table_rows, columns)
    if plot and table_rows:
        try:
            from .plot import write_summary_plot

            units = _metric_units(sweep, mcols)
            from ..eha import variable_units

            var_units = variable_units()
            p = write_summary_plot(
                out / "summary.png",
                table_rows,
                metrics=[(c, _label(c), units.get(c)) for c in mcols],
                axes=[
                    (a.name, var_units.get(a.name), _log_axis(a))
                    for a in (sweep.sampled_axes or sweep.grid_axes)
                ],
                sampled=bool(sweep.sampled_axes),
                title=sweep.name,
            )
            if p is not None:
                files.append(p)
        except Exception as e:  # a plot must not lose a sweep's results
            print(f"warning: summary plot not written: {e}", file=sys.stderr)
    return table_rows, columns, files


def _log_axis(a) -> bool:
    if a.sampled:
        return a.distribution in ("loguniform", "lognormal")
    v = [x for x in a.values if isinstance(x, float)]
    return len(v) > 2 and min(v) > 0 and max(v) / min(v) > 50


def _label(column: str) -> str:
    return column.split(" [")[0]


def _metric_units(sweep, columns) -> dict:
    if sweep.metrics is not None:
        return {m.column: m.unit for m in sweep.metrics}
    out = {}
    for c in columns:
        if c.endswith("]") and " [" in c:
            out[c] = c.rsplit(" [", 1)[1][:-1]
    return out


def _write_summary(out, outcome: SweepOutcome, manifest: dict, interrupted: bool) -> None:
    from ..results.atomic import atomic_write_text

    failures = [
        {"run": r["run"], "key": r["key"], "status": r.get("status"), "error": r.get("error")}
        for r in outcome.failed
    ]
    summary = {
        "sweep": outcome.sweep.name,
        "about": outcome.sweep.about,
        "sweep_file": manifest["sweep_file"],
        "scenario_file": manifest["scenario_file"],
        "method": manifest["method"],
        "seed": manifest["seed"],
        "total": outcome.total,
        "recorded": len(outcome.rows),
        "ok": len(outcome.rows) - len(outcome.failed),
        "failed": len(outcome.failed),
        "missing": outcome.missing,
        "complete": outcome.complete,
        "interrupted": interrupted,
        "executed_now": outcome.executed,
        "reused": outcome.reused,
        "engine": outcome.engine,
        "wall_time [s]": outcome.wall_time,
        "engine_startup [s]": outcome.startup_time,
        "run_time [s]": outcome.run_time,
        "runs_per_minute": outcome.runs_per_minute,
        "axes": manifest["axes"],
        "parameters": manifest["parameters"],
        "metrics": outcome.stats,
        "failures": failures[:100],
        "files": [p.name for p in outcome.files],
    }
    atomic_write_text(
        Path(out) / "summary.json",
        json.dumps(summary, indent=1, default=str, allow_nan=True) + "\n",
    )
