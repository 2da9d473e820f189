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

__all__ = ["Model", "Policy", "dynabench"]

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


from . import dynabench  # noqa: E402  (registers the environments; needs Policy above)
