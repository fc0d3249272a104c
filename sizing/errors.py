"""Errors the suite reports to a user, with where they come from.

Bad input (a catalog or scenario a user edited) is collected as :class:`InputIssue`
records so that every violation is reported at once, each as
``path:line: column: message``. The command turns an :class:`InputError` into exit
code 2 and a :class:`SolverError` into exit code 1.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path


def display_path(path: str | os.PathLike) -> str:
    """Path as the user would type it: relative to the working directory when inside it."""
    p = Path(path)
    try:
        return str(p.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(p)


@dataclass(frozen=True)
class InputIssue:
    """One violation in an input file.

    Args:
        path: the file.
        line: 1-based line number (the header is line 1), or None for the whole file.
        field: the column or key concerned, or None.
        message: what was expected and what was found.
    """

    path: str
    line: int | None
    field: str | None
    message: str

    def __str__(self) -> str:
        where = display_path(self.path)
        if self.line is not None:
            where += f":{self.line}"
        if self.field:
            return f"{where}: {self.field}: {self.message}"
        return f"{where}: {self.message}"


class InputError(Exception):
    """One or more problems in user input; the command exits 2."""

    def __init__(self, issues: list[InputIssue]):
        self.issues = list(issues)
        super().__init__("\n".join(str(i) for i in self.issues))


class SolverError(Exception):
    """A solver failed or a model could not be solved; the command exits 1.

    Args:
        message: what went wrong, in words.
        status: the solver's termination condition or status string.
        log_path: where the solver log was written, if anywhere.
    """

    def __init__(self, message: str, status: str = "error", log_path: str | None = None):
        self.status = status
        self.log_path = log_path
        text = f"{message} (status: {status})"
        if log_path:
            text += f"; solver log: {display_path(log_path)}"
        super().__init__(text)
