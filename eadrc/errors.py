"""The exceptions and warnings of the toolkit: one root, :class:`EadrcError`, for every exception it raises.

Each class also derives from the builtin exception it refines (an :class:`InputError` is a :class:`ValueError`), so
``except ValueError`` keeps working. The command line maps them to exit codes by class: :class:`InputError` and
:class:`InfeasibleSpec` are the caller's (exit code 2, one line ``eadrc: error: …``), every other exception is a
failure of the toolkit (exit code 1). Numerical fallbacks warn with an :class:`EadrcWarning`, which the command line
prints as one line ``eadrc: warning: …``.

This module imports nothing of the package (every stage may import it).

>>> import eadrc
>>> issubclass(eadrc.InputError, eadrc.EadrcError) and issubclass(eadrc.InputError, ValueError)
True
>>> issubclass(eadrc.InfeasibleSpec, eadrc.InputError)
False
"""

from __future__ import annotations

from typing import Any

__all__ = ["EadrcError", "InputError", "CliError", "InfeasibleSpec", "VerificationError", "ToolUnavailable",
           "ToolFailed", "SolverError", "InternalError", "EadrcWarning",
           "FrequencyWarning"]


class EadrcError(Exception):
    """The root of every exception the toolkit raises."""


class InputError(EadrcError, ValueError):
    """Bad input: a parameter outside its allowed range or of the wrong type.

    The message is one line that names the parameter and the allowed range. The command line reports it
    with exit code 2.
    """


class CliError(InputError):
    """A user error found by the command line itself: printed as one line, exit code 2."""


class InfeasibleSpec(EadrcError, ValueError):
    """No design meets the specification; names the binding constraint and its best reachable value.

    Not an :class:`InputError` (every value is in range; together they ask too much), but reported the same way
    by the command line: one line, exit code 2.

    Attributes
    ----------
    constraint : str
        The binding constraint's name, or ``"unknown"`` when no drop-one solve of the analysis converged to a design
        that shows one (bound and best are then nan).
    bound : float
        Its bound.
    best : float
        The best value reached for it with the other constraints imposed (nan if none).
    design : Design or None
        The design that reaches ``best``.
    """

    def __init__(self, constraint: str, bound: float, best: float, message: str, design: Any = None):
        super().__init__(message)
        self.constraint = constraint
        self.bound = bound
        self.best = best
        self.design = design


class VerificationError(EadrcError, RuntimeError):
    """The optimiser's result violates a constraint when rechecked (internal: the tuner refines its grid and
    reports :class:`InfeasibleSpec` instead; never a result)."""


class ToolUnavailable(EadrcError, RuntimeError):
    """An external tool (compiler, emulator) is missing; the message is one line naming the Debian package."""


class ToolFailed(EadrcError, RuntimeError):
    """An external tool ran but failed (non-zero status, or no end within its time limit)."""


class SolverError(EadrcError, RuntimeError):
    """A numerical solver ended without a solution (its status in the message)."""


class InternalError(EadrcError, RuntimeError):
    """A consistency check of the toolkit itself failed: a bug, never the caller's input."""


class EadrcWarning(UserWarning):
    """The category of every warning the toolkit issues (a numerical fallback, a suspicious but valid input)."""


class FrequencyWarning(EadrcWarning):
    """A numerical fallback of the frequency analysis was taken (the result says which, e.g. its ``ZpkPath``)."""
