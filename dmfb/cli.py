"""The ``dmfb`` command line: one subcommand per module in :mod:`dmfb.commands`.

Each command module defines ``register(subparsers)``, which adds its parser and sets
``func(args) -> int``. Heavy imports (matplotlib, ortools) happen inside ``func``.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings
from collections.abc import Sequence

from dmfb.errors import InputError, RoutingError

COMMANDS = ("plan", "info", "validate", "stats", "show", "animate", "export", "route", "batch",
            "report", "view")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="dmfb",
        description="Droplet routing on digital microfluidic biochips; ant-colony path planning.",
    )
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


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)

    def one_line(message, category, filename, lineno, file=None, line=None) -> None:
        print(f"dmfb {args.command}: warning: {message}", file=sys.stderr)

    try:
        with warnings.catch_warnings():
            warnings.showwarning = one_line
            return int(args.func(args) or 0)
    except InputError as exc:
        print(f"dmfb {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except RoutingError as exc:
        print(f"dmfb {args.command}: failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"dmfb {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader (e.g. ``| head``) went away: stop quietly, as Unix tools do.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
