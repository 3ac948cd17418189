"""One small progress line on stderr, drawn only when stderr is a terminal.

Usage (the whole API)::

    from dmfb.progress import progress

    with progress(total=len(subs), label="routing") as p:
        for sub in subs:
            ...                      # within a long step: p.note("iteration 40/100")
            p.advance(note=f"subproblem {sub.index}")

``progress(total, label, *, stream=None, enabled=None, delay=1.0)`` returns a
:class:`Progress` context manager. ``total`` may be ``None`` (unknown: a count is shown, no
bar). ``p.advance(n=1, note="")`` counts ``n`` steps done; ``p.note(text)`` changes the note
without counting (for progress inside one long step); ``p.failed(n=1)`` counts failures,
shown as ``, N failed``. The line appears only after ``delay`` seconds (so runs shorter than
a second print nothing), is redrawn at most 10 times a second, and is erased on exit, so
the command's own output is never mixed with it. Nothing is drawn unless ``stream`` (default
``sys.stderr``) is a TTY; ``enabled=True/False`` forces it on or off (tests), as does the
environment variable ``DMFB_PROGRESS=1``/``0``. The clock only paces drawing: no result
ever depends on it. No third-party dependency (tqdm/rich would add an import for one line).

>>> import io
>>> out = io.StringIO()
>>> with progress(3, "routing", stream=out, enabled=True, delay=0) as p:
...     p.advance(note="subproblem 1")
>>> "routing [" in out.getvalue() and "1/3" in out.getvalue()
True
>>> with progress(3, "routing", stream=io.StringIO()) as p:  # not a TTY: draws nothing
...     p.advance()
>>> p.done
1
"""

from __future__ import annotations

import os
import shutil
import sys
import time
from typing import TextIO

_WIDTH = 24


class Progress:
    """A progress line; use it through :func:`progress`."""

    def __init__(self, total: int | None, label: str, stream: TextIO, on: bool, delay: float):
        self.total = total
        self.label = label
        self.stream = stream
        self.on = on
        self.done = 0
        self.failures = 0
        self.text = ""
        self._start = time.monotonic()
        self._delay = delay
        self._last = -1.0
        self._drawn = 0

    def advance(self, n: int = 1, note: str = "") -> None:
        """Count ``n`` steps done (and set the note)."""
        self.done += n
        if note:
            self.text = note
        self._draw(force=self.total is not None and self.done >= self.total)

    def note(self, text: str) -> None:
        """Show ``text`` as the note (progress within a long step) without counting."""
        self.text = text
        self._draw()

    def failed(self, n: int = 1) -> None:
        """Count ``n`` failures (shown after the count)."""
        self.failures += n
        self._draw()

    def _line(self) -> str:
        if self.total:
            fill = min(_WIDTH, _WIDTH * self.done // self.total)
            head = f"{self.label} [{'#' * fill}{'.' * (_WIDTH - fill)}] {self.done}/{self.total}"
        else:
            head = f"{self.label}: {self.done}"
        if self.failures:
            head += f", {self.failures} failed"
        if self.text:
            head += f"  {self.text}"
        width = shutil.get_terminal_size((80, 24)).columns - 1
        return head[:max(width, 20)]

    def _draw(self, force: bool = False) -> None:
        if not self.on:
            return
        now = time.monotonic()
        if now - self._start < self._delay or (not force and now - self._last < 0.1):
            return
        self._last = now
        line = self._line()
        try:
            self.stream.write("\r" + line + " " * max(0, self._drawn - len(line)))
            self.stream.flush()
        except (OSError, ValueError):
            self.on = False  # the terminal went away: stop drawing, never fail the command
            return
        self._drawn = len(line)

    def close(self) -> None:
        """Erase the line (called on leaving the ``with`` block)."""
        if self.on and self._drawn:
            try:
                self.stream.write("\r" + " " * self._drawn + "\r")
                self.stream.flush()
            except (OSError, ValueError):
                pass
        self._drawn = 0

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _enabled(stream: TextIO, enabled: bool | None) -> bool:
    if enabled is not None:
        return enabled
    env = os.environ.get("DMFB_PROGRESS")
    if env in ("0", "1"):
        return env == "1"
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def progress(
    total: int | None,
    label: str,
    *,
    stream: TextIO | None = None,
    enabled: bool | None = None,
    delay: float = 1.0,
) -> Progress:
    """A :class:`Progress` line for ``total`` steps (see the module docstring)."""
    out = stream if stream is not None else sys.stderr
    return Progress(total, label, out, _enabled(out, enabled), delay)


__all__ = ["Progress", "progress"]
