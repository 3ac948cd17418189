"""Single-agent grid path planning: IACA, Ant System, Ant Colony System, exact references.

>>> sorted(PLANNERS)
['acs', 'as', 'iaca']
"""

from aco.baselines import AntColonySystem, AntSystem
from aco.iaca import IACA

__all__ = ["PLANNERS"]

PLANNERS = {"iaca": IACA, "as": AntSystem, "acs": AntColonySystem}
"""The ant-colony planners by their short names (the names the CLI and campaigns use)."""
