"""JSON Schema files of the project's formats (``dmfb-problem/1``, ``dmfb-solution/1``).

>>> load_schema("solution")["title"]
'dmfb-solution/1'
"""

from __future__ import annotations

import json
from functools import cache
from importlib.resources import files


@cache
def load_schema(kind: str) -> dict:
    """The parsed JSON Schema ``kind`` (``"problem"`` or ``"solution"``)."""
    return json.loads(files(__name__).joinpath(f"{kind}.schema.json").read_text("utf-8"))
