"""Errors that name the file, line or field at fault; :class:`Terminated` for SIGTERM.

>>> str(InputError("bad", file="x.json"))
'x.json: bad'
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad user input: a malformed file, an illegal value, an infeasible request.

    The CLI prints ``str(error)`` as one line and exits non-zero, never a traceback.

    >>> str(InputError("expected 'grid W H T'", file="a.in", line=3))
    "a.in:3: expected 'grid W H T'"
    """

    def __init__(self, message: str, *, file: str | None = None, line: int | None = None):
        self.message = message
        self.file = file
        self.line = line
        where = ""
        if file is not None:
            where = f"{file}:{line}: " if line is not None else f"{file}: "
        super().__init__(where + message)


class RoutingError(RuntimeError):
    """A router could not produce a solution (timing constraint, time budget, infeasible)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: raised by the handler :mod:`dmfb.cli` installs, so cleanup runs.

    A subclass of ``KeyboardInterrupt``: code that cleans up on Ctrl-C does so on SIGTERM too.
    The CLI prints ``dmfb CMD: interrupted`` and exits 143 (130 for Ctrl-C).

    >>> isinstance(Terminated(), KeyboardInterrupt)
    True
    """
