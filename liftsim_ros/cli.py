"""The ``liftsim`` command: one sub-command per module in :mod:`liftsim_ros.commands`.

Each command module exposes ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> int``. Modules are imported lazily so that ``liftsim frequencies``
does not pay for rclpy or zenoh.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

# The matrices are small (tens of DOFs): threaded BLAS only adds contention on a 2-core machine.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from liftsim_ros.commands.argtypes import OneLineParser
from liftsim_ros.errors import LiftsimError

#: sub-command name -> module under liftsim_ros.commands, with its one-line help
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("demo", "the full ROS graph on the thesis high-rise case, recorded and summarised"),
    "run": ("run", "the live twin on wall time"),
    "simulate": ("simulate", "batch simulation faster than real time, written to a bag"),
    "replay": ("replay", "play a bag back onto the ROS graph"),
    "resim": ("resim", "re-simulate a bag's recorded inputs with new parameters"),
    "frequencies": ("frequencies", "resonance map: natural frequencies along the travel"),
    "report": ("report", "plots and a summary table from a bag"),
    "info": ("info", "what 'ros2 bag info' prints: files, size, duration, topics, counts, QoS"),
    "bench": ("bench", "benchmarks: real-time factors, recorder, real time, bridge"),
    "study": ("study", "mitigation study: lift traffic through storms, policies compared, on Dask"),
}


def build_parser() -> argparse.ArgumentParser:
    parser: argparse.ArgumentParser = OneLineParser(prog="liftsim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        try:
            mod = importlib.import_module(f"liftsim_ros.commands.{module}")
        except ModuleNotFoundError as exc:
            if exc.name != f"liftsim_ros.commands.{module}":
                raise
            p.set_defaults(_missing=True)
            continue
        mod.add_arguments(p)
    return parser


def _one_line_warnings(command: str) -> None:
    """Warnings meant for the user (a damaged bag, recovered data) as one line each on stderr,
    without Python's source-line echo."""
    import warnings

    previous = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, UserWarning) and category.__module__.startswith("liftsim_ros"):
            print(f"liftsim {command}: warning: {message}", file=sys.stderr)
        else:
            previous(message, category, filename, lineno, file, line)

    warnings.showwarning = show


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    if getattr(args, "_missing", False):
        print(f"liftsim {args.command}: not implemented yet", file=sys.stderr)
        return 2
    mod = importlib.import_module(f"liftsim_ros.commands.{args._module}")
    _one_line_warnings(args.command)
    try:
        return int(mod.run(args) or 0)
    except LiftsimError as exc:
        print(f"liftsim {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # `liftsim info BAG | head`: the reader left; not an error of ours
        # Python flushes stdout again at exit: point it at devnull so that flush cannot fail
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # what a shell reports for a writer killed by SIGPIPE (128 + 13)
    except OSError as exc:  # a path the checks could not foresee (disk full, permissions changed)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"liftsim {args.command}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"liftsim {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
