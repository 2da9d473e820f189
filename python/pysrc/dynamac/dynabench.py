"""DynaBench as gymnasium environments: every task in every condition, for any policy.

    import gymnasium as gym
    import dynamac
    env = dynamac.dynabench.make("handover", "smooth")   # or gym.make("dynamac/handover-smooth-v0")
    obs, info = env.reset(seed=1)
    obs, reward, terminated, truncated, info = env.step(action)

One ``step`` is one control period (50 ms, 20 Hz): the action is held while the physics runs
its steps, exactly as a DynaBench agent's command is. ``reset(seed=S)`` starts the episodes of
``dynamac evaluate MODEL --seed S``: the n-th ``reset()`` after it plays that evaluation's
episode n (seed ``episode_seed(S, n)``), so a run of N resets scores what ``--episodes N --seed S``
scores. ``info`` carries ``success``, ``failure`` (DynaBench's reason) and ``steps`` once the
episode ends; the reward is 1 on success and 0 otherwise. Success and task failures
terminate; the time limit truncates.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _native

__all__ = ["DynaBenchEnv", "conditions", "demonstrations", "episode_seed", "make", "tasks"]

episode_seed = _native.episode_seed


def tasks() -> list[str]:
    """DynaBench's tasks."""
    return list(_native.task_names())


def conditions(task: str) -> list[str]:
    """The conditions of a task."""
    return list(_native.task_info(task)["conditions"])


def demonstrations(task: str, n: int, seed: int = 0) -> list[dict]:
    """The task's scripted demonstrations, as ``dynamac demo --demos n --seed seed`` records
    them, at 100 Hz: per demo ``t`` (s), per arm ``ee`` (n × 7 poses) and ``gripper`` (n, m),
    per frame ``frames`` (n × 7): what DynaMAC trains on (``dynamac.train``)."""
    out = []
    for d in _native.demonstrations(task, n, seed):
        out.append(
            {
                "t": np.asarray(d["t"], dtype=np.float64),
                "ee": {a: np.asarray(v, dtype=np.float64) for a, v in d["ee"].items()},
                "gripper": {a: np.asarray(v, dtype=np.float64) for a, v in d["gripper"].items()},
                "frames": {f: np.asarray(v, dtype=np.float64) for f, v in d["frames"].items()},
            }
        )
    return out


def _pose_box() -> spaces.Box:
    low = np.array([-np.inf] * 3 + [-1.0] * 4)
    high = np.array([np.inf] * 3 + [1.0] * 4)
    return spaces.Box(low, high, dtype=np.float64)


class DynaBenchEnv(gym.Env):
    """One DynaBench task in one condition."""

    metadata = {"render_modes": []}

    def __init__(self, task: str = "handover", condition: str = "static", seed: int = 0):
        info = _native.task_info(task)
        if condition not in info["conditions"]:
            raise ValueError(
                f"task {task} has no condition {condition} (it has {', '.join(info['conditions'])})"
            )
        self.task, self.condition = task, condition
        self.arms, self.frames = list(info["arms"]), list(info["frames"])
        self.control_dt = float(info["control_dt"])
        opening = spaces.Box(0.0, np.inf, shape=(1,), dtype=np.float64)
        self.observation_space = spaces.Dict(
            {
                "ee": spaces.Dict({a: _pose_box() for a in self.arms}),
                "gripper": spaces.Dict({a: opening for a in self.arms}),
                "frames": spaces.Dict({f: _pose_box() for f in self.frames}),
            }
        )
        command = spaces.Box(0.0, float(info["gripper_open"]), shape=(1,), dtype=np.float64)
        self.action_space = spaces.Dict(
            {a: spaces.Dict({"target": _pose_box(), "gripper": command}) for a in self.arms}
        )
        self._base_seed = int(seed)
        self._next = 0
        self._episode = None
        self.episode_seed = None

    def _obs(self) -> dict:
        o = self._episode.observe()
        return {
            "ee": {a: np.asarray(o["ee"][a], dtype=np.float64) for a in self.arms},
            "gripper": {
                a: np.asarray([o["gripper"][a]], dtype=np.float64) for a in self.arms
            },
            "frames": {f: np.asarray(o["frames"][f], dtype=np.float64) for f in self.frames},
        }

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._base_seed, self._next = int(seed), 0
        if options and "episode" in options:
            self._next = int(options["episode"])
        self.episode_index = self._next
        self.episode_seed = episode_seed(self._base_seed, self._next)
        self._next += 1
        self._episode = _native.Episode(self.task, self.condition, self.episode_seed)
        # The episode's seed is a u64, which a vector env cannot stack into its int64 info
        # arrays: it is `env.episode_seed`, and `episode` its index.
        return self._obs(), {"episode": self.episode_index}

    def step(self, action):
        if self._episode is None:
            raise RuntimeError("call reset() before step()")
        command = {
            arm: {
                "target": [float(x) for x in np.asarray(a["target"]).reshape(7)],
                "gripper": float(np.asarray(a["gripper"]).reshape(-1)[0]),
            }
            for arm, a in action.items()
        }
        result = self._episode.act(command)
        obs = self._obs()
        if result is None:
            return obs, 0.0, False, False, {}
        timeout = (not result["success"]) and (result["failure"] or "").startswith("timeout")
        info = dict(result)
        info["episode"] = self.episode_index
        reward = 1.0 if result["success"] else 0.0
        return obs, reward, not timeout, timeout, info


def make(task: str, condition: str = "static", seed: int = 0) -> DynaBenchEnv:
    """The environment of ``task`` under ``condition`` whose first ``reset()`` plays episode 0
    of ``dynamac evaluate --seed seed``."""
    return DynaBenchEnv(task, condition, seed)


def _register() -> None:
    for t in tasks():
        for c in conditions(t):
            env_id = f"dynamac/{t}-{c}-v0"
            if env_id not in gym.registry:
                gym.register(
                    id=env_id,
                    entry_point="dynamac.dynabench:DynaBenchEnv",
                    kwargs={"task": t, "condition": c},
                    disable_env_checker=True,
                )


_register()
