"""One exception hierarchy, so that callers (and the CLI's exit codes) can tell failures apart."""

from __future__ import annotations

__all__ = ["TourplanError", "InputError", "InfeasibleError", "SolverError"]


class TourplanError(Exception):
    """Base of every error tourplan raises on purpose."""


class InputError(TourplanError, ValueError):
    """Bad input: names the file, line and column where it is known (CLI exit code 2)."""

    def __init__(
        self,
        problem: str,
        *,
        file: str | None = None,
        line: int | None = None,
        column: str | None = None,
    ) -> None:
        self.problem = problem
        self.file = file
        self.line = line
        self.column = column
        super().__init__(str(self))

    def located(
        self, *, file: str | None = None, line: int | None = None, column: str | None = None
    ) -> InputError:
        """The same problem with its location filled in where it was unknown."""
        return InputError(
            self.problem,
            file=self.file or file,
            line=self.line if self.line is not None else line,
            column=self.column or column,
        )

    def __str__(self) -> str:
        where = []
        if self.file:
            where.append(self.file)
        if self.line is not None:
            where.append(f"line {self.line}")
        if self.column:
            where.append(f"column {self.column!r}")
        return (", ".join(where) + ": " if where else "") + self.problem


class InfeasibleError(TourplanError):
    """The mission cannot be done as asked (CLI exit code 3): says which target or vehicle,
    and why."""


class SolverError(TourplanError):
    """A solver failed for a reason outside the input (CLI exit code 1)."""
