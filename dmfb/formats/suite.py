"""The Suite I / Suite II format of Cho and Pan and of Huang and Ho: one routing problem.

``grid W H T``, ``block x1 y1 x2 y2`` (inclusive), ``nets N``, then N lines
``net id sx sy 0 tx ty d`` (source, target, distance). Lines ``#k`` and ``blk ...`` are
comments. The problem has one subproblem (index 1) and ``timing_constraint = T``; net
names are the ids. A source inside a block is accepted with a warning (a droplet leaving
a module, Suite II benchmarks 7 and 8).

>>> p = read_suite("grid 6 5 50\\nblock 2 2 3 3\\nnets 1\\nnet 0 0 0 0 5 4 9\\n", name="t")
>>> p.width, p.height, p.timing_constraint, p.subproblems[0].nets[0].sink
(6, 5, 50, (5, 4))
>>> read_suite(write_suite(p), name="t") == p
True
"""

from __future__ import annotations

from dmfb.errors import InputError
from dmfb.formats._common import Lines, SubLines, check_size, check_subproblem, parse_ints
from dmfb.model import Net, Problem, Rect, Subproblem


def _is_comment(words: list[str]) -> bool:
    return words[0].startswith("#") or words[0] == "blk"


def read_suite(text: str, *, name: str = "", file: str | None = None) -> Problem:
    """Parse a Suite I/II file; raises :class:`InputError` naming ``file`` and line."""
    lines = Lines(text, file, comment=_is_comment)
    if lines.peek() is None:
        raise InputError("empty file, expected 'grid W H T'", file=file, line=1)
    line = lines.next("'grid W H T'")
    if line.words[0] != "grid":
        raise lines.error(line, f"expected 'grid W H T', got {line.text.strip()!r}")
    width, height, deadline = parse_ints(line.words[1:], 3, lines, line, "'grid W H T'")
    if width <= 0 or height <= 0:
        raise lines.error(line, f"expected a positive grid size, got {width}x{height}")
    check_size(width, height, [deadline], file, line.number, what="grid")
    where = SubLines(header=line.number)
    blocks: list[Rect] = []
    nets: list[Net] = []
    announced: int | None = None
    nets_line = line
    for line in lines.rest():
        key = line.words[0]
        if key == "block":
            if announced is not None:
                raise lines.error(line, "expected 'net ...' after 'nets N', got a block")
            blocks.append(Rect(*parse_ints(line.words[1:], 4, lines, line,
                                           "'block x1 y1 x2 y2'")))
            where.blocks.append(line.number)
        elif key == "nets":
            if announced is not None:
                raise lines.error(line, "a second 'nets N' line")
            (announced,) = parse_ints(line.words[1:], 1, lines, line, "'nets N'")
            nets_line = line
        elif key == "net":
            if announced is None:
                raise lines.error(line, "expected 'nets N' before the first 'net' line")
            if len(nets) == announced:
                raise lines.error(line, f"more net lines than 'nets {announced}' announces")
            nid, sx, sy, _z, tx, ty, _d = parse_ints(
                line.words[1:], 7, lines, line, "'net id sx sy 0 tx ty d' (8 fields)")
            nets.append(Net(str(nid), sources=((sx, sy),), sink=(tx, ty)))
            where.sources.append([line.number])
            where.sinks.append(line.number)
        else:
            raise lines.error(line, f"unknown keyword {key!r}, expected 'block', 'nets' or "
                              "'net' (or a comment '#...' / 'blk ...')")
    if announced is None:
        raise InputError("missing 'nets N' line", file=file, line=nets_line.number)
    if len(nets) != announced:
        raise InputError(f"'nets {announced}' announces {announced} nets, found {len(nets)}",
                         file=file, line=nets_line.number)
    names = [n.name for n in nets]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise InputError(f"net id {dup} appears twice", file=file,
                         line=where.sinks[len(names) - 1 - names[::-1].index(dup)])
    check_subproblem(width, height, blocks, nets, where, file)
    return Problem(name, width, height, (Subproblem(1, tuple(blocks), tuple(nets)),),
                   timing_constraint=deadline, source=file or "")


def write_suite(problem: Problem) -> str:
    """The Suite I/II text of a one-subproblem problem of 2-pin nets with integer ids.

    Block names are not kept; a net whose name is not an integer is numbered by position.
    """
    if len(problem.subproblems) != 1:
        raise InputError(f"the suite format holds one subproblem, {problem.name} has "
                         f"{len(problem.subproblems)}; save as assay or JSON instead")
    sub = problem.subproblems[0]
    if any(n.is_three_pin for n in sub.nets):
        raise InputError("the suite format has no 3-pin nets; save as assay or JSON instead")
    deadline = problem.deadline(sub)
    if deadline is None:
        raise InputError("the suite format needs a timing constraint ('grid W H T'); "
                         "save as JSON instead")
    ids = [n.name for n in sub.nets]
    if not all(i.lstrip("-").isdigit() for i in ids) or len(set(ids)) != len(ids):
        ids = [str(i) for i in range(len(sub.nets))]
    out = [f"grid {problem.width} {problem.height} {deadline}"]
    for i, b in enumerate(sub.blocks):
        out += [f"#{i}", f"block {b.x1} {b.y1} {b.x2} {b.y2}"]
    out.append(f"nets {len(sub.nets)}")
    for nid, net in zip(ids, sub.nets, strict=True):
        (sx, sy), (tx, ty) = net.sources[0], net.sink
        out.append(f"net {nid} {sx} {sy} 0 {tx} {ty} {abs(sx - tx) + abs(sy - ty)}")
    return "\n".join(out) + "\n"


__all__ = ["read_suite", "write_suite"]
