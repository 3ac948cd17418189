"""The ``dmfb`` command line: one subcommand per module in :mod:`dmfb.commands`.

Each command module defines ``register(subparsers)``, which adds its parser and sets
``func(args) -> int``. Heavy imports (matplotlib, ortools) happen inside ``func``. To add a
command, add its module name to :data:`COMMANDS`.

:func:`main` is the one place that turns outcomes into exit statuses, each with one line on
stderr (``dmfb CMD: ...``) and never a traceback:

====  ==========================================================================
0     success (``func`` returned 0)
1     an honest failure: ``RoutingError``, or ``func`` returned 1 (e.g. invalid solution)
2     bad input: ``InputError`` (also argparse usage errors and ``MemoryError``)
70    a bug: any other exception (``DMFB_TRACEBACK=1`` shows its traceback)
130   Ctrl-C (``KeyboardInterrupt``)
141   the reader of stdout went away (``BrokenPipeError``)
143   SIGTERM: while a command runs, SIGTERM raises :class:`dmfb.errors.Terminated`
      (a ``KeyboardInterrupt``), so ``finally`` blocks and :func:`dmfb.io.atomic_output`
      clean up and no partial file is left; the CLI prints ``dmfb CMD: interrupted``
====  ==========================================================================

An interrupt that a library swallows (an exception raised inside a destructor or a C
callback is only printed as "Exception ignored") still ends the command: no
:func:`dmfb.io.atomic_output` commits after it, the status is 130 / 143 even if the command
then returns, and if it has not unwound :data:`GRACE_S` seconds after the signal, the open
temp files are removed and the process exits at once with that status.

>>> main(["--version"]) == 0  # doctest: +ELLIPSIS
dmfb ...
True
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import threading
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

from dmfb.errors import InputError, RoutingError, Terminated

COMMANDS = ("plan", "info", "validate", "stats", "show", "animate", "export", "route", "batch",
            "report", "view", "synth")


def version() -> str:
    """The installed version of the ``dmfb-aco`` package (``"unknown"`` if not installed)."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as _version

    try:
        return _version("dmfb-aco")
    except PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        return "unknown"


class OneLineParser(argparse.ArgumentParser):
    """An argparse parser whose usage errors are one line, like every other error.

    ``dmfb show: error: argument --dpi: must be between 10 and 600, got 0 (see dmfb show
    --help)``, exit 2; subcommand parsers inherit the class.
    """

    def error(self, message: str):
        """Print one line naming the parser's command and exit 2."""
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered."""
    parser = OneLineParser(
        prog="dmfb",
        description="Droplet routing on digital microfluidic biochips; ant-colony path planning.",
    )
    parser.add_argument("--version", action="version", version=f"dmfb {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"dmfb.commands.{name}")
        except ModuleNotFoundError as exc:  # pragma: no cover - only while a command is unbuilt
            if exc.name != f"dmfb.commands.{name}":
                raise
            continue
        module.register(sub)
    return parser


GRACE_S = 3.0
"""Seconds an interrupted command has to unwind before it is ended anyway (see below)."""

_state: dict = {"command": "dmfb", "watchdog": None}


def _on_signal(signum, frame) -> None:
    """Raise the interrupt, and arm a last resort in case a library swallows it.

    An exception raised inside a destructor or a C callback is printed as "Exception
    ignored" and dropped, and some native code does not return for long; so the first
    signal also starts a timer: if the command has not unwound after :data:`GRACE_S`
    seconds, the open atomic writes' temp files are removed, the line is printed and the
    process exits with 130 / 143 at once.
    """
    from dmfb.io import PENDING_INTERRUPT

    if _state["watchdog"] is None:
        code = 143 if signum == signal.SIGTERM else 130
        PENDING_INTERRUPT[:] = [code]
        timer = threading.Timer(GRACE_S, _force_exit, args=(code,))
        timer.daemon = True
        timer.start()
        _state["watchdog"] = timer
    raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def _force_exit(code: int) -> None:
    from dmfb.io import remove_temp_files

    remove_temp_files()
    try:
        os.write(2, f"{_state['command']}: interrupted\n".encode())
    finally:
        os._exit(code)


def _disarm() -> int | None:
    """Stop the last-resort timer; the pending interrupt's exit status, if any."""
    from dmfb.io import PENDING_INTERRUPT

    timer = _state["watchdog"]
    if timer is not None:
        timer.cancel()
        _state["watchdog"] = None
    code = PENDING_INTERRUPT[0] if PENDING_INTERRUPT else None
    PENDING_INTERRUPT.clear()
    return code


@contextmanager
def interruptible() -> Iterator[None]:
    """While inside: SIGTERM raises :class:`Terminated`, Ctrl-C raises ``KeyboardInterrupt``.

    Both handlers are ours for the duration (a library may have replaced Python's SIGINT
    handler), with the last-resort timer of :func:`_on_signal`; the previous handlers are
    restored on exit. Outside the main thread (where signal handlers cannot be set) this
    does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old_term = signal.signal(signal.SIGTERM, _on_signal)
    old_int = signal.signal(signal.SIGINT, _on_signal)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old_term)
        signal.signal(signal.SIGINT, old_int)


@contextmanager
def _ignoring_signals() -> Iterator[None]:
    """While reporting an interrupt, a second one must not add a traceback."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (see the table in the module docstring)."""
    try:
        return _main(argv)
    finally:
        _disarm()


def _main(argv: Sequence[str] | None) -> int:
    command = "dmfb"
    try:
        with interruptible():
            parser = build_parser()
            try:
                args = parser.parse_args(argv)
            except SystemExit as exc:  # --help, --version, usage errors (argparse: exit 2)
                return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
            command = f"dmfb {args.command}"
            _state["command"] = command

            def one_line(message, category, filename, lineno, file=None, line=None) -> None:
                print(f"{command}: warning: {message}", file=sys.stderr)

            with warnings.catch_warnings():
                warnings.showwarning = one_line
                status = int(args.func(args) or 0)
            swallowed = _disarm()
            if swallowed is not None:  # a library ate the KeyboardInterrupt: still interrupted
                print(f"{command}: interrupted", file=sys.stderr)
                return swallowed
            return status
    except InputError as exc:
        print(f"{command}: error: {exc}", file=sys.stderr)
        return 2
    except RoutingError as exc:
        print(f"{command}: failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        with _ignoring_signals():
            _disarm()
            print(f"{command}: interrupted", file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130
    except BrokenPipeError:
        # The reader (e.g. ``| head``) went away: stop quietly, as Unix tools do.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except MemoryError:
        print(f"{command}: error: out of memory (the problem is too large for this machine)",
              file=sys.stderr)
        return 2
    except Exception as exc:
        return _bug(command, exc)


def _bug(command: str, exc: BaseException) -> int:
    """An unexpected exception: one line (a traceback with ``DMFB_TRACEBACK=1``), exit 70."""
    if os.environ.get("DMFB_TRACEBACK"):
        import traceback

        traceback.print_exception(exc)
    text = str(exc).splitlines()[0] if str(exc) else ""
    print(f"{command}: internal error: {type(exc).__name__}: {text} (a bug: please report "
          "the command line; DMFB_TRACEBACK=1 shows where)", file=sys.stderr)
    return 70


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
