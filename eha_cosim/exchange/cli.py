"""``eha-cosim export-ssp`` and ``eha-cosim export-fmu`` (registered by :func:`register`).

    eha-cosim export-ssp SCENARIO.yaml OUT.ssp      # SSP 1.0 archive (SSD + FMUs + SSV)
    eha-cosim export-fmu SCENARIO.yaml OUT.fmu      # one container FMU (FMI 2.0 CS)

``eha-cosim run OUT.ssp`` (or any ``.ssd``) imports an archive (the runner dispatches
``.ssp``/``.ssd`` to :func:`eha_cosim.exchange.ssp.cmd_run_ssp`).
"""

from __future__ import annotations

import argparse

__all__ = ["register", "cmd_export_ssp", "cmd_export_fmu"]


def cmd_export_ssp(args: argparse.Namespace) -> int:
    from .ssp import export_ssp, validate_ssp

    out = export_ssp(args.scenario, args.out)
    errors = validate_ssp(out)
    if errors:
        from ..errors import InputError

        raise InputError(
            "the written archive does not validate against the SSP 1.0 schema: "
            + "; ".join(errors[:3]),
            str(out),
        )
    print(
        f"{out}: SSP 1.0 archive (SystemStructure.ssd, FMUs and parameters.ssv in resources/), "
        f"valid against fmpy's SSP schema; run it with 'eha-cosim run {out}'"
    )
    return 0


def cmd_export_fmu(args: argparse.Namespace) -> int:
    from .container import CONTAINER_TOLERANCE, export_container

    done = export_container(args.scenario, args.out, step=args.step, verify=not args.no_verify)
    out = done.path
    from fmpy.validation import validate_fmu

    problems = validate_fmu(str(out))
    if problems:
        from ..errors import InputError

        raise InputError("the written FMU does not validate: " + "; ".join(problems[:3]), str(out))
    print(
        f"{out}: container FMU (FMI 2.0 co-simulation, fmpy container_fmu), components coupled "
        f"every {done.step:g} s (Jacobi); communication steps must be multiples of it; the "
        f"scenario's input signals are inside (parameter use_external_inputs = true: the "
        f"values given to the inputs drive them instead; use_external.<input> = true: that "
        f"input alone)"
    )
    for h, name, err in done.rejected:
        print(f"  rejected {h:g} s: the container's {name} is {err:.0%} rms of its range off")
    worst = done.worst
    if not done.verified:
        print("  not checked against the scenario's run (--no-verify)")
    elif worst is None:
        print("  not checked: no output of the container moves in the scenario's run")
    else:
        print(
            f"  checked in fmpy against the scenario's run: worst rms error {worst[1]:.1%} of "
            f"its range ({worst[0]}; tolerance {CONTAINER_TOLERANCE:.0%})"
        )
    return 0


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = subparsers.add_parser(
        "export-ssp", help="write a scenario's system as an SSP archive (SSD, FMUs, SSV)"
    )
    s.add_argument("scenario", help="the scenario YAML file")
    s.add_argument("out", help="the .ssp file to write")
    s.set_defaults(func=cmd_export_ssp)
    f = subparsers.add_parser(
        "export-fmu", help="pack a scenario's coupled system into one container FMU"
    )
    f.add_argument("scenario", help="the scenario YAML file")
    f.add_argument("out", help="the .fmu file to write")
    f.add_argument(
        "--step",
        type=float,
        default=None,
        help="the container's fixed coupling step in s (default: the scenario's master step, "
        "halved until the container reproduces the scenario's run)",
    )
    f.add_argument(
        "--no-verify",
        action="store_true",
        help="write the container without running it against the scenario's run",
    )
    f.set_defaults(func=cmd_export_fmu)
