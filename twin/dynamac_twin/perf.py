"""`python -m dynamac_twin.perf`: what docs/twin.md reports about the twin itself.

- the physics with both arms' controllers, steps per second;
- teaching one HandOver demonstration, without and with the ROS 2 node publishing, as a
  multiple of real time;
- the Cartesian impedance controller's tracking error: 1 s after a 10 cm step, and while it
  follows an equilibrium that moves at 0.1, 0.25 and 0.4 m/s (the lag the runtime's
  2 cm wait and 5 mm settle thresholds meet).
"""

from __future__ import annotations

import argparse
import json
import time

import mujoco
import numpy as np

from .control import Gains, Mode
from .lab import Lab, LabOptions
from .ros.node import Rates
from .scene import SceneSpec
from .tasks import task
from .teacher import Teacher, teach
from .world import World


def steps_per_second(seconds: float = 3.0) -> float:
    t = task("handover")
    w = World(SceneSpec(bodies=t.bodies(), camera=False))
    w.reset()
    n = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        w.step(w.substeps)
        n += w.substeps
    return n / (time.perf_counter() - t0)


def teaching_rtf(network: bool, pose_hz: float = 100.0) -> float:
    t = task("handover")
    lab = Lab(t, LabOptions(domain=199, loopback=True, rates=Rates(pose_hz=pose_hz)),
              network=network)
    rng = np.random.default_rng([0, 0, 0])
    inst = t.sample(rng)
    lab.new_scene(inst)
    for a in lab.world.arms.values():
        a.mode = Mode.GRAVITY
    teacher = Teacher(lab.world, t.lesson(lab.world, inst, rng), rng)
    t0 = time.perf_counter()
    sim0 = lab.world.time
    teach(lab.world, teacher, on_tick=lab.publish)
    rtf = (lab.world.time - sim0) / (time.perf_counter() - t0)
    lab.close()
    return rtf


def tracking(gains: Gains) -> dict[str, float]:
    """Step and ramp errors of the right arm's TCP, metres."""
    w = World(SceneSpec(camera=False), gains)
    out = {}
    # Steps of the equilibrium, held: the error 1 s later (NaN: a reflex stopped the arm,
    # as a 10 cm step at 1000 N/m asks for more torque than a joint has).
    a = w.arms["right"]
    for cm in (2, 10):
        w.reset()
        p0, q0 = w.tcp("right")
        goal = p0 + np.array([0.0, cm / 100, 0.0])
        a.set_equilibrium(goal, q0, w.time)
        w.step(500)
        err = float(np.linalg.norm(w.tcp("right")[0] - goal))
        out[f"step_{cm}cm_after_1s"] = err if a.reflex is None else float("nan")
    for speed in (0.1, 0.25, 0.4):
        w.reset()
        p0, q0 = w.tcp("right")
        direction = np.array([0.0, 1.0, 0.0])
        dur = 0.2 / speed
        errs = []
        for k in range(int(dur * 100)):
            t = (k + 1) * 0.01
            ref = p0 + direction * speed * t
            a.set_equilibrium(ref, q0, w.time)
            w.step(5)
            if t > 0.3:  # past the start transient
                errs.append(np.linalg.norm(w.tcp("right")[0] - ref))
        out[f"ramp_{speed}_m_s_max"] = float(max(errs))
        # Settling after the ramp stops: error 0.2 s later.
        w.step(100)
        out[f"ramp_{speed}_m_s_after_0.2s"] = float(np.linalg.norm(w.tcp("right")[0] - ref))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m dynamac_twin.perf", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--json", action="store_true", help="one JSON object instead of lines")
    a = p.parse_args(argv)
    res = {
        "mujoco": mujoco.__version__,
        "steps_per_s": steps_per_second(),
        "teach_rtf_no_network": teaching_rtf(False),
        "teach_rtf_network_100hz": teaching_rtf(True, 100.0),
        "teach_rtf_network_250hz": teaching_rtf(True, 250.0),
        "tracking_default": tracking(Gains()),
        "tracking_no_feedforward": tracking(Gains(feedforward=False)),
        "tracking_franka_example_150": tracking(Gains(translational=150.0, rotational=10.0,
                                                      feedforward=False)),
    }
    if a.json:
        print(json.dumps(res, indent=1))
    else:
        for k, v in res.items():
            if isinstance(v, dict):
                print(k + ":")
                for kk, vv in v.items():
                    print(f"  {kk}: {vv * 1000:.1f} mm")
            elif isinstance(v, float):
                print(f"{k}: {v:.1f}")
            else:
                print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
