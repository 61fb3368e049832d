"""``eha-cosim identify`` and ``eha-cosim report validation``."""

from __future__ import annotations

import json
from pathlib import Path

from ..paths import current_project


def cmd_identify_measured(args):
    from ..errors import InputError
    from .recording import mapping_from_option
    from .workflow import format_report, identify_measured

    if not args.scenario:
        raise InputError(
            "--measured needs --scenario S.yaml (the experiment the recording is of)",
            key="--scenario",
        )
    names = [n for n in args.parameters.split(",") if n.strip()] if args.parameters else None
    chans = [c.strip() for c in args.channels.split(",") if c.strip()] if args.channels else None
    rep = identify_measured(
        args.scenario,
        args.measured,
        args.held_out or (),
        parameters=names,
        columns=mapping_from_option(args.columns),
        channels=chans,
        rate=args.rate,
        out_dir=args.out,
        max_evaluations=args.max_evaluations,
        jobs=args.jobs,
        plots=not args.no_plots,
    )
    print(format_report(rep))
    return 0


def cmd_identify(args):
    if args.measured or args.held_out or args.scenario:
        return cmd_identify_measured(args)
    if args.max_evaluations is None:
        args.max_evaluations = 100
    from ..eha.uncertain import select
    from .core import TARGETS, identify, thesis_parameters, write_modelica

    every = thesis_parameters()
    params = every
    if args.parameters:
        params = tuple(select(n for n in args.parameters.split(",") if n.strip()))
    start = None
    if args.start:
        start = json.loads(Path(args.start).read_text())["best"]
    res = identify(
        params=params,
        start=start,
        max_evaluations=args.max_evaluations,
        max_minutes=args.max_minutes,
        cache_path=None if args.no_cache else current_project().out / "identify" / "cache.json",
    )
    from ..paths import claim_output_dir

    out = claim_output_dir(current_project().out / "identify", "identify", overwrite=args.overwrite)
    (out / "history.json").write_text(json.dumps(res.history))
    (out / "result.json").write_text(
        json.dumps(
            {
                "start": res.start,
                "best": res.best,
                "start_cost": res.start_cost,
                "best_cost": res.best_cost,
                "start_values": res.start_values,
                "best_values": res.best_values,
                "evaluations": res.evaluations,
                "wall_time": res.wall_time,
            },
            indent=1,
        )
    )
    print(
        f"cost {res.start_cost:.4g} -> {res.best_cost:.4g} in {res.evaluations} runs, "
        f"{res.wall_time:.0f} s"
    )
    for p in every:
        print(f"  {p.name:22s} {res.start[p.name]:.4g} -> {res.best[p.name]:.4g}")
    for t in TARGETS:
        k = f"{t.scenario}::{t.check}"
        print(
            f"  {t.label:42s} thesis {t.thesis:.4g}  start {res.start_values.get(k)}  "
            f"best {res.best_values.get(k)}"
        )
    if args.write:
        keep = {p.name: res.best[p.name] for p in params}
        for p in write_modelica(keep):
            print(f"wrote {p.relative_to(current_project().root)}")
        print("rebuild the FMUs: eha-cosim build")
    return 0


def cmd_report(args):
    from ..paths import claim_output_dir
    from .report import default_out_dir, write_validation

    out = claim_output_dir(
        Path(args.out) if args.out else default_out_dir(),
        "report validation",
        overwrite=args.overwrite,
    )
    for path in write_validation(out, write_docs=args.write, progress=print):
        print(f"wrote {path}")
    return 0


def cmd_uncertain(args):
    from ..eha.uncertain import DOC, markdown_table, write_doc

    if args.write:
        path = write_doc(None if args.write is True else args.write)
        print(f"wrote {path}")
    else:
        print(markdown_table(), end="")
        print(f"(not written; --write writes {DOC})")
    return 0


def register(sub):
    p = sub.add_parser(
        "identify",
        help="fit the uncertain parameters to recordings "
        "(--scenario/--measured) or to the thesis figures",
    )
    p.add_argument("--scenario", help="on recordings: the experiment's scenario YAML")
    p.add_argument(
        "--measured",
        action="append",
        metavar="A.csv",
        help="on recordings: a recording to fit on (repeatable: fitted jointly)",
    )
    p.add_argument(
        "--held-out",
        action="append",
        metavar="B.csv[@S2.yaml]",
        help="a recording to validate on, of --scenario or of S2.yaml (repeatable)",
    )
    p.add_argument(
        "--columns",
        metavar="MAP",
        help="column and unit mapping, 'time=t_s,x=pos_mm[mm],p_a=pA[bar]' or a "
        "YAML file (default: the measured-data format time[s],x[mm],...)",
    )
    p.add_argument(
        "--channels",
        help="compared channels (default every one recorded of x, w, i, p_a, p_b, p_acc)",
    )
    p.add_argument(
        "--rate",
        type=float,
        default=1000.0,
        help="analysis grid in Hz that recordings are resampled onto (default 1000)",
    )
    p.add_argument("--out", help="output folder (default out/identify/<scenario name>/)")
    p.add_argument(
        "--jobs", type=int, default=1, help="processes for the Jacobian's simulations (default 1)"
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument(
        "--max-evaluations",
        type=int,
        default=None,
        help="simulation budget: on recordings, runs of the experiment set (default "
        "32 x (parameters + 1)); on the thesis figures, runs of 4 scenarios (~3-7 s "
        "each; default 100)",
    )
    p.add_argument("--max-minutes", type=float, default=15.0, help="wall-time budget (default 15)")
    p.add_argument(
        "--write",
        action="store_true",
        help="write the fitted parameters' values into modelica/EHA/*.mo (then eha-cosim build)",
    )
    p.add_argument(
        "--parameters",
        help="comma-separated subset of the uncertain parameters "
        "(docs/uncertain-parameters.md) to fit, e.g. "
        "Kp_w,Ki_w,Kp_i (default: all of the mode's set)",
    )
    p.add_argument(
        "--start", help="start from the 'best' of a result.json (default: the Modelica defaults)"
    )
    p.add_argument(
        "--no-cache", action="store_true", help="do not read/write out/identify/cache.json"
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="write into out/identify/ even if another command wrote there",
    )
    p.set_defaults(func=cmd_identify)
    r = sub.add_parser(
        "report",
        help="write a report: 'validation' (thesis figures vs model, "
        "by role) into out/report/validation/",
    )
    r.add_argument("what", choices=["validation"], help="the report: validation")
    r.add_argument("--out", help="output folder (default out/report/validation/)")
    r.add_argument(
        "--write",
        action="store_true",
        help="also regenerate docs/validation.md (and its plots) and the generated "
        "table of docs/modelica.md",
    )
    r.add_argument(
        "--overwrite",
        action="store_true",
        help="write into the output folder even if another command wrote there",
    )
    r.set_defaults(func=cmd_report)
    u = sub.add_parser(
        "uncertain",
        help="the uncertain parameters declared in modelica/EHA "
        "(__EHA_uncertain annotations) as a table",
    )
    u.add_argument(
        "--write",
        nargs="?",
        const=True,
        metavar="FILE",
        help="write the table (default docs/uncertain-parameters.md)",
    )
    u.set_defaults(func=cmd_uncertain)
