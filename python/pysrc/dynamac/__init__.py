"""DynaMAC from Python: load a model file, run its policy, and evaluate any policy on DynaBench.

    import dynamac
    model = dynamac.Model.load("models/handover.dynamac.json")
    policy = dynamac.Policy(model)
    policy.reset(obs)
    action = policy.step(obs)

Observations and actions are dicts of numpy arrays keyed by arm and frame name (docs/python.md):

- observation: ``{"ee": {arm: pose}, "gripper": {arm: [opening]}, "frames": {name: pose}}``;
- action: ``{arm: {"target": pose, "gripper": [opening]}}``;

a pose is 7 float64 ``[x, y, z, qw, qx, qy, qz]`` in the world (metres, unit quaternion, w
first), an opening metres between the jaws. ``dynamac.dynabench`` holds the gymnasium
environments, which speak the same layout.
"""

from __future__ import annotations

import numpy as np

from . import _native

__all__ = ["Model", "Policy", "dynabench", "train"]

Model = _native.Model


def _native_obs(obs):
    return {"ee": obs["ee"], "frames": obs["frames"]}


def as_action(command) -> dict:
    """A native command (lists) as an action of numpy arrays."""
    return {
        arm: {
            "target": np.asarray(c["target"], dtype=np.float64),
            "gripper": np.asarray([c["gripper"]], dtype=np.float64),
        }
        for arm, c in command.items()
    }


class Policy:
    """A model's policy runtime: what a robot runs, and what ``dynamac evaluate`` scores.

    It steps at the model's rate (``model.rate_hz``, 20 Hz for DynaBench): call ``step`` once
    per control period with the newest observation.
    """

    def __init__(self, model: Model):
        self._native = _native.Policy(model)

    def reset(self, obs) -> None:
        """Starts an episode from its first observation."""
        self._native.reset(_native_obs(obs))

    def step(self, obs) -> dict:
        """The action for this control period."""
        return as_action(self._native.step(_native_obs(obs)))

    @property
    def finished(self) -> bool:
        """Whether every arm has played its last skill to the end."""
        return self._native.finished


def _plain(demo) -> dict:
    def rows(x):
        return np.asarray(x, dtype=np.float64).tolist()

    return {
        "t": rows(demo["t"]),
        "ee": {a: rows(v) for a, v in demo["ee"].items()},
        "gripper": {a: rows(v) for a, v in demo["gripper"].items()},
        "frames": {f: rows(v) for f, v in demo["frames"].items()},
    }


def train(demos, task: str, method: str = "dynamac", rate_hz: float = 20.0,
          jaw_symmetry: int | None = None, symmetries: dict | None = None) -> Model:
    """Trains a model on demonstrations as ``dynabench.demonstrations`` gives them (times
    ``t``; per arm poses ``ee`` (n × 7) and ``gripper`` (n); per frame poses ``frames``).
    A DynaBench task's declarations (symmetric objects, the jaws' symmetry) are the
    defaults, as ``dynamac demo`` trains."""
    return _native.train([_plain(d) for d in demos], task, method, rate_hz, jaw_symmetry,
                         symmetries)


from . import dynabench  # noqa: E402  (registers the environments; needs Policy above)
