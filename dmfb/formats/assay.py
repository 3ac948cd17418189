"""The classic whole-assay benchmark format (in-vitro and protein assays of Su et al.).

``ARRAY: W H``, ``TIME: T``, ``TIMECONSTRAINT: C``, ``NUMSUBPROBLEMS: n``, then per
subproblem ``BEGIN SUBPROBLEM k`` / ``NUMBLOCKS: b`` / ``BLOCK name`` + ``x y rx ry``
(inclusive) / ``NUMNETS: m`` / ``NET name`` + ``NUMPINS: 2|3`` + ``PIN name`` + ``x y`` /
``END SUBPROBLEM k``. The last pin of a net is its sink; pin ``W`` is the waste reservoir.
Known quirks accepted with a :class:`~dmfb.formats.FormatWarning`: ``BEGIN SIBPROBLEM``
and ``NUMPIN:`` (typos of the published in-vitro_1 and protein_1; our bundled copies are fixed).

>>> text = write_assay(read_assay(EXAMPLE, name="ex"))
>>> p = read_assay(text, name="ex")
>>> p.width, p.timing_constraint, p.subproblems[0].nets[0].sink_name
(8, 20, 'W')
"""

from __future__ import annotations

from dmfb.errors import InputError
from dmfb.formats._common import (
    Line,
    Lines,
    SubLines,
    check_size,
    check_subproblem,
    parse_ints,
    warn,
)
from dmfb.model import WASTE, Net, Problem, Rect, Subproblem

EXAMPLE = """ARRAY: 8 8
TIME: 21
TIMECONSTRAINT: 20
NUMSUBPROBLEMS: 1
BEGIN SUBPROBLEM 1
NUMBLOCKS: 1
BLOCK M1
2 2 3 3
NUMNETS: 1
NET S1_W
NUMPINS: 2
PIN S1
0 0
PIN W
7 7
END SUBPROBLEM 1
"""
"""A one-subproblem assay file, used in the docs and doctests."""


def _keyword(lines: Lines, keyword: str, nvalues: int = 1, aliases: tuple[str, ...] = ()
             ) -> tuple[Line, list[int]]:
    """Read ``KEYWORD: v1 ... vn``; an alias is accepted with a warning."""
    line = lines.next(f"'{keyword}:'")
    head = line.words[0] if line.words else ""
    if head != keyword + ":":
        if head in aliases:
            _quirk(lines, f"'{head}' read as '{keyword}:'", line.number)
        else:
            raise lines.error(line, f"expected '{keyword}:', got {line.text.strip()!r}")
    values = parse_ints(line.words[1:], nvalues, lines, line,
                        f"'{keyword}:' followed by {nvalues} integer(s)")
    return line, values


def _quirk(lines: Lines, message: str, number: int) -> None:
    """Note an accepted typo; :func:`_warn_quirks` reports each kind once per file."""
    lines.quirks.setdefault(message, []).append(number)


def _warn_quirks(lines: Lines) -> None:
    for message, numbers in lines.quirks.items():
        also = f" (also line(s) {', '.join(map(str, numbers[1:]))})" if len(numbers) > 1 else ""
        warn(message + also, lines.file, numbers[0])


def _named(lines: Lines, keyword: str) -> tuple[Line, str]:
    """Read ``KEYWORD name``."""
    line = lines.next(f"'{keyword} name'")
    if len(line.words) != 2 or line.words[0] != keyword:
        raise lines.error(line, f"expected '{keyword} name', got {line.text.strip()!r}")
    return line, line.words[1]


def _begin_end(lines: Lines, word: str, k: int) -> Line:
    """Read ``BEGIN SUBPROBLEM k`` or ``END SUBPROBLEM k`` (``SIBPROBLEM`` with a warning)."""
    line = lines.next(f"'{word} SUBPROBLEM {k}'")
    w = line.words
    if len(w) != 3 or w[0] != word or w[1] not in ("SUBPROBLEM", "SIBPROBLEM"):
        raise lines.error(line, f"expected '{word} SUBPROBLEM {k}', got {line.text.strip()!r}")
    if w[1] == "SIBPROBLEM":
        _quirk(lines, f"'{word} SIBPROBLEM' read as '{word} SUBPROBLEM'", line.number)
    if w[2] != str(k):
        raise lines.error(line, f"expected '{word} SUBPROBLEM {k}', got {line.text.strip()!r}")
    return line


def read_assay(text: str, *, name: str = "", file: str | None = None) -> Problem:
    """Parse a whole-assay benchmark; raises :class:`InputError` naming ``file`` and line."""
    lines = Lines(text, file)
    if lines.peek() is None:
        raise InputError("empty file, expected 'ARRAY: W H'", file=file, line=1)
    line, (width, height) = _keyword(lines, "ARRAY", 2)
    if width <= 0 or height <= 0:
        raise lines.error(line, f"expected a positive array size, got {width}x{height}")
    _keyword(lines, "TIME")
    dl, (deadline,) = _keyword(lines, "TIMECONSTRAINT")
    check_size(width, height, [], file, line.number)
    check_size(width, height, [deadline], file, dl.number)
    _, (count,) = _keyword(lines, "NUMSUBPROBLEMS")
    subs = []
    for k in range(1, count + 1):
        head = _begin_end(lines, "BEGIN", k)
        where = SubLines(header=head.number)
        _, (nblocks,) = _keyword(lines, "NUMBLOCKS")
        blocks = []
        for _ in range(nblocks):
            _, bname = _named(lines, "BLOCK")
            cl = lines.next("'x y rx ry'")
            x1, y1, x2, y2 = parse_ints(cl.words, 4, lines, cl, "'x y rx ry'")
            blocks.append(Rect(x1, y1, x2, y2, bname))
            where.blocks.append(cl.number)
        _, (nnets,) = _keyword(lines, "NUMNETS")
        nets = []
        for _ in range(nnets):
            _, nname = _named(lines, "NET")
            pl, (npins,) = _keyword(lines, "NUMPINS", aliases=("NUMPIN:",))
            if npins not in (2, 3):
                raise lines.error(pl, f"net {nname}: expected 2 or 3 pins, got {npins}")
            pins, pin_lines = [], []
            for _ in range(npins):
                _, pname = _named(lines, "PIN")
                cl = lines.next("'x y'")
                x, y = parse_ints(cl.words, 2, lines, cl, "pin coordinates 'x y'")
                pins.append((pname, (x, y)))
                pin_lines.append(cl.number)
            nets.append(Net(
                nname,
                sources=tuple(c for _, c in pins[:-1]),
                sink=pins[-1][1],
                source_names=tuple(n for n, _ in pins[:-1]),
                sink_name=pins[-1][0],
            ))
            where.sources.append(pin_lines[:-1])
            where.sinks.append(pin_lines[-1])
        nxt = lines.peek()
        if nxt is not None and nxt.words[0] in ("NET", "PIN", "BLOCK", "NUMPINS:"):
            raise lines.error(nxt, f"subproblem {k}: more entries than NUMNETS: {nnets}/"
                              f"NUMBLOCKS: {nblocks} announce, expected 'END SUBPROBLEM {k}'")
        _begin_end(lines, "END", k)
        check_subproblem(width, height, blocks, nets, where, file, f"subproblem {k}: ")
        subs.append(Subproblem(k, tuple(blocks), tuple(nets)))
    extra = lines.peek()
    if extra is not None:
        raise lines.error(extra, f"expected end of file after {count} subproblems "
                          f"(NUMSUBPROBLEMS: {count}), got {extra.text.strip()!r}")
    _warn_quirks(lines)
    return Problem(name, width, height, tuple(subs), timing_constraint=deadline,
                   source=file or "")


def write_assay(problem: Problem) -> str:
    """The whole-assay text of ``problem`` (subproblems renumbered 1..n in order).

    Unnamed blocks get ``B<i>``, unnamed pins ``P<i>``; a net with sink name ``W`` keeps it.
    Per-subproblem timing constraints cannot be written in this format.
    """
    if any(s.timing_constraint is not None for s in problem.subproblems):
        raise InputError("the assay format has no per-subproblem timing constraint; "
                         "save as JSON instead", file=problem.source or None)
    for sub in problem.subproblems:
        names = [b.name for b in sub.blocks] + [n.name for n in sub.nets] + [
            x for n in sub.nets for x in (*n.source_names, n.sink_name)]
        bad = [x for x in names if x != "".join(x.split())]
        if bad or any(not n.name for n in sub.nets):
            raise InputError(f"subproblem {sub.index}: the assay format cannot write the name "
                             f"{(bad or [''])[0]!r} (names are one word); save as JSON instead")
    deadline = problem.timing_constraint if problem.timing_constraint is not None else 20
    out = [f"ARRAY: {problem.width} {problem.height}", f"TIME: {deadline + 1}",
           f"TIMECONSTRAINT: {deadline}", "", f"NUMSUBPROBLEMS: {len(problem.subproblems)}", ""]
    for k, sub in enumerate(problem.subproblems, start=1):
        out += [f"BEGIN SUBPROBLEM {k}", f"NUMBLOCKS: {len(sub.blocks)}"]
        for i, b in enumerate(sub.blocks):
            out += [f"BLOCK {b.name or f'B{i}'}", f"{b.x1} {b.y1} {b.x2} {b.y2}"]
        out += ["", f"NUMNETS: {len(sub.nets)}"]
        for net in sub.nets:
            out += ["", f"NET {net.name}", f"NUMPINS: {len(net.sources) + 1}"]
            for i, src in enumerate(net.sources):
                pname = net.source_names[i] if i < len(net.source_names) else f"P{i}"
                out += [f"PIN {pname}", f"{src[0]} {src[1]}"]
            sink = net.sink_name or ("W" if net.to_waste else f"P{len(net.sources)}")
            out += [f"PIN {sink}", f"{net.sink[0]} {net.sink[1]}"]
        out += [f"END SUBPROBLEM {k}", ""]
    return "\n".join(out)


__all__ = ["EXAMPLE", "WASTE", "read_assay", "write_assay"]
