"""The command line: argparse -> read -> compute -> write/print. Everything here can be done
from Python too; this module only parses, dispatches and maps errors to exit codes."""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import traceback
from collections.abc import Callable, Sequence

from . import __version__
from .errors import InfeasibleError, InputError, TourplanError
from .mission import Sensor
from .readers import read_mission, read_waypoints
from .report import verification_table
from .verify import verify

__all__ = ["main", "EXIT_OK", "EXIT_INPUT", "EXIT_INFEASIBLE", "EXIT_UNSATISFIED"]

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_INFEASIBLE, EXIT_UNSATISFIED = 0, 1, 2, 3, 4
EXIT_INTERRUPTED = 130

Command = Callable[[argparse.Namespace], int]


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def _mission_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("targets", help="targets.csv")
    parser.add_argument("--vehicles", required=True, help="vehicles.csv")
    parser.add_argument("--sensor", choices=[s.value for s in Sensor], default="low-snr",
                        help="information rate model (default: low-snr)")


def _verify_command(args: argparse.Namespace) -> int:
    mission = read_mission(args.targets, args.vehicles, args.sensor)
    paths = read_waypoints(args.waypoints, mission)
    result = verify(mission, paths)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        print(verification_table(result))
        for problem in result.end_errors:
            print(f"not ok: {problem}")
    return EXIT_OK if result.ok else EXIT_UNSATISFIED


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="tourplan", description="Time-optimal exploration tours for teams of "
                     "vehicles with range-based sensors.")
    parser.add_argument("--version", action="version", version=f"tourplan {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log what happens")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    verify_parser = commands.add_parser(
        "verify", help="integrate what given paths collect about every target")
    verify_parser.add_argument("targets", help="targets.csv")
    verify_parser.add_argument("waypoints", help="waypoints.csv (vehicle,seq,x,y[,t])")
    verify_parser.add_argument("--vehicles", required=True, help="vehicles.csv")
    verify_parser.add_argument("--sensor", choices=[s.value for s in Sensor], default="low-snr")
    verify_parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    verify_parser.set_defaults(run=_verify_command)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 1 internal, 2 input, 3 infeasible, 4 unsatisfied)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(name)s: %(message)s")
    try:
        return args.run(args)
    except InputError as error:
        print(f"tourplan: error: {error}", file=sys.stderr)
        return EXIT_INPUT
    except InfeasibleError as error:
        print(f"tourplan: infeasible: {error}", file=sys.stderr)
        return EXIT_INFEASIBLE
    except KeyboardInterrupt:
        print("tourplan: interrupted; nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except TourplanError as error:
        print(f"tourplan: error: {error}", file=sys.stderr)
        return EXIT_INTERNAL
    except Exception as error:  # an unexpected bug: one line, the traceback on request
        if os.environ.get("TOURPLAN_DEBUG"):
            traceback.print_exc()
        print(f"tourplan: internal error: {type(error).__name__}: {error} "
              "(set TOURPLAN_DEBUG=1 for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL
