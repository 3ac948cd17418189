"""BioViz .bio export: the output follows BioViz's grammar (lib/parser/grammar/Bio.g4).

The checker below is written from that ANTLR grammar for the sections we emit (grid,
blockages, nets, routes) plus comments; it is independent of the exporter.
"""

from __future__ import annotations

import re

import pytest

from dmfb.errors import InputError
from dmfb.formats.bio import write_bio
from dmfb.io import load_problem
from dmfb.model import DropletRoute, Net, Problem, Rect, Solution, Subproblem, SubproblemSolution

pytestmark = pytest.mark.filterwarnings("ignore::dmfb.formats.FormatWarning")

# Lexer (BioLexerGrammar.g4): keywords, 'end', Integer, Identifier, '#' comments to the end
# of line (hidden channel), Newlines (one token for a run), spaces/tabs skipped, punctuation;
# '->' is Arrow (longest match beats Dash).
_LEX = re.compile(r"""
    (?P<comment>\#[^\n]*?(?:\r?\n)+)
  | (?P<nl>(?:\r?\n)+)
  | (?P<ws>[ \t]+)
  | (?P<kw>grid|blockages|nets|routes|end)(?![a-zA-Z])
  | (?P<int>[0-9]+)
  | (?P<ident>[a-zA-Z]+)
  | (?P<arrow>->)
  | (?P<dash>-+)
  | (?P<punct>[()\[\],*:])
""", re.VERBOSE)


def tokens(text: str) -> list[tuple[str, str]]:
    """The on-channel tokens of ``text`` as (kind, text); raises on a character BioViz can't lex."""
    out, pos = [], 0
    while pos < len(text):
        m = _LEX.match(text, pos)
        if not m:
            raise SyntaxError(f"lexer: unexpected {text[pos:pos + 10]!r}")
        kind = m.lastgroup
        if kind == "kw":
            out.append((m.group(), m.group()))
        elif kind == "punct":
            out.append((m.group(), m.group()))
        elif kind not in ("ws", "comment"):
            out.append((kind, m.group()))
        pos = m.end()
    return out


class BioParser:
    """Recursive descent over: bio: (grid|nets|routes|blockages|Newlines)+ ."""

    def __init__(self, text: str):
        self.toks = tokens(text)
        self.i = 0
        self.sections: dict[str, list] = {}

    def peek(self) -> str | None:
        return self.toks[self.i][0] if self.i < len(self.toks) else None

    def eat(self, kind: str) -> str:
        if self.peek() != kind:
            raise SyntaxError(f"expected {kind} at token {self.i}, got {self.peek()}")
        self.i += 1
        return self.toks[self.i - 1][1]

    def parse(self) -> dict[str, list]:
        if not self.toks:
            raise SyntaxError("bio: at least one section or newline expected")
        while self.peek() is not None:
            kind = self.peek()
            if kind == "nl":
                self.eat("nl")
            elif kind in ("grid", "blockages", "nets", "routes"):
                self.section(kind)
            else:
                raise SyntaxError(f"unexpected {kind} at top level")
        return self.sections

    def section(self, kw: str) -> None:
        # X: Kw Newlines (item Newlines)+ END ;
        self.eat(kw)
        self.eat("nl")
        rule = {"grid": self.gridblock, "blockages": self.blockage, "nets": self.net,
                "routes": self.route}[kw]
        items = [rule()]
        self.eat("nl")
        while self.peek() != "end":
            items.append(rule())
            self.eat("nl")
        self.eat("end")
        self.sections.setdefault(kw, []).extend(items)

    def position(self) -> tuple[int, int]:
        self.eat("(")
        x = int(self.eat("int"))
        self.eat(",")
        y = int(self.eat("int"))
        self.eat(")")
        return (x, y)

    def time_constraint(self) -> int | None:
        if self.peek() != "[":
            return None
        self.eat("[")
        t = int(self.eat("int"))
        self.eat("]")
        return t

    def gridblock(self):
        return (self.position(), self.position())

    def blockage(self):
        a, b = self.position(), self.position()
        if self.peek() == "(":  # timing: '(' begin ',' end ')'
            raise SyntaxError("blockage timings are not emitted")
        return (a, b)

    def net(self):
        # net: source (Comma source)* Arrow target ; source: dropletID position timeConstraint?
        sources = [self.source()]
        while self.peek() == ",":
            self.eat(",")
            sources.append(self.source())
        self.eat("arrow")
        target = self.position()
        self.time_constraint()
        return (sources, target)

    def source(self):
        did = int(self.eat("int"))
        pos = self.position()
        self.time_constraint()
        return (did, pos)

    def route(self):
        # route: dropletID timeConstraint? position+ ;
        did = int(self.eat("int"))
        self.time_constraint()
        cells = [self.position()]
        while self.peek() == "(":
            cells.append(self.position())
        return (did, cells)


def test_checker_accepts_grammar_examples_and_rejects_broken_ones():
    ok = "# c\ngrid\n(1,1) (5,5)\nend\n\nnets\n1 (1,1), 2 (5,1) -> (3,5)\n3 (1,5) -> (5,5)\nend\n"\
        "routes\n1 (1,1) (2,1)\n2 [9] (5,1)\nend"
    secs = BioParser(ok).parse()
    assert secs["nets"][0] == ([(1, (1, 1)), (2, (5, 1))], (3, 5))
    for bad in ("grid\nend\n", "grid\n(1,1) (5,5)\n", "grid (1,1) (5,5)\nend\n",
                "nets\n1 (1,1) (3,5)\nend\n", "routes\n1\nend\n", "grid\n(1,1) (5 5)\nend\n",
                "grid\n(1,1) (-1,5)\nend\n", "blockages\n(1,1) (2,2) x\nend\n", ""):
        with pytest.raises(SyntaxError):
            BioParser(bad).parse()


def _staircase(src, dst):
    """A route along x then y (legality does not matter for the format)."""
    (x, y), path = src, [src]
    while x != dst[0]:
        x += 1 if dst[0] > x else -1
        path.append((x, y))
    while y != dst[1]:
        y += 1 if dst[1] > y else -1
        path.append((x, y))
    return path


def _solve(problem: Problem, index: int) -> Solution:
    sub = problem.subproblem(index)
    drops = [DropletRoute(d.net.name, d.source, d.sink, _staircase(d.source, d.sink))
             for d in sub.droplets()]
    return Solution(problem.name, [SubproblemSolution(index, True, drops)], router="stairs")


@pytest.mark.parametrize("name,index", [("in-vitro_1", 1), ("in-vitro_1", 5), ("protein_1", 47),
                                        ("suite2/benchmark_7_minsik", 1),
                                        ("suite1/test_12_12_1", 1)])
def test_export_follows_the_grammar_and_is_one_indexed(name, index):
    problem = load_problem(name)
    sub = problem.subproblem(index)
    sol = _solve(problem, index)
    secs = BioParser(write_bio(problem, sol, index)).parse()
    assert secs["grid"] == [((1, 1), (problem.width, problem.height))]
    assert secs.get("blockages", []) == [((b.x1 + 1, b.y1 + 1), (b.x2 + 1, b.y2 + 1))
                                         for b in sub.blocks]
    drops = sub.droplets()
    ids = [did for sources, _ in secs["nets"] for did, _ in sources]
    assert ids == list(range(1, len(drops) + 1))
    assert [len(s) for s, _ in secs["nets"]] == [len(n.sources) for n in sub.nets]
    assert [t for _, t in secs["nets"]] == [(n.sink[0] + 1, n.sink[1] + 1) for n in sub.nets]
    longest = max(len(r.route) for r in sol.subproblems[0].droplets)
    for (did, cells), d in zip(secs["routes"], drops, strict=True):
        route = _staircase(d.source, d.sink)
        one = [(x + 1, y + 1) for x, y in route]
        assert cells == one + [one[-1]] * (longest - len(one))
        assert did == drops.index(d) + 1


def test_unpadded_routes_end_at_arrival():
    p = Problem("t", 5, 5, (Subproblem(1, (Rect(2, 2, 2, 2),), (
        Net("a", ((0, 0),), (4, 0)), Net("b", ((0, 4),), (0, 4)))),))
    sol = _solve(p, 1)
    secs = BioParser(write_bio(p, sol, 1, pad=False)).parse()
    assert [len(c) for _, c in secs["routes"]] == [5, 1]


def test_export_errors():
    p = load_problem("in-vitro_1")
    sol = _solve(p, 2)
    with pytest.raises(InputError, match="no subproblem 3"):
        write_bio(p, sol, 3)
    with pytest.raises(InputError, match="no subproblem 99"):
        write_bio(p, sol, 99)
    sol.subproblems[0].droplets.pop()
    with pytest.raises(InputError, match="no route for net"):
        write_bio(p, sol, 2)
    sol.subproblems[0].routed = False
    sol.subproblems[0].reason = "timeout"
    with pytest.raises(InputError, match="not routed \\(timeout\\)"):
        write_bio(p, sol, 2)
