"""How fast DynaBench runs from Python: environment steps per second for one env (a policy
that holds still, so the figure is the environment's), and the cost of `dynamac.Policy.step`
(both arms of a handover model) beside the Rust step's criterion figure in docs/perf.md.

    python python/bench/steps.py MODEL [SECONDS]
"""

import sys
import time

import dynamac
import numpy as np
from dynamac import dynabench


def env_steps_per_s(seconds: float) -> float:
    env = dynabench.make("handover", "static")
    obs, _ = env.reset(seed=0)
    hold = {a: {"target": obs["ee"][a].copy(), "gripper": np.array([0.08])} for a in env.arms}
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        obs, _, terminated, truncated, _ = env.step(hold)
        n += 1
        if terminated or truncated:
            env.reset()
    return n / (time.perf_counter() - t0)


def policy_step_us(model_path: str, seconds: float) -> float:
    model = dynamac.Model.load(model_path)
    env = dynabench.make(model.task, "static")
    obs, _ = env.reset(seed=0)
    policy = dynamac.Policy(model)
    policy.reset(obs)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        policy.step(obs)
        n += 1
    return (time.perf_counter() - t0) / n * 1e6


def main() -> None:
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 3.0
    for _ in range(3):
        print(f"env steps/s (handover, static, one env): {env_steps_per_s(seconds):,.0f}")
    for _ in range(3):
        print(f"dynamac.Policy.step from Python: {policy_step_us(sys.argv[1], seconds):.1f} µs")


if __name__ == "__main__":
    main()
