"""The ``lwa4`` command: ``experiment`` (offline paper experiment), ``demo`` (the ROS 2 system
as separate processes, recorded and analysed), ``analyze`` (metrics and figures from bags),
``sweep`` (scenario grids on Dask), ``pfl-bench`` (the power-and-force-limiting suite) and
``validate-contact`` (the predicted contact force against simulated collisions).

Each subcommand lives in its own module, which provides ``add_arguments(parser)`` and
``run(args) -> int``; this file only wires them together.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys

from ..errors import Lwa4Error

SUBCOMMANDS = {
    "experiment": ("lwa4_posture_control.app.experiment",
                   "run the paper experiment offline (no ROS) and print its metrics"),
    "demo": ("lwa4_posture_control.app.demo",
             "run sim_arm, posture_controller, human_publisher and recorder as processes, "
             "then analyse the bags"),
    "analyze": ("lwa4_posture_control.analysis.cli",
                "metrics, comparison and figures from recorded bags"),
    "sweep": ("lwa4_posture_control.sweep.cli",
              "run a grid of offline scenarios on Dask (local or a cluster): results.parquet "
              "and safety maps"),
    "pfl-bench": ("lwa4_posture_control.pfl_bench.cli",
                  "the power-and-force-limiting benchmark suite on Dask: lap time per objective "
                  "against the oracle's best (config/pfl_bench/)"),
    "validate-contact": ("lwa4_posture_control.app.validate_contact",
                         "the predicted contact force against simulated collisions (MuJoCo): "
                         "results.parquet, figure, summary"),
}


def build_parser() -> argparse.ArgumentParser:
    # help is plain text: the docstring's reStructuredText literals (``x``) become x
    parser = argparse.ArgumentParser(prog="lwa4",
                                     description=__doc__.split("\n\n")[0].replace("``", ""))
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module_name, help_text) in SUBCOMMANDS.items():
        sub_parser = sub.add_parser(name, help=help_text, description=help_text)
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:  # a subcommand whose module is missing stays listed
            sub_parser.set_defaults(_run=None, _import_error=exc)
            continue
        module.add_arguments(sub_parser)
        sub_parser.set_defaults(_run=module.run)
    return parser


def main(argv=None) -> int:
    # SIGINT (Ctrl-C, or `kill -INT` as the tests and launchers send it) always stops a run
    # cleanly: Python raises KeyboardInterrupt only if SIGINT was not ignored when it started,
    # and a command started in the background by a non-interactive shell (a script, a CI job:
    # `lwa4 demo --live &`) inherits SIGINT ignored, so --live ran on after Ctrl-C
    signal.signal(signal.SIGINT, signal.default_int_handler)
    args = build_parser().parse_args(argv)
    if args._run is None:
        print(f"lwa4 {args.command}: not available: {args._import_error}", file=sys.stderr)
        return 2
    try:
        return int(args._run(args) or 0)
    except Lwa4Error as exc:
        print(f"lwa4 {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"lwa4 {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:   # e.g. `lwa4 experiment | head`: stop quietly
        sys.stdout = open(os.devnull, "w")
        return 141


if __name__ == "__main__":
    sys.exit(main())
