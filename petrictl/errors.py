"""One exception tree for petrictl, so callers catch by meaning.

Every error the library raises on purpose derives from :class:`PetrictlError` and carries
the exit code that the command line reports for it (DESIGN.md, "Command-line
conventions"): ``1`` a property is violated or nothing exists, ``2`` bad input or usage,
``3`` a budget was hit before an answer.
"""

from __future__ import annotations

__all__ = [
    "EXIT_BUDGET",
    "EXIT_INPUT",
    "EXIT_OK",
    "EXIT_VIOLATED",
    "BudgetExceeded",
    "FormatError",
    "InputError",
    "NetValidationError",
    "NoPath",
    "NotEnabled",
    "PetrictlError",
    "Violated",
]

EXIT_OK = 0
EXIT_VIOLATED = 1
EXIT_INPUT = 2
EXIT_BUDGET = 3


class PetrictlError(Exception):
    """Base of every error petrictl raises on purpose; ``exit_code`` is the CLI contract."""

    exit_code = EXIT_INPUT


class InputError(PetrictlError):
    """Bad input: a file, a marking, an argument. The message names the file and element."""

    exit_code = EXIT_INPUT

    def __init__(self, message: str, *, source: str | None = None, line: int | None = None):
        self.source = source
        self.line = line
        self.reason = message
        where = source or ""
        if source and line is not None:
            where = f"{source}:{line}"
        super().__init__(f"{where}: {message}" if where else message)


class FormatError(InputError):
    """A file could not be read in its format (syntax, unsupported construct, too large)."""


class NetValidationError(InputError):
    """The net is structurally invalid; ``problems`` holds one line per problem."""

    def __init__(self, problems: list[str], *, source: str | None = None):
        self.problems = list(problems)
        prefix = f"{source}: " if source else ""
        self.lines = [f"{prefix}{p}" for p in self.problems]
        super().__init__("; ".join(self.problems), source=source)


class Violated(PetrictlError):
    """A property does not hold (exit 1)."""

    exit_code = EXIT_VIOLATED


class NotEnabled(Violated):
    """A transition was fired from a marking that does not enable it."""

    def __init__(self, transition: str, missing: dict[str, int], step: int):
        self.transition = transition
        self.missing = dict(missing)
        self.step = step
        need = ", ".join(f"{p} (needs {n} more)" for p, n in missing.items())
        super().__init__(f"transition {transition} is not enabled at step {step}: missing {need}")


class NoPath(Violated):
    """No firing sequence leads from the source to the target."""


class BudgetExceeded(PetrictlError):
    """A budget (``--max-states``, ``--timeout``) was hit before an answer (exit 3)."""

    exit_code = EXIT_BUDGET

    def __init__(self, message: str, *, explored: int | None = None, partial: object = None):
        self.explored = explored
        self.partial = partial
        super().__init__(message)
