"""What every twin task provides."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from ..conditions import Perturbation
from ..scene import Body
from ..teacher import Leg
from ..world import World


@dataclass
class Instance:
    """One randomised scene: object poses (world, (pos, quat wxyz)) and task parameters."""

    objects: dict[str, tuple[np.ndarray, np.ndarray]]
    params: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass
class Verdict:
    """A judged state: success, or the reason it is not one."""

    success: bool
    reason: str = ""
    #: Where things stand, for tracing a failure (not part of the reason, which the bench
    #: counts across episodes).
    detail: str = ""


class Task(ABC):
    name: str
    arms: tuple[str, ...] = ("left", "right")
    #: Objects a motion-capture system tracks, published under /objects/<name>/pose.
    tracked: tuple[str, ...] = ()
    #: n-fold symmetry of a tracked object about its z axis (absent: none).
    symmetries: dict[str, int] = {}
    #: The parallel jaws may grasp either way round.
    jaw_symmetry: int = 2
    #: Seconds a served episode may last.
    time_limit: float = 30.0
    #: Seconds the success state must hold before an episode counts as a success.
    success_hold: float = 1.0

    @abstractmethod
    def bodies(self) -> list[Body]:
        """The task's objects as MJCF bodies."""

    @abstractmethod
    def sample(self, rng: np.random.Generator) -> Instance:
        """A random instance, as the paper randomises object poses between instances."""

    def place(self, world: World, inst: Instance) -> None:
        """Puts the instance's objects where it says."""
        for name, (pos, quat) in inst.objects.items():
            world.set_object(name, pos, quat)

    @abstractmethod
    def lesson(
        self, world: World, inst: Instance, rng: np.random.Generator
    ) -> dict[str, list[Leg]]:
        """How a person guides each arm through the task."""

    def held(self, world: World, arm: str) -> str | None:
        """The tracked object in `arm`'s hand (both pads on it), or None."""
        return next((o for o in self.tracked if o in world.objects and world.holding(arm, o)),
                    None)

    def observe(self, world: World) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The true poses of the tracked objects, before the tracker's errors."""
        return {o: world.object_pose(o) for o in self.tracked}

    @abstractmethod
    def judge(self, world: World) -> Verdict:
        """Success from the physics, at the end of an episode."""

    def conditions(self) -> tuple[str, ...]:
        """The conditions that make sense for this task."""
        return ("static",)

    def perturbation(self, condition: str, rng: np.random.Generator) -> Perturbation:
        """The disturbance of one episode in `condition`, drawn from `rng`."""
        if condition not in self.conditions():
            raise ValueError(f"task {self.name} has no condition {condition!r}; it has "
                             f"{', '.join(self.conditions())}")
        return Perturbation()

    def failed_early(self, world: World) -> str | None:
        """A state no episode recovers from (an object on the floor), or None."""
        return None
