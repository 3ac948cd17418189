"""Electrode actuation sequences: which electrodes are on at each cycle, and a replay.

An :class:`Actuation` is a 0/1 matrix ``on[cycle, y, x]`` plus the droplets the chip
takes in (``dispenses``: a droplet appears at a port cell *before* a cycle's row is
applied) and gives out (``outputs``: the droplet on a port cell leaves before that
cycle's row; several outputs at one cell and cycle are droplets that merged there).
:func:`replay` plays it on a simple electrowetting model, independent of
whatever produced it: each cycle a droplet at cell ``c`` looks at the electrodes that are
on among ``c`` and its four neighbours (an electrode that is the only one lit next to
another droplet, or under it, belongs to that droplet):

* only ``c``: it stays; exactly one neighbour and not ``c``: it moves there;
* two opposite neighbours and not ``c``: it splits in two;
* none: it is *unheld* (an error); anything else is *ambiguous* (an error).

Droplets that end on one cell merge. Two droplets on diagonally or orthogonally adjacent
cells *touch* (a contact is reported; the caller decides if that merge was intended) and
from then on move as one liquid body that covers the lit electrodes next to its parts.

>>> act = Actuation(4, 1, np.zeros((3, 1, 4), dtype=np.uint8), dispenses=[(0, (0, 0))])
>>> act.on[0, 0, 1] = act.on[1, 0, 2] = act.on[2, 0, 2] = 1
>>> r = replay(act)
>>> r.positions[-1], r.errors
([(2, 0)], [])
>>> int(read_actuation_text(write_actuation_text(act)).on.sum()) == int(act.on.sum())
True
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dmfb.errors import InputError
from dmfb.model import Cell

ACTUATION_FORMAT = "dmfb-actuation/1"


@dataclass
class Actuation:
    """The actuation matrix ``on`` (cycles x height x width, 0/1) and the chip's I/O events.

    ``phases`` optionally labels cycle ranges: ``(first_cycle, length, label)``.
    """

    width: int
    height: int
    on: np.ndarray
    dispenses: list[tuple[int, Cell]] = field(default_factory=list)
    outputs: list[tuple[int, Cell]] = field(default_factory=list)
    phases: list[tuple[int, int, str]] = field(default_factory=list)
    clock_hz: int = 100

    @property
    def cycles(self) -> int:
        """The number of cycles (rows)."""
        return int(self.on.shape[0])

    def cells_on(self, cycle: int) -> list[Cell]:
        """The electrodes on at ``cycle``, as ``(x, y)`` sorted."""
        ys, xs = np.nonzero(self.on[cycle])
        return sorted(zip(xs.tolist(), ys.tolist(), strict=True))


@dataclass
class Replay:
    """What a replay found: droplet cells after each cycle, errors and contacts."""

    positions: list[list[Cell]]
    errors: list[str]
    contacts: list[tuple[int, Cell, Cell]]


_N4 = ((1, 0), (-1, 0), (0, 1), (0, -1))


def _touching(drops: list[Cell]) -> dict[Cell, list[Cell] | None]:
    """For each droplet, the group of droplets it touches (8-adjacency), or None if alone."""
    group: dict[Cell, list[Cell] | None] = {c: None for c in drops}
    seen: set[Cell] = set()
    cells = set(drops)
    for c in drops:
        if c in seen:
            continue
        comp, todo = [], [c]
        seen.add(c)
        while todo:
            a = todo.pop()
            comp.append(a)
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    b = (a[0] + dx, a[1] + dy)
                    if b in cells and b not in seen:
                        seen.add(b)
                        todo.append(b)
        if len(comp) > 1:
            for a in comp:
                group[a] = comp
    return group


def replay(act: Actuation, start: list[Cell] | None = None) -> Replay:
    """Play ``act`` from the droplets in ``start`` (default none) and its dispenses."""
    drops: list[Cell] = list(start or [])
    adds: dict[int, list[Cell]] = {}
    for c, cell in act.dispenses:
        adds.setdefault(c, []).append(tuple(cell))
    removes: dict[int, list[Cell]] = {}
    for c, cell in act.outputs:
        removes.setdefault(c, []).append(tuple(cell))
    positions: list[list[Cell]] = []
    errors: list[str] = []
    contacts: list[tuple[int, Cell, Cell]] = []
    w, h = act.width, act.height
    for k in range(act.cycles):
        # Several outputs at one port and cycle: droplets that merged on it leave together.
        for cell in dict.fromkeys(removes.get(k, [])):
            if cell in drops:
                drops = [d for d in drops if d != cell]
            else:
                errors.append(f"cycle {k}: output at {cell}, but no droplet is there")
        for cell in adds.get(k, []):
            if cell in drops:
                errors.append(f"cycle {k}: dispense at {cell}, which holds a droplet")
            drops.append(cell)
        row = act.on[k]
        lits = {}
        for c in drops:
            near = [c] + [(c[0] + dx, c[1] + dy) for dx, dy in _N4]
            lits[c] = [p for p in near if 0 <= p[0] < w and 0 <= p[1] < h and row[p[1], p[0]]]
        # A droplet with one lit electrode (or its own) claims it; another droplet next
        # to that electrode is not pulled by it (the two touch; a contact is reported).
        claims: dict[Cell, set[Cell]] = {}
        for c, lit in lits.items():
            own = c if c in lit else (lit[0] if len(lit) == 1 else None)
            if own is not None:
                claims.setdefault(own, set()).add(c)
        nxt: list[Cell] = []
        blob = _touching(drops)
        for c in drops:
            if blob[c] is not None:
                continue
            lit = [p for p in lits[c] if p == c or c in claims.get(p, {c})]
            if c in lit:
                others = [p for p in lit if p != c]
                if others:
                    errors.append(f"cycle {k}: droplet at {c} is held and pulled to {others}")
                nxt.append(c)
            elif len(lit) == 1:
                nxt.append(lit[0])
            elif (len(lit) == 2 and lit[0][0] + lit[1][0] == 2 * c[0]
                  and lit[0][1] + lit[1][1] == 2 * c[1]):
                nxt += lit
            elif not lit:
                errors.append(f"cycle {k}: droplet at {c} is unheld (no electrode on)")
                nxt.append(c)
            else:
                errors.append(f"cycle {k}: droplet at {c} is pulled to {lit} (ambiguous)")
                nxt.append(c)
        for members in {id(b): b for b in blob.values() if b is not None}.values():
            # Touching droplets are one liquid body: it follows every lit electrode next to
            # any of its parts (they merge as they reach one cell).
            body = sorted({p for c in members for p in lits[c]})
            if not body or any(not lits[c] for c in members):
                errors.append(f"cycle {k}: touching droplets at {sorted(members)} are unheld")
                body = sorted(set(body) | {c for c in members if not lits[c]})
            nxt += body
        drops = sorted(set(nxt))
        for i, a in enumerate(drops):
            for b in drops[i + 1:]:
                if abs(a[0] - b[0]) <= 1 and abs(a[1] - b[1]) <= 1:
                    contacts.append((k, a, b))
        positions.append(list(drops))
    return Replay(positions, errors, contacts)


def write_actuation_text(act: Actuation) -> str:
    """The cycle-by-cycle text: a header, ``dispense``/``output`` events, one row a cycle."""
    out = [f"# {ACTUATION_FORMAT} width {act.width} height {act.height} cycles {act.cycles} "
           f"clock_hz {act.clock_hz}",
           "# a row: CYCLE x,y x,y ... (the electrodes on); cells origin bottom-left"]
    for first, length, label in act.phases:
        out.append(f"phase {first} {length} {label}")
    for c, cell in act.dispenses:
        out.append(f"dispense {c} {cell[0]},{cell[1]}")
    for c, cell in act.outputs:
        out.append(f"output {c} {cell[0]},{cell[1]}")
    for k in range(act.cycles):
        out.append(f"{k} " + " ".join(f"{x},{y}" for x, y in act.cells_on(k)))
    return "\n".join(out) + "\n"


def read_actuation_text(text: str, *, file: str | None = None) -> Actuation:
    """Parse :func:`write_actuation_text` output; raises :class:`InputError` on bad lines."""
    lines = text.splitlines()
    if not lines or not lines[0].startswith(f"# {ACTUATION_FORMAT} "):
        raise InputError(f"expected a '# {ACTUATION_FORMAT} ...' header", file=file, line=1)
    words = lines[0].split()
    try:
        head = dict(zip(words[2::2], map(int, words[3::2]), strict=False))
        width, height, cycles = head["width"], head["height"], head["cycles"]
    except (KeyError, ValueError):
        raise InputError("bad header (width, height, cycles)", file=file, line=1) from None
    act = Actuation(width, height, np.zeros((cycles, height, width), dtype=np.uint8),
                    clock_hz=head.get("clock_hz", 100))

    def cell(word: str, number: int) -> Cell:
        try:
            x, y = (int(v) for v in word.split(","))
        except ValueError:
            raise InputError(f"expected a cell 'x,y', got {word!r}", file=file,
                             line=number) from None
        if not (0 <= x < width and 0 <= y < height):
            raise InputError(f"cell {word} is off the {width}x{height} array", file=file,
                             line=number)
        return (x, y)

    for number, raw in enumerate(lines[1:], start=2):
        w = raw.split()
        if not w or w[0].startswith("#"):
            continue
        try:
            if w[0] == "phase":
                act.phases.append((int(w[1]), int(w[2]), " ".join(w[3:])))
            elif w[0] in ("dispense", "output"):
                ev = (int(w[1]), cell(w[2], number))
                (act.dispenses if w[0] == "dispense" else act.outputs).append(ev)
            else:
                k = int(w[0])
                if not 0 <= k < cycles:
                    raise InputError(f"cycle {k} is outside 0..{cycles - 1}", file=file,
                                     line=number)
                for word in w[1:]:
                    x, y = cell(word, number)
                    act.on[k, y, x] = 1
        except (ValueError, IndexError):
            raise InputError(f"cannot read {raw.strip()[:40]!r}", file=file,
                             line=number) from None
    return act


def save_actuation_npy(act: Actuation, path) -> None:
    """Write ``act.on`` (cycles x height x width, uint8) as ``.npy``, atomically."""
    import os
    import tempfile
    from pathlib import Path

    target = Path(path)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".npy")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.save(fh, act.on.astype(np.uint8))
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


__all__ = [
    "ACTUATION_FORMAT",
    "Actuation",
    "Replay",
    "read_actuation_text",
    "replay",
    "save_actuation_npy",
    "write_actuation_text",
]
