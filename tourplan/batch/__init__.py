"""Many missions at once on a Dask cluster: studies, parameter sweeps, Monte Carlo campaigns.

A manifest (CSV: `name,targets,vehicles` and optional `sensor,seed,time_limit,kind,iterations,
runs,replan_time_limit,replan_iterations`; `manifest`) lists the missions; each becomes one
Dask task (`tasks`) that plans (`kind=plan`) or simulates (`kind=simulate`) it. Without a
client, a `distributed.LocalCluster` is started on this machine's cores; with one (or a
scheduler address in the CLI), an existing cluster is used (`cluster`).

What travels: the client reads the missions' CSV files and ships each distinct text once; the
worker parses, plans and writes the output files into a private temporary folder, and sends
them back as bytes; the client writes them under `DIR/<name>/` with their SHA256SUMS. Workers
therefore need tourplan installed (the same version), but no access to the client's files and
no shared file system. Errors still name the client's paths, because those are the names the
texts carry (never the files' content).

Every mission is accounted for: a bad input, an infeasible mission, a crash inside the planner,
an output folder that cannot be written or a lost worker (a task that killed more workers than
the scheduler's `allowed-failures`) becomes a row with its reason, and the other missions still
finish. `DIR/results.csv` is rewritten atomically as results come in, so a batch interrupted or
crashed can be re-run with the same command: a mission whose row says ok, whose inputs and
settings are unchanged and whose output files are all intact is skipped (`resume`).
"""

from .cluster import connect
from .manifest import (
    DEFAULT_REPLAN_ITERATIONS,
    DEFAULT_REPLAN_TIME_LIMIT,
    DEFAULT_TIME_LIMIT,
    KINDS,
    MANIFEST_COLUMNS,
    BatchItem,
    parse_manifest,
    read_manifest,
)
from .results import RESULT_COLUMNS, STATUSES, BatchResult, BatchRow, results_csv
from .runner import run

__all__ = [
    "KINDS",
    "STATUSES",
    "RESULT_COLUMNS",
    "MANIFEST_COLUMNS",
    "DEFAULT_TIME_LIMIT",
    "DEFAULT_REPLAN_TIME_LIMIT",
    "DEFAULT_REPLAN_ITERATIONS",
    "BatchItem",
    "BatchRow",
    "BatchResult",
    "parse_manifest",
    "read_manifest",
    "connect",
    "run",
    "results_csv",
]
