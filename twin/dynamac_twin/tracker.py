"""A motion-capture system's view of the objects: the true poses, late, noisy, and now and
then missing, as a tracker delivers them.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from .geom import quat_mul


@dataclass(frozen=True)
class TrackerSpec:
    """How the tracker errs. The defaults are a lab's optical tracker: 1 mm and 0.5 deg of
    noise (standard deviations), 10 ms of latency, and a 50 ms gap about every 5 s."""

    noise_m: float = 0.001
    noise_deg: float = 0.5
    latency_s: float = 0.010
    gap_s: float = 0.050
    gaps_per_s: float = 0.2

    @classmethod
    def perfect(cls) -> TrackerSpec:
        return cls(0.0, 0.0, 0.0, 0.0, 0.0)


class Tracker:
    """Turns true object poses at sim time t into what the tracker reports at t."""

    def __init__(self, spec: TrackerSpec, rng: np.random.Generator):
        self.spec = spec
        self.rng = rng
        self._history: deque[tuple[float, dict[str, tuple[np.ndarray, np.ndarray]]]] = deque()
        self._gap_until = -math.inf
        self._last: tuple[float, dict[str, tuple[np.ndarray, np.ndarray]]] | None = None

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """A new scene: nothing of the old one is delayed into it. With `rng`, the scene's
        noise and gaps come from a stream of its own, so a scene's tracker errs the same
        whichever scenes a run served before it."""
        self._history.clear()
        self._gap_until = -math.inf
        self._last = None
        if rng is not None:
            self.rng = rng

    def observe(self, t: float, truth: dict[str, tuple[np.ndarray, np.ndarray]],
                dt: float) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The report at `t` (empty during a gap), given the truth at `t` and the time since
        the last call. Asked again at the same `t` (the lab re-publishes an instant while it
        waits for an answer, as often as wall time makes it), it gives the same report and
        draws nothing: what a run sees depends on sim time only, not on the machine's speed."""
        if self._last is not None and self._last[0] == t:
            return self._last[1]
        s = self.spec
        self._history.append((t, truth))
        while len(self._history) > 1 and self._history[1][0] <= t - s.latency_s:
            self._history.popleft()
        if s.gaps_per_s > 0.0 and self.rng.random() < s.gaps_per_s * dt:
            self._gap_until = t + s.gap_s
        if t < self._gap_until:
            self._last = (t, {})
            return {}
        seen = self._history[0][1]
        out = {}
        for name, (pos, quat) in seen.items():
            p = pos + self.rng.normal(0.0, s.noise_m, 3) if s.noise_m > 0 else pos
            q = quat
            if s.noise_deg > 0.0:
                v = self.rng.normal(0.0, math.radians(s.noise_deg), 3)
                a = float(np.linalg.norm(v))
                if a > 0.0:
                    dq = np.concatenate([[math.cos(a / 2)], math.sin(a / 2) * v / a])
                    q = quat_mul(quat, dq)
            out[name] = (p, q)
        self._last = (t, out)
        return out
