"""`python -m benchmarks SUITE ...`: run benchmark suites, write results.json, RESULTS.md, PNGs.

Suites: tsp, mtsp, cetsp, control, scaling, regimes, firstrun, verify, corollary, or `all`
(each with its default instances and time limits); mtspbound stores the certified lower bound
of the mtsp rows, which the report joins to every mtsp table; `report` only regenerates
RESULTS.md and the plots from results.json.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from .instances import data_dir
from .report import environment, load_results, store_suite, write_markdown, write_plots

HERE = Path(__file__).resolve().parent
DEFAULT_LIMITS = {"tsp": 10.0, "mtsp": 60.0, "cetsp": 10.0, "control": 0.5, "scaling": 10.0,
                  "regimes": 10.0, "firstrun": 5.0, "verify": 0.0, "mtspbound": 0.0,
                  "corollary": 0.0}
# The suites counted in iterations. corollary: at 200 the routing was far from converged
# (at the smallest k, t_f / LKH-3 tour: berlin52 m=3 1.028 at 200 iterations, 1.014 at
# 20,000; eil76 m=3 1.027 and 1.003; measured at 127a30d).
ITERATIONS = {"corollary": 20_000, "mtspbound": 1000}


def _say(message: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    parser.add_argument("suite", choices=["tsp", "mtsp", "mtspbound", "cetsp", "control",
                                          "scaling", "regimes", "firstrun", "verify",
                                          "corollary", "all", "report"])
    parser.add_argument("--time-limit", type=float, default=None,
                        help="seconds per instance and solver (default per suite: "
                             + ", ".join(f"{k} {v:g}" for k, v in DEFAULT_LIMITS.items()) + ")")
    parser.add_argument("--instances", default=None,
                        help="comma-separated instance names (default: the suite's set); "
                             "cetsp: `large` for the 17 instances of 492-1,000 disks; "
                             "corollary: instance:m pairs, e.g. eil51:3")
    parser.add_argument("--m", default=None, help="mtsp: comma-separated vehicle counts")
    parser.add_argument("--max-nodes", type=int, default=250,
                        help="mtsp, mtspbound: skip larger")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--count", type=int, default=20, help="control: number of missions")
    parser.add_argument("--sizes", default=None,
                        help="scaling, verify: comma-separated targets:vehicles[:layout] "
                             "(scaling), e.g. 50:1,2000:10:clustered")
    parser.add_argument("--dense", action="store_true",
                        help="verify: also time the dense integrator (up to 20,000 targets)")
    parser.add_argument("--missions", type=int, default=10,
                        help="regimes: missions per family (default 10)")
    parser.add_argument("--seeds", type=int, default=5,
                        help="regimes: seeds per mission at --time-limit (default 5)")
    parser.add_argument("--long-limit", type=float, default=60.0,
                        help="regimes: seconds of the best-of-many reference runs (default 60)")
    parser.add_argument("--best-of", type=int, default=10,
                        help="regimes: seeds of the reference runs (default 10)")
    parser.add_argument("--polish-max-targets", type=int, default=40,
                        help="regimes: polish with the optimal-control baseline up to this "
                        "many targets (0: never)")
    parser.add_argument("--polish-seconds", type=float, default=600.0,
                        help="regimes: the polish's budget per mission (no solve begins after "
                        "it, none runs longer than a quarter of it; default 600)")
    parser.add_argument("--families", default=None,
                        help="regimes: comma-separated families (default: all)")
    parser.add_argument("--before", default=None,
                        help="regimes: also plan every mission with this older commit")
    parser.add_argument("--iterations", type=int, default=None,
                        help="corollary: the planner's iteration budget per plan (default "
                        f"{ITERATIONS['corollary']}; the suite plans by iterations, not by the "
                        "clock); mtspbound: Held-Karp subgradient steps per row (default "
                        f"{ITERATIONS['mtspbound']})")
    parser.add_argument("--ratios", default=None,
                        help="corollary: comma-separated pass radius / nearest-neighbour "
                        "spacing ladder (default 0.3 down to 0.001)")
    parser.add_argument("--no-reference", action="store_true",
                        help="skip the plain OR-Tools runs in tsp and mtsp")
    parser.add_argument("--routing-commit", default=None,
                        help="use tourplan's routing as of this git commit (before/after)")
    parser.add_argument("--label", default=None,
                        help="store as SUITE@LABEL (e.g. before) instead of SUITE")
    parser.add_argument("--out", type=Path, default=HERE,
                        help="folder for results.json, RESULTS.md and the plots")
    return parser


def run(args: argparse.Namespace) -> int:
    if args.suite != "report" and not data_dir().is_dir():
        _say(f"benchmark data not found at {data_dir()} (set TOURPLAN_BENCH_DATA)")
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    results_path = args.out / "results.json"
    suites = (["tsp", "mtsp", "mtspbound", "cetsp", "control", "scaling"]
              if args.suite == "all"
              else [] if args.suite == "report" else [args.suite])
    names = args.instances.split(",") if args.instances else None
    for suite in suites:
        limit = args.time_limit if args.time_limit is not None else DEFAULT_LIMITS[suite]
        _say(f"suite {suite}: " + (f"{args.iterations or ITERATIONS[suite]} iterations per plan"
                                    if suite == "corollary"
                                    else f"{limit:g} s per instance"))
        env = environment()  # the code this suite runs is the code at its start
        rows, settings = _run_suite(suite, args, names, limit)
        key = suite if not args.label else f"{suite}@{args.label}"
        results = store_suite(results_path, key, rows, settings, env)
        _say(f"suite {suite}: {results['suites'][key]['summary']}")
    results = load_results(results_path)
    write_markdown(results, args.out / "RESULTS.md", _notes())
    write_plots(results, args.out)
    _say(f"wrote {args.out / 'RESULTS.md'}")
    return 0


def _run_suite(suite: str, args: argparse.Namespace, names: list[str] | None,
               limit: float) -> tuple[list[dict], dict]:
    if suite in ("tsp", "mtsp", "cetsp", "mtspbound"):
        from . import routing_suites as rs

        if suite == "mtspbound":
            return rs.run_mtsp_bounds(instances=names, ms=_vehicle_counts(args),
                                      max_nodes=args.max_nodes,
                                      iterations=args.iterations or ITERATIONS[suite],
                                      report=_say)
        if suite == "tsp":
            return rs.run_tsp(instances=names, time_limit=limit, seed=args.seed,
                              reference=not args.no_reference, commit=args.routing_commit,
                              report=_say)
        if suite == "mtsp":
            return rs.run_mtsp(instances=names, ms=_vehicle_counts(args), time_limit=limit,
                               seed=args.seed, reference=not args.no_reference,
                               commit=args.routing_commit, max_nodes=args.max_nodes,
                               report=_say)
        return rs.run_cetsp(instances=names, time_limit=limit, seed=args.seed,
                            commit=args.routing_commit, report=_say)
    if suite == "regimes":
        from .regimes_suite import run_regimes

        return run_regimes(missions=args.missions, seeds=args.seeds, time_limit=limit,
                           long_limit=args.long_limit, best_of=args.best_of, seed=args.seed,
                           report=_say, families=args.families.split(",") if args.families
                           else None, polish_max_targets=args.polish_max_targets,
                           polish_seconds=args.polish_seconds,
                           before=args.before)
    if suite == "corollary":
        from .corollary_suite import MISSIONS, RATIOS, run_corollary

        missions = MISSIONS
        if names:  # instance:m pairs
            missions = tuple((n.split(":")[0], int(n.split(":")[1])) for n in names)
        ratios = tuple(float(r) for r in args.ratios.split(",")) if args.ratios else RATIOS
        return run_corollary(missions=missions, ratios=ratios,
                             iterations=args.iterations or ITERATIONS[suite],
                             seed=args.seed, report=_say)
    if suite == "firstrun":
        from .first_run import run_first_run

        return run_first_run(names, time_limit=limit, seed=args.seed, report=_say)
    if suite == "control":
        from .control_suite import run_control

        return run_control(count=args.count, time_limit=limit, seed=args.seed, report=_say)
    from .scaling_suite import run_scaling

    sizes = None
    if args.sizes:
        sizes = [tuple(int(x) if x.isdigit() else x for x in item.split(":"))
                 for item in args.sizes.split(",")]
    if suite == "verify":
        from .verify_scaling import run_verify_scaling

        return run_verify_scaling(sizes=sizes, dense=args.dense, report=_say)
    return run_scaling(sizes=sizes, time_limit=limit, seed=args.seed, report=_say)


def _vehicle_counts(args: argparse.Namespace) -> list[int] | None:
    return [int(m) for m in args.m.split(",")] if args.m else None


def _notes() -> dict[str, str]:
    notes_path = HERE / "notes.md"
    notes: dict[str, str] = {}
    if notes_path.exists():
        current = None
        for line in notes_path.read_text().splitlines():
            if line.startswith("## "):
                current = line[3:].strip()
                notes[current] = ""
            elif current:
                notes[current] += line + "\n"
    return {k: v.strip() for k, v in notes.items()}


def main(argv: Sequence[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING)
    return run(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
