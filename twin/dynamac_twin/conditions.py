"""The evaluation conditions, defined from the paper's text before any result was seen.

- `static`: nothing is disturbed.
- `dynamic` ("perturbation of task objects"): an outside agent pushes a task object through
  the physics, mid-episode, by up to 10 cm: a hand that drags the object's centre along a
  minimum-jerk path to the displaced place, against friction and whatever holds it.
- `teleport`: the same displacement at once, as an object that somebody re-placed.
- `coordination_left` / `coordination_right` ("perturbation of robot"): that arm's path is
  displaced, and stays displaced: from the trigger on, its equilibrium pose is offset (eased
  in over 0.3 s, so no reflex trips). Only a policy that follows the other arm still meets it.

Each task says which conditions it has and their triggers (`Task.perturbation`); the draws
come from the episode's own random stream, so a condition's episodes are the same for every
method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .teacher import min_jerk
from .world import World

CONDITIONS = ("static", "dynamic", "teleport", "coordination_left", "coordination_right")


def horizontal(rng: np.random.Generator, lo: float, hi: float) -> np.ndarray:
    """A horizontal displacement in a uniformly random direction, |d| uniform in [lo, hi]."""
    a = rng.uniform(0.0, 2.0 * math.pi)
    r = rng.uniform(lo, hi)
    return np.array([r * math.cos(a), r * math.sin(a), 0.0])


def spherical(rng: np.random.Generator, lo: float, hi: float) -> np.ndarray:
    """A displacement in a uniformly random 3-D direction, |d| uniform in [lo, hi]."""
    v = rng.normal(size=3)
    return v / np.linalg.norm(v) * rng.uniform(lo, hi)


class Perturbation:
    """Acts on the world once per control period; returns the arms' path offsets."""

    #: When it acted (scene time, s), for the episode's log.
    fired_at: float | None = None

    def step(self, world: World) -> dict[str, np.ndarray]:
        return {}

    def describe(self) -> str:
        return "none"


@dataclass
class Push(Perturbation):
    """An outside hand drags `body` by `displacement` over `duration` from `start`, and
    lets go once the body is there.

    A spring-damper alone stops short wherever the spring's pull falls below static friction:
    the 8 kg cabinet ended 2.8 cm short of every push (62 % of the displacement on average).
    A person pushes on until the object is where it should go: once the path has arrived,
    an integral term adds what friction holds back. The hand lets go when the body rests
    within `reach` of the displaced place, or at `duration` + `settle` at the latest.
    """

    body: str
    start: float
    duration: float
    displacement: np.ndarray
    stiffness: float = 300.0
    damping: float = 20.0
    #: How fast the integral term grows once the path has arrived (stiffness / s).
    integral_rate: float = 10.0
    reach: float = 0.005
    settle: float = 1.0
    fired_at: float | None = None
    #: Where the body came to rest relative to where it started, once let go (m).
    moved: np.ndarray | None = None
    _origin: np.ndarray | None = None
    _integral: np.ndarray | None = None
    _last: float | None = None

    def step(self, world: World) -> dict[str, np.ndarray]:
        t = world.time
        if t < self.start or self.moved is not None:
            return {}
        p = world.object_pose(self.body)[0]
        if self._origin is None:
            self._origin = p.copy()
            self._integral = np.zeros(3)
            self.fired_at = t
        u = (t - self.start) / self.duration
        ref = self._origin + min_jerk(min(u, 1.0)) * self.displacement
        v = world.object_velocity(self.body)[:3]
        e = ref - p
        e[2] = 0.0
        arrived = u >= 1.0
        there = np.linalg.norm(e) < self.reach and np.linalg.norm(v[:2]) < 0.01
        if arrived and (there or t - self.start >= self.duration + self.settle):
            world.push(self.body, np.zeros(3))
            self.moved = p - self._origin
            return {}
        if arrived and self._last is not None:
            self._integral += e * (t - self._last)
        self._last = t
        f = self.stiffness * (e + self.integral_rate * self._integral) - self.damping * v
        f[2] = 0.0
        world.push(self.body, f)
        return {}

    def describe(self) -> str:
        text = f"push {self.body} by {np.linalg.norm(self.displacement) * 100:.1f} cm"
        if self.moved is not None:
            text += f" (it moved {np.linalg.norm(self.moved[:2]) * 100:.1f} cm)"
        return text


@dataclass
class Teleport(Perturbation):
    """`body` is displaced by `displacement` at `start`, at rest."""

    body: str
    start: float
    displacement: np.ndarray
    fired_at: float | None = None

    def step(self, world: World) -> dict[str, np.ndarray]:
        if self.fired_at is None and world.time >= self.start:
            pos, quat = world.object_pose(self.body)
            world.set_object(self.body, pos + self.displacement, quat)
            self.fired_at = world.time
        return {}

    def describe(self) -> str:
        return f"teleport {self.body} by {np.linalg.norm(self.displacement) * 100:.1f} cm"


@dataclass
class Displace(Perturbation):
    """`arm`'s path is offset by `offset` from the moment `trigger(world)` first holds."""

    arm: str
    trigger: object  # Callable[[World], bool]
    offset: np.ndarray
    ease: float = 0.3
    fired_at: float | None = None

    def step(self, world: World) -> dict[str, np.ndarray]:
        if self.fired_at is None:
            if not self.trigger(world):  # type: ignore[operator]
                return {}
            self.fired_at = world.time
        s = min_jerk((world.time - self.fired_at) / self.ease)
        return {self.arm: s * self.offset}

    def describe(self) -> str:
        return f"displace {self.arm}'s path by {np.linalg.norm(self.offset) * 100:.1f} cm"
