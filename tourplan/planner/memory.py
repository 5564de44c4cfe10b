"""Will a plan fit in memory? A mission that cannot is refused before any work (exit 3, with
what would help), rather than dying of MemoryError minutes into the run.

The estimate is from measurement (peak resident memory of whole plans in their own processes,
benchmarks/scaling_suite.py): about 250 MB of libraries and compiled code, then memory linear
in the targets on the sparse path above SPARSE_ABOVE targets (100,000 targets x 50 vehicles
peaked at 640 MB), and below it the dense cost matrices, (targets + vehicles)^2 doubles a few
times over (2,000 x 10 peaked at 543 MB). The constants round those up.
"""

from __future__ import annotations

import os

from ..errors import InfeasibleError
from ..mission import Mission
from .costs import SPARSE_ABOVE

__all__ = ["estimated_bytes", "available_bytes", "check_memory"]

BASE_BYTES = 400 * 2**20
BYTES_PER_TARGET = 8 * 2**10  # measured: about 4 KB at 100,000 targets
DENSE_COPIES = 8  # (targets + vehicles)^2 doubles: distances, shrunk costs, search copies


def estimated_bytes(mission: Mission) -> int:
    """Peak memory a plan of this mission is expected to need (an upper estimate)."""
    n, m = len(mission.targets), len(mission.vehicles)
    dense = DENSE_COPIES * 8 * (n + 2 * m) ** 2 if n <= SPARSE_ABOVE else 0
    return BASE_BYTES + BYTES_PER_TARGET * (n + m) + dense


def available_bytes() -> int | None:
    """Memory the system can still give (Linux's MemAvailable), or None where unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as stream:
            for line in stream:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, AttributeError):
        return None


def check_memory(mission: Mission) -> None:
    """InfeasibleError when the plan would need more memory than is available."""
    needed, free = estimated_bytes(mission), available_bytes()
    if free is not None and needed > free:
        raise InfeasibleError(
            f"{len(mission.targets):,} targets x {len(mission.vehicles)} vehicles would need "
            f"about {needed / 2**30:.1f} GiB of memory to plan, and {free / 2**30:.1f} GiB are "
            "available: split the area into several missions (tourplan batch plans them one "
            "after another), or plan on a machine with more memory")
