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
from typing import TYPE_CHECKING

import numpy as np

from .. import __version__
from ..errors import InfeasibleError, InputError, SolverError, TourplanError
from ..mission import Mission, Sensor
from .summary import plan_summary, verification_table

if TYPE_CHECKING:
    from ..tours import Plan

__all__ = ["main", "EXIT_OK", "EXIT_INPUT", "EXIT_INFEASIBLE", "EXIT_UNSATISFIED"]

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_INFEASIBLE, EXIT_UNSATISFIED = 0, 1, 2, 3, 4
EXIT_INTERRUPTED = 130

Command = Callable[[argparse.Namespace], int]

_EXIT_CODES = ("exit codes: 0 success; 2 bad input (one line naming file, line and column); "
               "3 infeasible as asked (which target or vehicle, and why); 4 unsatisfied targets "
               "(verify) or an unverified baseline (files written, marked); 130 interrupted "
               "(nothing half-written); 1 internal error (TOURPLAN_DEBUG=1 for the traceback). "
               "Units: metres, seconds, radians; information in nats.")


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def _mission_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("targets", help="targets.csv ('-': standard input)")
    parser.add_argument("--vehicles", required=True, help="vehicles.csv ('-': standard input)")
    parser.add_argument("--sensor", choices=[s.value for s in Sensor], default="low-snr",
                        help="information rate model (default: low-snr)")
    _frame_arguments(parser)


# --- geographic missions (issue 17): where x, y lie on the Earth ---
def _origin(text: str) -> tuple[float, float]:
    """--origin LAT,LON in WGS84 degrees."""
    parts = text.split(",")
    try:
        lat, lon = (float(part) for part in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be LAT,LON in degrees (e.g. 51.4,3.1), got "
                                         f"{text!r}") from None
    if not (abs(lat) <= 90 and abs(lon) <= 180):
        raise argparse.ArgumentTypeError(f"latitude must be within +-90 and longitude within "
                                         f"+-180 degrees, got {text!r}")
    return lat, lon


def _frame_arguments(parser: argparse.ArgumentParser) -> None:
    frame = parser.add_mutually_exclusive_group()
    frame.add_argument("--origin", type=_origin, default=None, metavar="LAT,LON",
                       help="place a mission in metres on the Earth: x east, y north of this "
                       "point (WGS84 degrees; write --origin=-33.9,18.4 for a negative "
                       "latitude); outputs then carry lat, lon too")
    frame.add_argument("--crs", default=None, metavar="EPSG:NNNN",
                       help="read x, y in this projected CRS (e.g. EPSG:32631, UTM 31N); the "
                       "mission is planned in a local frame centred on it")


def _read_mission(args: argparse.Namespace):
    """The mission the command's arguments name, placed where --origin or --crs say."""
    from ..io import read_mission

    return read_mission(args.targets, args.vehicles, args.sensor, origin=args.origin,
                        crs=args.crs)
# --- end geographic missions ---


def _verify_command(args: argparse.Namespace) -> int:
    from ..io.readers import check_one_stdin, read_waypoints
    from ..verification import verify

    check_one_stdin(args.targets, args.vehicles, args.waypoints)
    mission = _read_mission(args)
    paths = read_waypoints(args.waypoints, mission)
    result = verify(mission, paths)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        print(verification_table(result))
        for problem in result.end_errors:
            print(f"not ok: {problem}")
    return EXIT_OK if result.ok else EXIT_UNSATISFIED


def _check_output_folder(out: str) -> None:
    """Refuse, before any work, an output folder that could not be written at the end: an
    empty name, an existing file, or a place where nothing may be created."""
    if not out.strip():
        raise InputError("--out must name a folder (it is empty)")
    path = os.path.abspath(out)
    if os.path.exists(path) and not os.path.isdir(path):
        raise InputError(f"--out {out!r} is an existing file, not a folder")
    existing = path
    while not os.path.exists(existing):
        existing = os.path.dirname(existing)
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"--out {out!r}: {existing!r} is not writable")


def _positive_float(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


# --- outputs (issue 17): --report adds plan.html (tourplan.io.report); --altitude sets the
# autopilot missions' height (tourplan.io.autopilot), written for a geolocated mission ---
def _report_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--report", action="store_true",
                        help="also write plan.html: an offline, self-contained page with the "
                        "map, a time slider, per-target hover, the vehicle table and the "
                        "solver's record")


def _altitude_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--altitude", type=float, default=None, metavar="M",
                        help="height of the autopilot missions above home, metres (default "
                        "50); they are written for a geolocated mission")


def _checked_altitude(args: argparse.Namespace) -> float:
    """--altitude, refused before any work when it is not a height > 0."""
    from ..io.autopilot import DEFAULT_ALTITUDE, check_altitude

    return DEFAULT_ALTITUDE if args.altitude is None else check_altitude(args.altitude)


def _check_geolocated(args: argparse.Namespace, mission: Mission) -> None:
    """An altitude asks for autopilot missions, which need the mission's place on the Earth."""
    from ..io.autopilot import NOT_GEOLOCATED

    if args.altitude is not None and mission.frame is None:
        raise InputError(NOT_GEOLOCATED)


def _formats(args: argparse.Namespace, plan: Plan) -> list[str]:
    from ..io.writers import default_formats

    return [*default_formats(plan), *(["html"] if args.report else [])]


def _written(args: argparse.Namespace, mission: Mission) -> str:
    """The line naming the files a plan or baseline wrote."""
    return (f"wrote {args.out}/waypoints.csv, plan.json, plan.geojson"
            + ("" if args.no_picture else ", plan.png")
            + (", plan.html" if args.report else "")
            + ("" if mission.frame is None else ", <vehicle>.plan and <vehicle>.waypoints"))
# --- end outputs ---


def _plan_command(args: argparse.Namespace) -> int:
    from contextlib import nullcontext

    from ..io import write_plan
    from ..io.readers import check_one_stdin, read_waypoints
    from ..planner import PlannerParams, plan, plan_with_confidence
    from .progress import PlanProgress

    _check_output_folder(args.out)
    altitude = _checked_altitude(args)
    if args.warm_start is not None:
        check_one_stdin(args.targets, args.vehicles, args.warm_start)
    mission = _read_mission(args)
    _check_geolocated(args, mission)
    warm_start = None if args.warm_start is None else read_waypoints(args.warm_start, mission)
    params = PlannerParams(time_limit=args.time_limit, iterations=args.iterations,
                           seed=args.seed, loiter_radius=args.loiter_radius,
                           keep_best_on_interrupt=args.keep_best, polish=not args.no_polish)
    progress = None if args.quiet else PlanProgress()
    with progress or nullcontext():
        if args.confidence is None:
            result = plan(mission, params, callbacks=progress, warm_start=warm_start)
        else:
            result = plan_with_confidence(mission, args.confidence, params, callbacks=progress,
                                          warm_start=warm_start)
    if result.solver.interrupted:
        print("tourplan: interrupted; writing the best verified plan found so far",
              file=sys.stderr)
    if not result.ok:  # the planner only returns verified plans; never write one that is not
        raise SolverError("internal: the plan did not verify; nothing was written")
    write_plan(result, args.out, formats=_formats(args, result), picture=not args.no_picture,
               altitude=altitude)
    if not args.quiet:
        print(plan_summary(result))
        print(_written(args, mission))
    return EXIT_INTERRUPTED if result.solver.interrupted else EXIT_OK


def _simulate_command(args: argparse.Namespace) -> int:
    from rich.progress import Progress

    from ..io import simulation_json, write_simulation
    from ..simulate import simulate
    from .summary import table

    _check_output_folder(args.out)
    mission = _read_mission(args)
    options = dict(runs=args.runs, seed=args.seed, replan_time_limit=args.replan_time_limit,
                   replan_iterations=args.replan_iterations, dt=args.dt,
                   closed_loop=not args.open_loop,
                   noise_model=args.noise_model, confidence=args.confidence)
    if args.quiet or args.runs == 1:
        result = simulate(mission, **options)
    else:
        with Progress(transient=True) as bar:
            task = bar.add_task("simulating", total=args.runs)
            result = simulate(mission, **options, on_run=lambda _: bar.advance(task))
    write_simulation(result, args.out, pictures=not args.no_picture)
    if not args.quiet:
        summary = simulation_json(result)
        print(table(("target", "k_true", "k_est", "pos_err", "collected", "required",
                     "satisfied"),
                    [(t["id"], t["k_true"], t["k_est"],
                      float(np.hypot(t["x_est"] - t["x_true"], t["y_est"] - t["y_true"])),
                      t["collected"], t["required"], t["satisfied"])
                     for t in summary["targets"]]))
        times = summary["mission_time"]
        print(f"{summary['runs']} run(s): success rate {100 * summary['success_rate']:.1f} %, "
              f"t_f mean {times['mean']:.6g} s, p95 {times['p95']:.6g} s "
              f"(planned {times['planned']:.6g} s)")
        print(f"wrote {args.out}/simulation.json, estimates.csv"
              + ("" if args.no_picture else ", estimates.png, paths.png, mission_times.png"))
    return EXIT_OK


def _confidence(text: str) -> float:
    value = float(text)
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"must be between 0 and 1, got {text}")
    return value


# --- batch (issue 8): tourplan batch MANIFEST --out DIR; the logic is in tourplan.batch ---
def _batch_command(args: argparse.Namespace) -> int:
    from rich.progress import Progress

    from ..batch import read_manifest, run
    from .summary import table

    _check_output_folder(args.out)
    items = read_manifest(args.manifest)
    options = dict(out=args.out, scheduler=args.scheduler, workers=args.workers,
                   time_limit=args.time_limit, replan_time_limit=args.replan_time_limit,
                   pictures=not args.no_picture)
    try:
        if args.quiet:
            result = run(items, **options)
        else:
            with Progress(transient=True) as bar:
                task = bar.add_task("missions", total=len(items))
                result = run(items, **options, on_result=lambda _: bar.advance(task))
    except KeyboardInterrupt:
        print(f"tourplan: interrupted; finished missions are in {args.out}/results.csv "
              "(run the same command again to resume)", file=sys.stderr)
        return EXIT_INTERRUPTED
    if not args.quiet:
        failed = [r for r in result.rows if not r.ok]
        if failed:
            print(table(("mission", "status", "reason"),
                        [(r.name, r.status, r.error) for r in failed]))
        counts = ", ".join(f"{n} {s}" for s, n in result.counts().items())
        print(f"{len(result.rows)} missions: {counts} ({result.skipped} already done, "
              "skipped)")
        print(f"wrote {args.out}/results.csv, summary.png and one folder per mission")
    return EXIT_OK if result.ok else EXIT_UNSATISFIED
# --- end batch ---


# --- baseline and compare; the logic is in tourplan.baseline ---
def _baseline_params(args: argparse.Namespace, *, time_limit: float | None):
    from ..baseline import BaselineParams

    return BaselineParams(starts=args.starts, nodes=args.nodes, refine=not args.no_refine,
                          cold=getattr(args, "cold", False), seed=args.seed,
                          max_iterations=args.max_iterations,
                          solve_time_limit=args.solve_time_limit, time_limit=time_limit)


def _left_of(time_limit: float | None, started: float) -> float | None:
    """What is left of the command's budget (None: no limit), at least a millisecond."""
    import time

    return None if time_limit is None else max(1e-3, time_limit - (time.perf_counter() - started))


def _baseline_command(args: argparse.Namespace) -> int:
    import time

    from ..baseline import solve_baseline, warm_start_plan
    from ..io import write_plan
    from .summary import table

    started = time.perf_counter()
    _check_output_folder(args.out)
    altitude = _checked_altitude(args)
    mission = _read_mission(args)
    _check_geolocated(args, mission)
    _baseline_params(args, time_limit=args.time_limit)  # bad settings stop here, before work
    initial = None if args.cold else warm_start_plan(
        mission, time_limit=args.planner_time_limit, iterations=args.planner_iterations,
        seed=args.seed)
    params = _baseline_params(args, time_limit=_left_of(args.time_limit, started))
    result = solve_baseline(mission, params=params, initial=initial)
    write_plan(result, args.out, formats=_formats(args, result), picture=not args.no_picture,
               altitude=altitude)
    stats = result.solver
    if not args.quiet:
        print(plan_summary(result))
        print(table(("start", "t_f s", "verified", "IPOPT runs", "iterations"),
                    [(start.label, float(start.mission_time), start.verified,
                      len(start.solves), sum(solve.iterations for solve in start.solves))
                     for start in stats.starts]))
        print(f"best start: {stats.winner}; N = {stats.final_nodes}; "
              f"wall time {stats.wall_s:.3g} s")
        print(_written(args, mission))
    if stats.warm_start_kept:
        print("tourplan: the reference did not improve on the planner (its warm start is "
              "returned)", file=sys.stderr)
    if not result.ok:
        print("tourplan: the baseline's best result does NOT verify (written anyway, marked "
              "\"verified\": false in plan.json)", file=sys.stderr)
        return EXIT_UNSATISFIED
    return EXIT_OK


def _compare_command(args: argparse.Namespace) -> int:
    import time

    from ..baseline import compare
    from ..io import atomic_directory
    from ..plotting import save_comparison_picture
    from .summary import table

    started = time.perf_counter()
    if args.out:
        _check_output_folder(args.out)
    mission = _read_mission(args)
    result = compare(mission, params=_baseline_params(args, time_limit=_left_of(
                         args.time_limit, started)),
                     planner_time_limit=args.planner_time_limit,
                     planner_iterations=args.planner_iterations)
    print(table(("method", "t_f s", "satisfied", "verified", "wall time s"), result.rows()))
    if abs(result.gap) < 5e-6:  # below the table's last digit
        print("the baseline and the planner end at the same t_f")
    else:
        print(f"the baseline is {100 * result.gap:.3g} % faster than the planner"
              if result.gap > 0 else
              f"the planner is {-100 * result.gap:.3g} % faster than the baseline")
    if args.out:
        with atomic_directory(args.out) as staging:
            (staging / "comparison.json").write_text(json.dumps({
                "planner": {"mission_time": result.planner.mission_time,
                            "verified": result.planner.ok,
                            "wall_s": result.planner_wall_time},
                "baseline": {"mission_time": result.baseline.mission_time,
                             "verified": result.baseline.ok,
                             "wall_s": result.baseline_wall_time,
                             "solver": result.baseline.solver.to_dict()},
                "gap": result.gap}, indent=2) + "\n", encoding="utf-8")
            if not args.no_picture:
                save_comparison_picture(result, str(staging / "comparison.png"))
        print(f"wrote {args.out}/comparison.json"
              + ("" if args.no_picture else ", comparison.png"))
    return EXIT_OK if result.baseline.ok and result.planner.ok else EXIT_UNSATISFIED


def _baseline_arguments(parser: argparse.ArgumentParser) -> None:
    _mission_arguments(parser)
    parser.add_argument("--nodes", type=int, default=100,
                        help="shooting intervals per vehicle (default 100; refined to twice)")
    parser.add_argument("--starts", type=int, default=3,
                        help="cold starts: the best visiting orders by a cheap estimate "
                        "(default 3)")
    parser.add_argument("--no-refine", action="store_true",
                        help="skip the second solve on the finer grid")
    parser.add_argument("--max-iterations", type=int, default=500,
                        help="IPOPT iterations per solve (default 500)")
    parser.add_argument("--solve-time-limit", type=_positive_float, default=60.0,
                        help="wall seconds per IPOPT solve (default 60): a solve that does "
                        "not converge stops there, and the next way or start is tried")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--time-limit", type=_positive_float, default=None,
                        help="seconds for the whole command (default: no limit); once spent, "
                        "the running solve ends, no new one begins and the best verified "
                        "result is returned")
    parser.add_argument("--planner-time-limit", type=_positive_float, default=10.0,
                        help="the planner's time limit in seconds, for the warm start "
                        "(default 10)")
    parser.add_argument("--planner-iterations", type=int, default=None,
                        help="the planner's fixed search budget instead of its clock")
    parser.add_argument("--no-picture", action="store_true", help="skip the picture")
# --- end baseline and compare ---


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="tourplan", description="Time-optimal exploration tours for teams of "
                     "vehicles with range-based sensors.")
    parser.add_argument("--version", action="version", version=f"tourplan {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log what happens")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    verify_parser = commands.add_parser(
        "verify", help="integrate what given paths collect about every target")
    verify_parser.add_argument("targets", help="targets.csv ('-': standard input)")
    verify_parser.add_argument("waypoints", help="waypoints.csv (vehicle,seq,x,y[,t]; "
                               "lat,lon instead of or beside x,y for a geolocated mission; "
                               "'-': standard input)")
    verify_parser.add_argument("--vehicles", required=True,
                               help="vehicles.csv ('-': standard input)")
    verify_parser.add_argument("--sensor", choices=[s.value for s in Sensor], default="low-snr")
    _frame_arguments(verify_parser)
    verify_parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    verify_parser.set_defaults(run=_verify_command)

    plan_parser = commands.add_parser("plan", help="plan verified, time-optimal tours")
    _mission_arguments(plan_parser)
    plan_parser.add_argument("--out", required=True, help="output folder")
    plan_parser.add_argument("--time-limit", type=_positive_float, default=10.0,
                             help="seconds for the whole run: the search goes on until "
                             "then and keeps its fastest verified plan; more time never "
                             "gives a worse one (default 10)")
    plan_parser.add_argument("--iterations", type=int, default=None,
                             help="a fixed search budget instead of the clock: the same "
                             "inputs and seed then give byte-identical outputs, and a "
                             "larger budget never a worse plan")
    plan_parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    plan_parser.add_argument("--loiter-radius", type=_positive_float, default=None,
                             help="loiter circle radius in metres for vehicles without a turn "
                             "radius (default: k/2 of the loitered target)")
    plan_parser.add_argument("--confidence", type=_confidence, default=None,
                             help="plan so that targets with sigma_k / sigma_pos are still "
                             "satisfied with this probability (e.g. 0.95)")
    plan_parser.add_argument("--keep-best", action="store_true",
                             help="on Ctrl-C, write the best verified plan found so far (if "
                             "there is one) instead of nothing")
    plan_parser.add_argument("--no-polish", action="store_true",
                             help="skip the polish on the information yields (IPOPT), which "
                             "re-optimises the turning points of missions up to 50 targets")
    plan_parser.add_argument("--warm-start", metavar="WAYPOINTS", default=None,
                             help="an earlier plan's waypoints.csv (e.g. of this mission before "
                             "a requirement was relaxed or a vehicle added): verified against "
                             "this mission, it is a candidate from the start, so the plan is "
                             "never slower than it; ignored, with a warning, if it no longer "
                             "satisfies the mission")
    plan_parser.add_argument("--no-picture", action="store_true", help="skip plan.png")
    _report_argument(plan_parser)
    _altitude_argument(plan_parser)
    plan_parser.add_argument("-q", "--quiet", action="store_true", help="no progress or summary")
    plan_parser.set_defaults(run=_plan_command)

    simulate_parser = commands.add_parser(
        "simulate", help="closed-loop exploration with noisy sensing and Kalman estimates")
    _mission_arguments(simulate_parser)
    simulate_parser.add_argument("--out", required=True, help="output folder")
    simulate_parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    simulate_parser.add_argument("--runs", type=int, default=1,
                                 help="Monte Carlo runs (default 1)")
    simulate_parser.add_argument("--confidence", type=_confidence, default=None,
                                 help="plan on conservative k and requirements so that every "
                                 "target holds with this probability (e.g. 0.95)")
    simulate_parser.add_argument("--open-loop", action="store_true",
                                 help="fly the first plan as it is: no steering, no re-planning")
    simulate_parser.add_argument("--noise-model", choices=["true", "estimated"], default="true",
                                 help="R_v in the filters: at the true range and k (the paper) "
                                 "or from the estimates")
    simulate_parser.add_argument("--dt", type=_positive_float, default=None,
                                 help="simulation step in seconds (default: a quarter of the "
                                 "smallest approach radius over the top speed)")
    simulate_parser.add_argument("--replan-time-limit", type=_positive_float, default=2.0,
                                 help="seconds for each (re-)plan (default 2)")
    simulate_parser.add_argument("--replan-iterations", type=int, default=200,
                                 help="search budget of each (re-)plan (default 200; keeps "
                                 "a seed reproducible)")
    simulate_parser.add_argument("--no-picture", action="store_true", help="skip the plots")
    simulate_parser.add_argument("-q", "--quiet", action="store_true",
                                 help="no progress bar or summary")
    simulate_parser.set_defaults(run=_simulate_command)

    # --- batch (issue 8) ---
    batch_parser = commands.add_parser(
        "batch", help="plan or simulate many missions on a Dask cluster (local by default)")
    batch_parser.add_argument("manifest", help="CSV: name,targets,vehicles[,sensor,seed,"
                              "time_limit,kind,iterations,runs,replan_time_limit,"
                              "replan_iterations]; paths relative to it")
    batch_parser.add_argument("--out", required=True, help="output folder (results.csv, "
                              "summary.png, one folder per mission)")
    batch_parser.add_argument("--scheduler", default=None,
                              help="address of a running Dask scheduler, e.g. "
                              "tcp://10.0.0.5:8786 (default: start a local cluster)")
    batch_parser.add_argument("--workers", type=int, default=None,
                              help="worker processes of the local cluster (default: one per "
                              "core)")
    batch_parser.add_argument("--time-limit", type=_positive_float, default=None,
                              help="seconds for each plan mission whose row gives none "
                              "(default 10)")
    batch_parser.add_argument("--replan-time-limit", type=_positive_float, default=None,
                              help="seconds for each re-plan of simulate missions whose row "
                              "gives none (default 2)")
    batch_parser.add_argument("--no-picture", action="store_true",
                              help="skip each mission's pictures (summary.png is made)")
    batch_parser.add_argument("-q", "--quiet", action="store_true",
                              help="no progress bar or summary")
    batch_parser.set_defaults(run=_batch_command)
    # --- end batch ---

    # --- baseline and compare (issue 5) ---
    baseline_parser = commands.add_parser(
        "baseline", help="the optimal-control baseline (CasADi/IPOPT), verified")
    _baseline_arguments(baseline_parser)
    baseline_parser.add_argument("--out", required=True, help="output folder")
    baseline_parser.add_argument("--cold", action="store_true",
                                 help="cold starts only (no warm start from the planner)")
    baseline_parser.add_argument("-q", "--quiet", action="store_true", help="no summary")
    _report_argument(baseline_parser)
    _altitude_argument(baseline_parser)
    baseline_parser.set_defaults(run=_baseline_command)
    compare_parser = commands.add_parser(
        "compare", help="planner and baseline side by side: t_f, satisfaction, wall time")
    _baseline_arguments(compare_parser)
    compare_parser.add_argument("--out", default=None,
                                help="folder for comparison.json and comparison.png")
    compare_parser.set_defaults(run=_compare_command)
    # --- end baseline and compare ---
    parser.epilog = _EXIT_CODES
    for command in commands.choices.values():
        command.epilog = _EXIT_CODES
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 1 internal, 2 input, 3 infeasible,
    4 unsatisfied, 130 interrupted)."""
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
    except OSError as error:  # the system refused to store the outputs (a full disk, ...)
        where = f" ({error.filename})" if error.filename else ""
        print(f"tourplan: error: could not write the outputs: {error.strerror or error}{where};"
              " nothing was written", file=sys.stderr)
        return EXIT_INTERNAL
    except Exception as error:  # an unexpected bug: one line, the traceback on request
        if os.environ.get("TOURPLAN_DEBUG"):
            traceback.print_exc()
        print(f"tourplan: internal error: {type(error).__name__}: {error} "
              "(set TOURPLAN_DEBUG=1 for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL
