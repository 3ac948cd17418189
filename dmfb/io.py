"""Load and save problems and solutions: bundled benchmark names or files in any format.

``load_problem`` takes a bundled name (``in-vitro_1``, ``suite1/test_24_24_3``,
``suite2/benchmark_7_minsik``, ``examples/entropy_fig1``) or a path, and detects the format
from the content. Every write is atomic (a temp file in the same folder, then ``os.replace``).

>>> p = load_problem("in-vitro_2")
>>> p.width, p.height, len(p.subproblems), p.timing_constraint
(14, 14, 15, 20)
>>> "suite2/benchmark_7_minsik" in bundled_names()
True
"""

from __future__ import annotations

import os
import re
import tempfile
from functools import cache
from importlib.resources import files
from importlib.resources.abc import Traversable
from pathlib import Path

from dmfb.errors import InputError
from dmfb.formats import read_problem_text, write_problem_text
from dmfb.formats.jsonfmt import read_solution_json, write_solution_json
from dmfb.model import Problem, Solution

_GROUPS = ("assays", "suite1", "suite2", "examples")


def _data_root() -> Traversable:
    return files("dmfb").joinpath("data", "benchmarks")


def _natural(name: str) -> list:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


@cache
def _bundled() -> dict[str, Traversable]:
    """Bundled name -> resource; assays are named without their folder."""
    out: dict[str, Traversable] = {}
    root = _data_root()
    for group in _GROUPS:
        folder = root.joinpath(group)
        entries = sorted((e for e in folder.iterdir() if e.is_file()
                          and not e.name.endswith(".txt") and not e.name.startswith(".")),
                         key=lambda e: _natural(e.name))
        for entry in entries:
            stem = entry.name.removesuffix(".in")
            out[stem if group == "assays" else f"{group}/{stem}"] = entry
    return out


def bundled_names() -> list[str]:
    """Names of the bundled benchmarks: 4 assays, 30 Suite I, 10 Suite II, 2 examples."""
    return list(_bundled())


def bundled_resource(name: str) -> Traversable | None:
    """The bundled file for ``name`` (also ``assays/NAME`` or with ``.in``), else None."""
    table = _bundled()
    key = name.removesuffix(".in").removeprefix("assays/")
    return table.get(key)


def read_text(path: str | os.PathLike) -> str:
    """The UTF-8 text of ``path``, or :class:`InputError` naming it."""
    try:
        with open(path, encoding="utf-8") as fh:
            return fh.read()
    except FileNotFoundError:
        raise InputError("no such file", file=os.fspath(path)) from None
    except IsADirectoryError:
        raise InputError("is a directory, expected a file", file=os.fspath(path)) from None
    except UnicodeDecodeError as exc:
        raise InputError(f"not a UTF-8 text file ({exc.reason})", file=os.fspath(path)) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", file=os.fspath(path)) from None


def load_problem(spec: str | os.PathLike) -> Problem:
    """A problem from an existing file path or, failing that, a bundled benchmark name.

    The name of a bundled problem is its bundled name; a file's is its stem.
    ``Problem.source`` is the path read (for bundled ones, ``bundled:NAME``).
    """
    path = os.fspath(spec)
    if os.path.exists(path):
        name = Path(path).name.removesuffix(".in").removesuffix(".json")
        return read_problem_text(read_text(path), name=name, file=path)
    resource = bundled_resource(path)
    if resource is None:
        raise InputError(f"no such file or bundled problem (try one of: {_suggest(path)})",
                         file=path)
    key = path.removesuffix(".in").removeprefix("assays/")
    from dataclasses import replace

    problem = read_problem_text(resource.read_text("utf-8"), name=key, file=key)
    return replace(problem, source=f"bundled:{key}")


def _suggest(spec: str) -> str:
    names = bundled_names()
    stem = Path(spec).name
    close = [n for n in names if stem and stem.split("_")[0] in n] or names[:4] + ["..."]
    return ", ".join(close[:6]) + (", ..." if len(close) > 6 else "")


def load_solution(path: str | os.PathLike) -> Solution:
    """A solution from a ``dmfb-solution/1`` JSON file (structure checked, not the routes)."""
    return read_solution_json(read_text(path), file=os.fspath(path))


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` via a temp file in the same folder and ``os.replace``.

    A crash or error never leaves a partial file at ``path``.
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise InputError("no such directory for the output file", file=os.fspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def save_solution(solution: Solution, path: str | os.PathLike) -> None:
    """Write ``solution`` as ``dmfb-solution/1`` JSON, atomically."""
    atomic_write_text(path, write_solution_json(solution))


def save_problem(problem: Problem, path: str | os.PathLike, format: str = "json") -> None:
    """Write ``problem`` as ``format`` (``json``, ``assay`` or ``suite``), atomically."""
    atomic_write_text(path, write_problem_text(problem, format))


__all__ = [
    "atomic_write_text",
    "bundled_names",
    "bundled_resource",
    "load_problem",
    "load_solution",
    "read_text",
    "save_problem",
    "save_solution",
]
