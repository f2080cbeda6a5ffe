"""Errors with a meaning for the user, and the exit codes they map to.

Exit codes everywhere: 0 success, 2 bad input, 3 a solve without a verified plan, 1 a bug;
130 and 143 interrupted by SIGINT and SIGTERM (128 + the signal's number, ``planner.interrupts``).
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_BUG = 1
EXIT_BAD_INPUT = 2
EXIT_UNVERIFIED = 3
EXIT_SIGINT = 130
EXIT_SIGTERM = 143


def one_line(text: str) -> str:
    """``text`` with its line breaks and other unprintable characters escaped (``\\n``,
    ``\\x00``, ``\\u202e``): an error quoting a key or a name from the input stays one line."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class PlannerError(Exception):
    """Base class of the errors the CLI reports in one line."""

    exit_code = EXIT_BUG


class InputError(PlannerError):
    """Bad input: a case file, URDF, name or option. Reported as ``file: field: message``."""

    exit_code = EXIT_BAD_INPUT

    def __init__(self, message: str, *, file: str | None = None, field: str | None = None):
        self.file = file
        self.field = field
        self.message = message
        super().__init__(self.__str__())

    def __str__(self) -> str:
        parts = [p for p in (self.file, self.field) if p]
        return one_line(": ".join([*parts, self.message]))

    def at(self, *, file: str | None = None, field: str | None = None) -> InputError:
        """The same error, located (keeps a location already set)."""
        return type(self)(self.message, file=self.file or file, field=self.field or field)


class ModelError(InputError):
    """A model the planner cannot represent faithfully (unsupported joint, bad URDF, ...)."""


class StructureError(InputError):
    """A change to a built problem that needs a new NLP (a term that was zero at build, joint
    goal <-> operational goal, fixed <-> free time, the model, the grid): build again."""


class PlannerWarning(UserWarning):
    """Something the user should know that does not stop the work (a URDF joint without
    limits): the command line shows it as one ``planner: warning:`` line."""
