"""The shipped safety file of each twin task lets its taught motions through: every TCP
position of its lessons lies inside the arm's reach box, with a margin (3 cm in x and y,
1.5 cm in z), so a policy that reproduces the demonstrations is not clamped short of them (a
HandOver box kept StoreItem's right hand 15 cm above the item it had to pick)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import tomllib

from dynamac_twin.benchmark import safety_file
from dynamac_twin.control import Mode
from dynamac_twin.scene import SceneSpec
from dynamac_twin.tasks import TASKS, task
from dynamac_twin.teacher import Teacher, teach
from dynamac_twin.world import World

MARGIN = np.array([0.03, 0.03, 0.015])


@pytest.mark.parametrize("name", sorted(TASKS))
def test_every_taught_tcp_lies_inside_the_tasks_reach_boxes(name):
    boxes = tomllib.loads(safety_file(name).read_text())["workspaces"]
    t = task(name)
    w = World(SceneSpec(bodies=t.bodies(), camera=False))
    outside: list[str] = []
    for seed in range(3):
        rng = np.random.default_rng(seed)
        inst = t.sample(rng)
        w.reset()
        t.place(w, inst)
        mujoco.mj_forward(w.model, w.data)
        for a in w.arms.values():
            a.mode = Mode.GRAVITY
        teacher = Teacher(w, t.lesson(w, inst, rng), rng)

        def check(seed=seed):
            for arm in w.arms:
                p, _ = w.tcp(arm)
                lo = np.array(boxes[arm]["min"]) + MARGIN
                hi = np.array(boxes[arm]["max"]) - MARGIN
                if np.any(p < lo) or np.any(p > hi):
                    outside.append(f"seed {seed} {arm} at {np.round(p, 3)} (t {w.time:.2f})")

        assert teach(w, teacher, on_tick=check)
    assert not outside, f"{safety_file(name).name}: " + "; ".join(outside[:5])
