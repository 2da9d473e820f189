"""The behaviour-cloning baseline of python/examples runs end to end through the environments."""

import importlib.util
from pathlib import Path

import dynamac
from dynamac import dynabench

EXAMPLE = Path(__file__).parent.parent / "examples" / "bc_baseline.py"


def load():
    spec = importlib.util.spec_from_file_location("bc_baseline", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_behaviour_cloning_trains_and_is_scored_beside_dynamac():
    bc_baseline = load()
    demos = dynabench.demonstrations("handover", 5, 0)
    env = dynabench.make("handover")
    bc = bc_baseline.BehaviourCloning(demos, env.arms, env.frames)
    rate = bc_baseline.evaluate(bc, bc.reset, "handover", "static", 2, 1)
    assert 0.0 <= rate <= 1.0
    policy = dynamac.Policy(dynamac.train(demos, "handover"))
    assert bc_baseline.evaluate(policy.step, policy.reset, "handover", "static", 2, 1) == 1.0
