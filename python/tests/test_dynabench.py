"""DynaBench from Python: the environments are gymnasium's, and a DynaMAC model evaluated
through them scores exactly what `dynamac evaluate` scores, episode by episode."""

import csv
import subprocess

import dynamac
import gymnasium as gym
import numpy as np
import pytest
from dynamac import dynabench
from gymnasium.utils.env_checker import check_env


@pytest.mark.parametrize("task", dynabench.tasks())
def test_check_env_passes_on_every_task_and_condition(task):
    for condition in dynabench.conditions(task):
        env = dynabench.make(task, condition)
        check_env(env, skip_render_check=True)
        obs, info = env.reset(seed=3)
        assert env.observation_space.contains(obs), (task, condition)
        assert info["episode"] == 0


def test_registered_environments_make_and_vectorise():
    ids = [e for e in gym.registry if e.startswith("dynamac/")]
    assert len(ids) == sum(len(dynabench.conditions(t)) for t in dynabench.tasks())
    env = gym.make("dynamac/handover-smooth-v0")
    obs, _ = env.reset(seed=0)
    assert set(obs["ee"]) == {"left", "right"} and set(obs["frames"]) == {"cube"}
    envs = gym.make_vec("dynamac/lift_tray-static-v0", num_envs=2, vectorization_mode="sync")
    obs, _ = envs.reset(seed=0)
    envs.step(envs.action_space.sample())
    envs.close()


def test_holding_still_times_out_as_truncation_with_the_reason():
    env = dynabench.make("handover", "static")
    obs, _ = env.reset(seed=0)
    hold = {a: {"target": obs["ee"][a], "gripper": np.array([0.08])} for a in env.arms}
    steps = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(hold)
        steps += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and reward == 0.0
    assert info["failure"].startswith("timeout"), info
    assert not info["success"]


def test_resets_walk_the_episodes_of_one_evaluation_seed():
    env = dynabench.make("handover", "static")
    env.reset(seed=7)
    a = env.episode_seed
    _, info = env.reset()
    assert (a, env.episode_seed, info["episode"]) == (
        dynabench.episode_seed(7, 0),
        dynabench.episode_seed(7, 1),
        1,
    )
    first, _ = env.reset(seed=7)
    again, _ = dynabench.make("handover", "static").reset(seed=7)
    np.testing.assert_array_equal(first["frames"]["cube"], again["frames"]["cube"])


def evaluate_in_python(model, task, condition, episodes, seed):
    env = dynabench.make(task, condition)
    out = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed) if i == 0 else env.reset()
        policy = dynamac.Policy(model)
        policy.reset(obs)
        while True:
            obs, _, terminated, truncated, info = env.step(policy.step(obs))
            if terminated or truncated:
                out.append((info["success"], info["steps"], info["failure"] or ""))
                break
    return out


@pytest.mark.parametrize("which", ["handover_model", "static_frames_model"])
def test_a_model_scores_in_python_exactly_what_dynamac_evaluate_scores(
    binary, which, request, tmp_path
):
    path = request.getfixturevalue(which)
    episodes, seed = 6, 3
    table = tmp_path / "episodes.csv"
    subprocess.run(
        [str(binary), "evaluate", str(path), "--episodes", str(episodes),
         "--seed", str(seed), "--per-episode", str(table)],
        check=True,
        capture_output=True,
    )
    rows = list(csv.DictReader(table.open()))
    model = dynamac.Model.load(path)
    assert model.task == "handover" and model.arms == ["left", "right"]
    outcomes = set()
    for condition in dynabench.conditions("handover"):
        want = [
            (r["success"] == "true", int(r["steps"]), r["failure"].replace("'", '"'))
            for r in rows
            if r["condition"] == condition
        ]
        got = evaluate_in_python(model, "handover", condition, episodes, seed)
        got = [(s, n, f.replace("'", '"')) for s, n, f in got]
        assert got == want, condition
        outcomes |= {s for s, _, _ in got}
    if which == "static_frames_model":
        assert outcomes == {True, False}, "static frames should fail the moving scenes"


def test_a_damaged_model_file_raises_naming_the_problem(tmp_path, handover_model):
    bad = tmp_path / "bad.dynamac.json"
    bad.write_text(handover_model.read_text()[:200])
    with pytest.raises(ValueError, match="bad.dynamac.json"):
        dynamac.Model.load(bad)
    with pytest.raises(ValueError, match="missing.json"):
        dynamac.Model.load(tmp_path / "missing.json")
    model = dynamac.Model.load(handover_model)
    policy = dynamac.Policy(model)
    with pytest.raises(KeyError, match="frames"):
        policy.reset({"ee": {}})
    with pytest.raises(ValueError, match="7 numbers"):
        policy.reset({"ee": {"left": [0, 0, 0]}, "frames": {}})


def success_rate(model, task, condition, episodes=10, seed=1):
    got = evaluate_in_python(model, task, condition, episodes, seed)
    return sum(s for s, _, _ in got) / len(got)


def test_a_model_trained_from_python_on_the_scripted_demos_solves_the_task():
    demos = dynabench.demonstrations("handover", 5, 0)
    assert len(demos) == 5 and demos[0]["ee"]["left"].shape[1] == 7
    assert demos[0]["frames"]["cube"].shape == (len(demos[0]["t"]), 7)
    model = dynamac.train(demos, "handover")
    assert model.task == "handover" and model.arms == ["left", "right"]
    assert success_rate(model, "handover", "smooth") >= 0.9
    frozen = dynamac.train(demos, "handover", method="static_frames")
    assert success_rate(frozen, "handover", "smooth") <= 0.1
    with pytest.raises(ValueError, match="unknown method"):
        dynamac.train(demos, "handover", method="nope")
    broken = dict(demos[0])
    broken["t"] = broken["t"][::-1]
    with pytest.raises(ValueError, match="demos\\[0\\]"):
        dynamac.train([broken], "handover")
