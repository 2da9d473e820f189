"""The paper's four bimanual real-world tasks on the twin.

A task says what is on the table (`bodies`), how an instance is randomised (`sample`), how a
person demonstrates it (`lesson`: the legs of the guided motion, per arm), and when it
succeeded, from the physics alone (`judge`). Task names are the command line's: `store_item`,
`handover`, `sweep_blocks`, `lift_jointly`; none is a DynaBench task name, so the two are
never confused.
"""

from __future__ import annotations

from .base import Instance, Task, Verdict
from .handover import HandOver
from .lift_jointly import LiftJointly
from .store_item import StoreItem
from .sweep_blocks import SweepBlocks

TASKS: dict[str, type[Task]] = {
    "store_item": StoreItem,
    "handover": HandOver,
    "sweep_blocks": SweepBlocks,
    "lift_jointly": LiftJointly,
}


def task(name: str) -> Task:
    """The task called `name`, or a ValueError listing the ones there are."""
    try:
        return TASKS[name]()
    except KeyError:
        raise ValueError(f"unknown twin task {name!r}; tasks: {', '.join(sorted(TASKS))}") from None


__all__ = ["TASKS", "Instance", "Task", "Verdict", "task"]
