"""Shared pieces of the readers: line cursors, integer parsing and the semantic checks.

Every reader builds the same model and then runs :func:`check_subproblem`, so a malformed
benchmark gets the same error whatever its format.

>>> lines = Lines("a 1\\n\\n b 2\\n", "f.txt")
>>> [(ln.number, ln.words) for ln in lines.rest()]
[(1, ['a', '1']), (3, ['b', '2'])]
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

from dmfb.errors import InputError
from dmfb.model import Cell, Net, Rect


class FormatWarning(UserWarning):
    """A quirk of a benchmark file that is accepted (typo'd keyword, source in a block)."""


def warn(message: str, file: str | None, line: int | None) -> None:
    """Emit a :class:`FormatWarning` that names the file and line like an :class:`InputError`."""
    warnings.warn(str(InputError(message, file=file, line=line)), FormatWarning, stacklevel=3)


@dataclass
class Line:
    """One non-blank line: its 1-based number and whitespace-separated words."""

    number: int
    text: str
    words: list[str]


class Lines:
    """A cursor over the non-blank lines of a text, skipping comment lines."""

    def __init__(self, text: str, file: str | None, comment=lambda words: False):
        self.file = file
        self.total = text.count("\n") + 1
        self._lines = [
            Line(i, raw, raw.split())
            for i, raw in enumerate(text.splitlines(), start=1)
            if raw.strip() and not comment(raw.split())
        ]
        self._pos = 0
        self.quirks: dict[str, list[int]] = {}
        """Accepted typos: message -> line numbers (reported once per file)."""

    def peek(self) -> Line | None:
        """The next line without consuming it, or None at the end."""
        return self._lines[self._pos] if self._pos < len(self._lines) else None

    def next(self, expected: str) -> Line:
        """Consume the next line; at the end of the text, fail saying what was ``expected``."""
        line = self.peek()
        if line is None:
            last = self._lines[-1].number if self._lines else 1
            raise InputError(f"unexpected end of file, expected {expected}", file=self.file,
                             line=last)
        self._pos += 1
        return line

    def rest(self) -> Iterator[Line]:
        """Consume and yield the remaining lines."""
        while self.peek() is not None:
            yield self.next("")

    def error(self, line: Line | int, message: str) -> InputError:
        """An :class:`InputError` at ``line`` of this file."""
        number = line.number if isinstance(line, Line) else line
        return InputError(message, file=self.file, line=number)


def parse_ints(words: Sequence[str], count: int, lines: Lines, line: Line, what: str) -> list[int]:
    """Exactly ``count`` integers from ``words``, or an error saying ``what`` was expected."""
    if len(words) != count:
        raise lines.error(line, f"expected {what}, got {line.text.strip()!r}")
    try:
        return [int(w) for w in words]
    except ValueError:
        raise lines.error(line, f"expected {what} (integers), got {line.text.strip()!r}") from None


@dataclass
class SubLines:
    """Where a subproblem's parts were read, for error messages (None: unknown)."""

    header: int | None = None
    blocks: list[int | None] = field(default_factory=list)
    sources: list[list[int | None]] = field(default_factory=list)
    sinks: list[int | None] = field(default_factory=list)


def _at(seq: Sequence, i: int, default=None):
    return seq[i] if i < len(seq) else default


def check_subproblem(width: int, height: int, blocks: Sequence[Rect], nets: Sequence[Net],
                     where: SubLines, file: str | None, what: str = "") -> None:
    """Raise :class:`InputError` for an illegal subproblem; warn for a source inside a block.

    Checks: rectangles not inverted and on the array, pins on the array, sinks outside every
    block, and the static fluidic constraint between the droplets of different nets at t = 0.
    ``what`` prefixes messages (e.g. ``"subproblem 3: "``).
    """

    def on(cell: Cell) -> bool:
        return 0 <= cell[0] < width and 0 <= cell[1] < height

    for i, b in enumerate(blocks):
        line = _at(where.blocks, i, where.header)
        label = f"{what}block {b.name or i}"
        if b.x1 > b.x2 or b.y1 > b.y2:
            raise InputError(f"{label}: inverted rectangle ({b.x1}, {b.y1})..({b.x2}, {b.y2}); "
                             "expected x1 <= x2 and y1 <= y2", file=file, line=line)
        if not (on((b.x1, b.y1)) and on((b.x2, b.y2))):
            raise InputError(f"{label}: rectangle ({b.x1}, {b.y1})..({b.x2}, {b.y2}) is off the "
                             f"{width}x{height} array", file=file, line=line)
    droplets: list[tuple[int, Cell, int | None]] = []
    for i, net in enumerate(nets):
        src_lines = _at(where.sources, i, [])
        sink_line = _at(where.sinks, i, where.header)
        for k, src in enumerate(net.sources):
            line = _at(src_lines, k, sink_line)
            if not on(src):
                raise InputError(f"{what}net {net.name}: source {src} is off the {width}x{height} "
                                 "array", file=file, line=line)
            inside = [b for b in blocks if b.contains(src)]
            if inside:
                warn(f"{what}net {net.name}: source {src} lies inside block "
                     f"{inside[0].name or blocks.index(inside[0])}; the droplet must leave it",
                     file, line)
            droplets.append((i, src, line))
        if not on(net.sink):
            raise InputError(f"{what}net {net.name}: sink {net.sink} is off the {width}x{height} "
                             "array", file=file, line=sink_line)
        for b in blocks:
            if b.contains(net.sink):
                raise InputError(f"{what}net {net.name}: sink {net.sink} lies inside block "
                                 f"{b.name or blocks.index(b)}", file=file, line=sink_line)
    for a in range(len(droplets)):
        for b in range(a + 1, len(droplets)):
            (ni, ci, _), (nj, cj, line) = droplets[a], droplets[b]
            if ni != nj and abs(ci[0] - cj[0]) <= 1 and abs(ci[1] - cj[1]) <= 1:
                raise InputError(
                    f"{what}nets {nets[ni].name} and {nets[nj].name}: sources {ci} and {cj} "
                    "violate the static fluidic constraint at t = 0 (need |dx| >= 2 or |dy| >= 2)",
                    file=file, line=line)
