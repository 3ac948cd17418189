"""Load and save problems and solutions: bundled benchmark names or files in any format.

``load_problem`` takes a bundled name (``in-vitro_1``, ``suite1/test_24_24_3``,
``suite2/benchmark_7_minsik``, ``examples/entropy_fig1``) or a path, and detects the format
from the content.

Writing files (use these everywhere, never ``open(path, "w")`` on a user's output path):

* ``check_output_path(path, suffixes=(".png", ".svg"))``: call it *before any work*; raises
  :class:`~dmfb.errors.InputError` naming the path for a directory, a missing or unwritable
  folder, an unwritable file or an unsupported extension.
* ``with atomic_output(path) as tmp: fig.savefig(tmp)``: the one atomic writer. ``tmp`` is
  a temp file next to the target; it replaces the target only when the block ends normally,
  and is removed on any exception (``KeyboardInterrupt`` and SIGTERM included: ``dmfb.cli``
  turns SIGTERM into :class:`~dmfb.errors.Terminated`). Symlinks and special files
  (``/dev/null``, a FIFO) are written through, not replaced. ``OSError`` -> ``InputError``.
* ``atomic_write_text(path, text)`` / ``atomic_write_bytes(path, data)``: the same, in one call.

>>> p = load_problem("in-vitro_2")
>>> p.width, p.height, len(p.subproblems), p.timing_constraint
(14, 14, 15, 20)
>>> "suite2/benchmark_7_minsik" in bundled_names()
True
"""

from __future__ import annotations

import os
import re
import shutil
import stat
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from functools import cache
from importlib.resources import files
from importlib.resources.abc import Traversable
from pathlib import Path

from dmfb.errors import InputError, Terminated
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


MAX_INPUT_BYTES = 64 * 1024 * 1024
"""The largest input file read (the biggest bundled benchmark is under 100 kB)."""


def read_text(path: str | os.PathLike) -> str:
    """The UTF-8 text of ``path`` (a BOM is dropped), or :class:`InputError` naming it.

    At most :data:`MAX_INPUT_BYTES` are read, so ``/dev/zero`` or a runaway pipe is refused
    instead of filling the memory.
    """
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_INPUT_BYTES + 1)
        if len(data) > MAX_INPUT_BYTES:
            raise InputError(f"file too large: more than {MAX_INPUT_BYTES:,} bytes",
                             file=os.fspath(path))
        return data.decode("utf-8-sig").replace("\r\n", "\n").replace("\r", "\n")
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


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _stat(path: str) -> os.stat_result | None:
    try:
        return os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError as exc:
        raise InputError(f"cannot use as output: {exc.strerror}", file=path) from None


def _why(exc: OSError) -> str:
    return exc.strerror or str(exc) or exc.__class__.__name__


def check_output_path(path: str | os.PathLike, suffixes: Sequence[str] | None = None) -> Path:
    """Check before any work that ``path`` can be written; raise :class:`InputError` if not.

    Refused, naming the path: an empty name, a directory (or a name ending in ``/``), a
    missing or unwritable folder, an existing file that is not writable, and (when
    ``suffixes`` is given, e.g. ``(".png", ".svg")``) an extension not in ``suffixes``
    (compared case-insensitively). Special files (``/dev/null``, a FIFO) and symlinks to
    writable places pass: :func:`atomic_output` writes through them. Returns ``Path(path)``.
    """
    given = os.fspath(path)
    if not given.strip():
        raise InputError("empty output file name")
    real = os.path.realpath(given)
    st = _stat(real)
    if given.endswith(("/", os.sep)) or (st is not None and stat.S_ISDIR(st.st_mode)):
        raise InputError("is a directory, expected a file name", file=given)
    special = st is not None and not stat.S_ISREG(st.st_mode)
    if suffixes and not special:
        suffix = Path(given).suffix.lower()
        allowed = tuple(s.lower() for s in suffixes)
        if suffix not in allowed:
            raise InputError(f"unsupported extension {suffix or '(none)'!r}: use one of "
                             f"{', '.join(allowed)}", file=given)
    if st is None:
        folder = os.path.dirname(real) or "."
        shown = os.path.dirname(given) or "."
        if not os.path.isdir(folder):
            raise InputError(f"no such directory for the output file: {shown}", file=given)
        if not os.access(folder, os.W_OK | os.X_OK):
            raise InputError(f"cannot write in directory {shown} (permission denied)",
                             file=given)
    elif not os.access(real, os.W_OK):
        raise InputError("the file is not writable (permission denied)", file=given)
    return Path(given)


@contextmanager
def atomic_output(path: str | os.PathLike, *, suffix: str | None = None) -> Iterator[str]:
    """Yield a temp file name to write; on success it becomes ``path``, on any error it goes.

    The temp file sits in the target's folder (same suffix unless ``suffix`` is given) and
    replaces the target with ``os.replace`` only after the body returned, so an error, a
    ``KeyboardInterrupt`` or SIGTERM (which :mod:`dmfb.cli` turns into an exception) never
    leaves a partial file or a stray temp file, and the old file stays intact. A symlink is
    followed: its target is replaced, the link stays. A special file (``/dev/null``, a FIFO,
    a terminal) is written through, never replaced. An existing file keeps its permission
    bits; a new one gets ``0o666 & ~umask``. ``OSError`` becomes :class:`InputError`.

    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_output(d / "a.txt") as tmp:
    ...     _ = pathlib.Path(tmp).write_text("hi")
    >>> sorted(p.name for p in d.iterdir()), (d / "a.txt").read_text()
    (['a.txt'], 'hi')
    """
    given = os.fspath(path)
    if not given.strip():
        raise InputError("empty output file name")
    real = os.path.realpath(given)
    st = _stat(real)
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise InputError("is a directory, expected a file name", file=given)
    special = st is not None and not stat.S_ISREG(st.st_mode)
    folder = os.path.dirname(real) or "."
    if not special and not os.path.isdir(folder):
        raise InputError(f"no such directory for the output file: "
                         f"{os.path.dirname(given) or '.'}", file=given)
    name = os.path.basename(real)
    tail = suffix if suffix is not None else Path(name).suffix
    tmp: str | None = None
    try:
        try:
            fd, tmp = tempfile.mkstemp(dir=None if special else folder,
                                       prefix=f".{Path(name).stem}.", suffix=tail)
            _LIVE_TEMPS.add(tmp)
            os.close(fd)
        except OSError as exc:
            raise InputError(f"cannot write in {os.path.dirname(given) or '.'}: {_why(exc)}",
                             file=given) from None
        yield tmp
        if PENDING_INTERRUPT:
            # A signal arrived but its exception was swallowed (a destructor, a C callback):
            # an interrupted command must not leave its output, complete-looking or not.
            raise Terminated() if PENDING_INTERRUPT[0] == 143 else KeyboardInterrupt()
        try:
            if special:
                with open(tmp, "rb") as src, open(real, "wb") as dst:
                    shutil.copyfileobj(src, dst)
            else:
                fd = os.open(tmp, os.O_RDONLY)
                try:
                    os.fsync(fd)
                finally:
                    os.close(fd)
                os.chmod(tmp, stat.S_IMODE(st.st_mode) if st is not None
                         else 0o666 & ~_umask())
                os.replace(tmp, real)
                _LIVE_TEMPS.discard(tmp)
                tmp = None
        except OSError as exc:
            raise InputError(f"cannot write: {_why(exc)}", file=given) from None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            _LIVE_TEMPS.discard(tmp)


PENDING_INTERRUPT: list[int] = []
"""Set by :mod:`dmfb.cli`'s signal handler (``[130]`` or ``[143]``): no output is committed."""

_LIVE_TEMPS: set[str] = set()
"""Temp files of :func:`atomic_output` blocks still open (for :func:`remove_temp_files`)."""


def remove_temp_files() -> None:
    """Delete the temp files of every open :func:`atomic_output` block.

    For a last-resort exit (``os._exit`` after an interrupt that a library swallowed), where
    no ``finally`` block will run.
    """
    for tmp in list(_LIVE_TEMPS):
        try:
            os.unlink(tmp)
        except OSError:
            pass
        _LIVE_TEMPS.discard(tmp)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` through :func:`atomic_output` (no partial file, ever)."""
    with atomic_output(path) as tmp:
        try:
            with open(tmp, "wb") as fh:
                fh.write(data)
        except OSError as exc:
            raise InputError(f"cannot write: {_why(exc)}", file=os.fspath(path)) from None


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` through :func:`atomic_output`."""
    atomic_write_bytes(path, text.encode("utf-8"))


def save_solution(solution: Solution, path: str | os.PathLike) -> None:
    """Write ``solution`` as ``dmfb-solution/1`` JSON, atomically."""
    atomic_write_text(path, write_solution_json(solution))


def save_problem(problem: Problem, path: str | os.PathLike, format: str = "json") -> None:
    """Write ``problem`` as ``format`` (``json``, ``assay`` or ``suite``), atomically."""
    atomic_write_text(path, write_problem_text(problem, format))


__all__ = [
    "atomic_output",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_path",
    "remove_temp_files",
    "bundled_names",
    "bundled_resource",
    "load_problem",
    "load_solution",
    "read_text",
    "save_problem",
    "save_solution",
]
