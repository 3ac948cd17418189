"""One module per ``dmfb`` subcommand; each defines ``register(subparsers)``.

``number_in`` builds the argparse type of a bounded numeric option:

>>> number_in(int, 10, 600)("150")
150
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def number_in(cast: type, lo: float, hi: float) -> Callable[[str], float]:
    """An argparse type: ``cast(text)``, finite and within ``[lo, hi]``, else a usage error."""
    kind = "an integer" if cast is int else "a number"

    def parse(text: str):
        try:
            value = cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {kind}, got {text!r}") from None
        if not math.isfinite(value) or not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be between {lo:g} and {hi:g}, got {text}")
        return value

    return parse
