"""The `tourplan` command's entry point.

Ctrl-C must give one line and exit 130 from the first instant, also while the numerical
libraries are still being imported (seconds on a cold machine): a handler that exits at once
is installed before anything heavy is imported, and the CLI's own handling (which writes
nothing half-done) takes over once it runs.
"""

from __future__ import annotations

import os
import signal
import sys

__all__ = ["run"]

_EXIT_INTERRUPTED = 130


def _interrupted_while_starting(signum: int, frame: object) -> None:
    sys.stderr.write("tourplan: interrupted; nothing was written\n")
    sys.stderr.flush()
    os._exit(_EXIT_INTERRUPTED)


def run() -> None:
    """Start the command line with Ctrl-C handled from the start."""
    signal.signal(signal.SIGINT, _interrupted_while_starting)
    from .cli import main

    signal.signal(signal.SIGINT, signal.default_int_handler)
    sys.exit(main())
