"""The eha-cosim command line: build the FMUs, run scenarios, identify, diagnose, sweep.

Every user-facing failure is printed as one clear ``error:`` line (file, line, key or
variable, and what was expected) with exit code 1; ``--debug`` shows the traceback.
The project (FMUs, scenarios, out/) is ``--project``, else the nearest folder above the
command's input file that holds ``modelica/build_fmus.mos``, else above the current
directory (:mod:`eha_cosim.paths`); never the installed package's location.
"""

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path


def _user_errors():
    """Exception types whose message is meant for the user (no traceback)."""
    from .errors import InputError
    from .fmubuild.errors import BuildError
    from .master import MasterError

    return (BuildError, InputError, MasterError)


def cmd_build(args):
    from .paths import current_project

    script = Path(args.script) if args.script else current_project().build_script
    if args.omc:
        omc = shutil.which("omc")
        if omc is None:
            print(
                "error: --omc given but no 'omc' on the PATH (OpenModelica is not installed)",
                file=sys.stderr,
            )
            return 1
        # omc resolves relative paths from its working directory: run it where the script is
        proc = subprocess.run([omc, script.name], cwd=script.resolve().parent)
        return proc.returncode
    from .fmubuild.mos import run_script

    t0 = time.perf_counter()
    results = run_script(script, force=args.force)
    built = sum(r.rebuilt for r in results)
    print(
        f"{len(results)} FMUs ({built} rebuilt, {len(results) - built} up to date) "
        f"in {time.perf_counter() - t0:.1f} s"
    )
    return 0


DESCRIPTION = (
    "eha-cosim: the co-simulation toolchain of the pump-controlled electro-hydrostatic "
    "actuator (Modelica -> FMUs -> co-simulation master -> scenarios, checks, plots)."
)
EPILOG = (
    "'eha-cosim COMMAND --help' describes a command. Results go to <project>/out/, one "
    "folder per command; nothing tracked is changed unless asked (--write, --model-dir)."
)


def make_parser(command: str | None = None):
    """The parser; with ``command`` (known to be the one on the command line) only the
    module of that command is imported: ``eha-cosim run`` does not import diagnose,
    sweep or exchange (about a second)."""
    from .version import __version__

    p = argparse.ArgumentParser(prog="eha-cosim", description=DESCRIPTION, epilog=EPILOG)
    p.add_argument(
        "--version",
        action="version",
        version=f"eha-cosim {__version__}",
        help="print the version and exit",
    )
    p.add_argument("--debug", action="store_true", help="show Python tracebacks on errors")
    p.add_argument(
        "--project",
        metavar="DIR",
        help="the project folder (default: the nearest folder above the input "
        "file, else above the current directory, that holds "
        "modelica/build_fmus.mos)",
    )
    sub = p.add_subparsers(dest="command", required=True, title="commands", metavar="COMMAND")
    b = sub.add_parser("build", help="run a .mos build script (default modelica/build_fmus.mos)")
    b.add_argument(
        "script",
        nargs="?",
        default=None,
        help="the .mos script (default: the project's modelica/build_fmus.mos)",
    )
    b.add_argument("--omc", action="store_true", help="hand the script to OpenModelica's omc")
    b.add_argument("--force", action="store_true", help="rebuild even if up to date")
    b.set_defaults(func=cmd_build)
    for register in _extra_commands(command):
        register(sub)
    return p


# Sub-commands of the other concerns: each module has ``register(subparsers)``.
COMMAND_MODULES = {
    "eha_cosim.runner.cli": ("run", "check"),
    "eha_cosim.identify.cli": ("identify", "report", "uncertain"),
    "eha_cosim.diagnose.cli": ("synth", "diagnose"),
    "eha_cosim.exchange.cli": ("export-ssp", "export-fmu"),
    "eha_cosim.sweep.cli": ("sweep",),
}


def _command_of(argv) -> str | None:
    """The command named on the command line, if it is one of COMMAND_MODULES' (the
    first word that is not an option or an option's value)."""
    known = {c for cmds in COMMAND_MODULES.values() for c in cmds} | {"build"}
    words = list(argv)
    i = 0
    while i < len(words):
        w = words[i]
        if w in ("-h", "--help", "--version"):
            return None
        if w == "--project":
            i += 2
            continue
        if w.startswith("-"):
            i += 1
            continue
        return w if w in known else None
    return None


def _extra_commands(command: str | None = None):
    import importlib

    return [
        importlib.import_module(name).register
        for name, commands in COMMAND_MODULES.items()
        if command is None or command in commands
    ]


class Terminated(KeyboardInterrupt):
    """SIGTERM, turned into an exception so that the files being written are cleaned up
    (temporary names removed, nothing renamed into place) as for Ctrl-C."""


def _on_sigterm(signum, frame):
    raise Terminated()


def _input_file(args):
    """The file a command reads, whose project it works in (None: the current directory)."""
    for attr in ("scenario", "sweep", "script"):
        v = getattr(args, attr, None)
        if isinstance(v, str) and v:
            return v
    paths = getattr(args, "paths", None)
    return paths[0] if paths else None


def main(argv=None):
    from . import paths

    words = sys.argv[1:] if argv is None else list(argv)
    parser = make_parser(_command_of(words))
    args = parser.parse_args(words)
    # every module of this command asks current_project(): --project, else the input
    # file's project
    with paths.project_of(_input_file(args), args.project):
        return _dispatch(args)


def _dispatch(args):
    import signal

    if args.command == "run" and str(args.scenario).lower().endswith((".ssp", ".ssd")):
        from .exchange.ssp import cmd_run_ssp  # an SSP archive runs through the SSP importer

        args.func = cmd_run_ssp
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread (main() called from a thread)
        previous = None
    try:
        return args.func(args) or 0
    except KeyboardInterrupt as e:
        print("terminated" if isinstance(e, Terminated) else "interrupted", file=sys.stderr)
        return 143 if isinstance(e, Terminated) else 130
    except _user_errors() as e:
        if args.debug:
            raise
        print(f"error: {e}", file=sys.stderr)
        return 1
    except OSError as e:  # a file or directory that cannot be read or written
        if args.debug:
            raise
        where = e.filename if e.filename is not None else ""
        what = e.strerror or str(e)
        print(f"error: {where}: {what}" if where else f"error: {what}", file=sys.stderr)
        return 1
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
