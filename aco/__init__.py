"""Single-agent grid path planning: IACA, Ant System, Ant Colony System, exact references.

>>> import aco
>>> sorted(aco.PLANNERS)
['acs', 'as', 'iaca']
"""

from __future__ import annotations

__all__ = ["PLANNERS"]


def __getattr__(name: str):
    """``PLANNERS``: the ant-colony planners by their short names (the names the CLI and
    campaigns use), built on first use so that importing ``aco.grid`` stays light."""
    if name == "PLANNERS":
        from aco.baselines import AntColonySystem, AntSystem
        from aco.iaca import IACA

        return {"iaca": IACA, "as": AntSystem, "acs": AntColonySystem}
    raise AttributeError(f"module 'aco' has no attribute {name!r}")
