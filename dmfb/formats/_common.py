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

MAX_CELLS = 1_000_000
"""The largest array accepted (e.g. 1000 x 1000): the routers keep several arrays per cell."""

MAX_CELL_CYCLES = 400_000_000
"""The largest array x (timing constraint + 2) accepted: the routers' time-expanded arrays
(2 bytes per cell and cycle, several of them) would not fit in memory beyond that."""


def check_size(width: int, height: int, deadlines: Sequence[int | None], file: str | None,
               line: int | None, what: str = "array") -> None:
    """Refuse, before anything is built, an array or horizon too large for memory.

    Also refuses a timing constraint that is not a positive number of cycles.

    >>> check_size(10000, 10000, [20], "big.in", 1)
    Traceback (most recent call last):
    dmfb.errors.InputError: big.in:1: the 10000x10000 array has 100,000,000 cells, more than the 1,000,000 (e.g. 1000x1000) this program can route in memory
    """  # noqa: E501
    cells = width * height
    if cells > MAX_CELLS:
        raise InputError(f"the {width}x{height} {what} has {cells:,} cells, more than the "
                         f"{MAX_CELLS:,} (e.g. 1000x1000) this program can route in memory",
                         file=file, line=line)
    for deadline in deadlines:
        if deadline is None:
            continue
        if deadline < 1:
            raise InputError(f"timing constraint {deadline}: expected a positive number of "
                             "cycles", file=file, line=line)
        if cells * (deadline + 2) > MAX_CELL_CYCLES:
            raise InputError(f"the {width}x{height} {what} with timing constraint {deadline} "
                             f"spans {cells * (deadline + 2):,} cell-cycles, more than the "
                             f"{MAX_CELL_CYCLES:,} whose time-expanded arrays fit in memory",
                             file=file, line=line)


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
    # Buckets by cell keep both pair checks linear in the number of nets (a file may hold
    # hundreds of thousands); the pair reported is the one the plain double loop finds first.
    kept: dict[Cell, list[int]] = {}
    for j, b_net in enumerate(nets):
        if b_net.to_waste:
            continue
        near = [i for c in _around(b_net.sink) for i in kept.get(c, ())]
        if near:
            a_net = nets[min(near)]
            kind = "the same cell" if a_net.sink == b_net.sink else "adjacent"
            raise InputError(
                f"{what}nets {a_net.name} and {b_net.name}: sinks {a_net.sink} and "
                f"{b_net.sink} are {kind}; an arrived droplet stays on its sink, so the two "
                "would break the static fluidic constraint (only nets to the waste "
                "reservoir W may share a sink)", file=file, line=_at(where.sinks, j, where.header))
        kept.setdefault(tuple(b_net.sink), []).append(j)
    if blocks:
        _check_reachable(width, height, blocks, nets, where, file, what)
    at: dict[Cell, list[int]] = {}
    for k, (_, cell, _) in enumerate(droplets):
        at.setdefault(tuple(cell), []).append(k)
    for a, (ni, ci, _) in enumerate(droplets):
        later = [b for c in _around(ci) for b in at.get(c, ()) if b > a and droplets[b][0] != ni]
        if later:
            nj, cj, line = droplets[min(later)]
            raise InputError(
                f"{what}nets {nets[ni].name} and {nets[nj].name}: sources {ci} and {cj} "
                "violate the static fluidic constraint at t = 0 (need |dx| >= 2 or |dy| >= 2)",
                file=file, line=line)


def _around(cell: Cell) -> list[Cell]:
    """The 3x3 box around ``cell``, itself included."""
    x, y = cell
    return [(x + dx, y + dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)]


def _check_reachable(width: int, height: int, blocks: Sequence[Rect], nets: Sequence[Net],
                     where: SubLines, file: str | None, what: str) -> None:
    """Raise :class:`InputError` for a net whose sink the blockages wall off from a source.

    One flood fill per connected region of free cells (unit moves, 4 neighbours), so the
    cost is one pass over the array. A source inside a block is not judged here.
    """
    free = bytearray([1]) * (width * height)
    for b in blocks:
        for x in range(b.x1, b.x2 + 1):
            start = x * height
            free[start + b.y1:start + b.y2 + 1] = bytes(b.y2 - b.y1 + 1)
    region = [0] * (width * height)
    count = 0

    def flood(cell: int) -> int:
        nonlocal count
        count += 1
        region[cell] = count
        stack = [cell]
        while stack:
            c = stack.pop()
            x, y = divmod(c, height)
            for n, ok in ((c - height, x > 0), (c + height, x < width - 1),
                          (c - 1, y > 0), (c + 1, y < height - 1)):
                if ok and free[n] and not region[n]:
                    region[n] = count
                    stack.append(n)
        return count

    for i, net in enumerate(nets):
        sink = net.sink[0] * height + net.sink[1]
        for k, src in enumerate(net.sources):
            cell = src[0] * height + src[1]
            if not free[cell] or cell == sink:
                continue
            home = region[cell] or flood(cell)
            if region[sink] != home:
                line = _at(_at(where.sources, i, []), k, _at(where.sinks, i, where.header))
                raise InputError(f"{what}net {net.name}: its sink {net.sink} cannot be reached "
                                 f"from its source {src}: blockages wall it off",
                                 file=file, line=line)
