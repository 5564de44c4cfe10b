"""The optimal-control baseline: the paper's minimum-time exploration problem, solved directly.

A reference for the planner: the problem as the paper poses it (unicycle vehicles, the
information about every target summed over vehicles, t_f minimised subject to I_j(t_f) >=
required_j), transcribed by direct multiple shooting (`transcription`), solved by IPOPT from
several starts (`starts`, `solve`) and judged by `tourplan.verify` alone. Settings are one
`BaselineParams`; the plan's `solver` is a `BaselineStats`. CasADi is reached through
`tourplan.nlp` only.
"""

from .compare import Comparison, compare, warm_start_plan
from .model import REGULARISATION
from .params import BaselineParams
from .propositions import turning
from .solve import solve_baseline
from .starts import candidate_orders, guess_paths
from .stats import BaselineStats, SolveRecord, StartRecord
from .visits import visiting_orders

__all__ = [
    "REGULARISATION",
    "BaselineParams",
    "BaselineStats",
    "SolveRecord",
    "StartRecord",
    "Comparison",
    "solve_baseline",
    "compare",
    "warm_start_plan",
    "candidate_orders",
    "guess_paths",
    "turning",
    "visiting_orders",
]
