"""Synthesis of a sequencing graph: schedule, bind and place, route, actuate, check.

>>> from dmfb.formats.bioassay_json import load_assay, load_architecture
>>> from scheduler.synthesis import synthesize
>>> r = synthesize(load_assay("ivd_2x2"), load_architecture("ivd"), scheduler="list",
...                router="astar")
>>> r.schedule.makespan, r.schedule.status, r.violations
(14, 'optimal', [])
"""

from scheduler.synthesis.driver import SCHEDULERS, Synthesis, synthesize
from scheduler.synthesis.flow import build_actuation, motion, place, routing_steps
from scheduler.synthesis.schedule import (
    bind,
    candidates,
    cpsat_schedule,
    durations,
    list_schedule,
    lower_bounds,
)

__all__ = [
    "SCHEDULERS",
    "Synthesis",
    "bind",
    "build_actuation",
    "candidates",
    "cpsat_schedule",
    "durations",
    "list_schedule",
    "lower_bounds",
    "motion",
    "place",
    "routing_steps",
    "synthesize",
]
