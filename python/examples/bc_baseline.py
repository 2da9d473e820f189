"""A Python baseline on DynaBench: behaviour cloning with scikit-learn.

A k-nearest-neighbour regressor maps what the policy sees (both end-effectors, grippers and
the object poses, in the world) to the next control step's end-effector poses and grippers,
trained on the scripted demonstrations DynaMAC trains on (at its 20 Hz), and evaluated through
the gymnasium environments in every condition of a task, beside DynaMAC trained on the same
demonstrations. The first row of the paper's learned-policy comparison.

    python python/examples/bc_baseline.py [TASK] [EPISODES] [DEMOS] [SEED]
"""

import sys

import dynamac
import numpy as np
from dynamac import dynabench
from sklearn.neighbors import KNeighborsRegressor
from sklearn.preprocessing import StandardScaler

SUBSAMPLE = 5  # the demonstrations' 100 Hz to the policies' 20 Hz


def features(t, ee, gripper, frames, arms, names):
    parts = [t.reshape(-1, 1)] + [ee[a] for a in arms]
    parts += [gripper[a].reshape(-1, 1) for a in arms] + [frames[f] for f in names]
    return np.hstack(parts)


class BehaviourCloning:
    """Next poses and grippers from the time since the start and the current observation, by
    k nearest neighbours. Without the time it stalls where the demonstrations rest at their
    start (there the next pose is the current one)."""

    def __init__(self, demos, arms, frames, k=5):
        self.arms, self.frames = arms, frames
        xs, ys = [], []
        for d in demos:
            ee = {a: d["ee"][a][::SUBSAMPLE] for a in arms}
            gr = {a: d["gripper"][a][::SUBSAMPLE] for a in arms}
            fr = {f: d["frames"][f][::SUBSAMPLE] for f in frames}
            x = features(d["t"][::SUBSAMPLE] - d["t"][0], ee, gr, fr, arms, frames)
            nxt = np.hstack([np.hstack([ee[a], gr[a].reshape(-1, 1)]) for a in arms])
            xs.append(x[:-1])
            ys.append(nxt[1:])
        self.scaler = StandardScaler().fit(np.vstack(xs))
        self.knn = KNeighborsRegressor(n_neighbors=k, weights="distance")
        self.knn.fit(self.scaler.transform(np.vstack(xs)), np.vstack(ys))
        self.steps = 0

    def reset(self, obs):
        self.steps = 0

    def __call__(self, obs):
        t = np.array([self.steps * 0.05])
        self.steps += 1
        x = features(
            t,
            {a: obs["ee"][a][None] for a in self.arms},
            {a: obs["gripper"][a] for a in self.arms},
            {f: obs["frames"][f][None] for f in self.frames},
            self.arms,
            self.frames,
        )
        y = self.knn.predict(self.scaler.transform(x))[0]
        action = {}
        for i, a in enumerate(self.arms):
            p = y[8 * i : 8 * i + 8]
            q = p[3:7] / np.linalg.norm(p[3:7])
            # The demos record the measured opening (0.05 m on a held cube, 0.08 m open), not
            # the command: below fully open the demonstrator was closing or holding.
            grip = 0.08 if p[7] > 0.075 else 0.0
            action[a] = {"target": np.concatenate([p[:3], q]), "gripper": np.array([grip])}
        return action


def evaluate(act, reset, task, condition, episodes, seed):
    env = dynabench.make(task, condition)
    wins = 0
    for i in range(episodes):
        obs, _ = env.reset(seed=seed) if i == 0 else env.reset()
        reset(obs)
        while True:
            obs, reward, terminated, truncated, info = env.step(act(obs))
            if terminated or truncated:
                wins += info["success"]
                break
    return wins / episodes


def main() -> None:
    task = sys.argv[1] if len(sys.argv) > 1 else "handover"
    episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 20
    n_demos = int(sys.argv[3]) if len(sys.argv) > 3 else 5
    seed = int(sys.argv[4]) if len(sys.argv) > 4 else 0
    demos = dynabench.demonstrations(task, n_demos, seed)
    env = dynabench.make(task)
    bc = BehaviourCloning(demos, env.arms, env.frames)
    model = dynamac.train(demos, task)
    policy = dynamac.Policy(model)
    conditions = dynabench.conditions(task)
    print(f"| method ({task}, {n_demos} demos, {episodes} episodes, seed {seed + 1}) | "
          + " | ".join(conditions) + " |")
    print("|---" * (len(conditions) + 1) + "|")
    for name, act, reset in [
        ("behaviour cloning (kNN, Python)", bc, bc.reset),
        ("DynaMAC (dynamac.Policy)", policy.step, policy.reset),
    ]:
        rates = [evaluate(act, reset, task, c, episodes, seed + 1) for c in conditions]
        print(f"| {name} | " + " | ".join(f"{r:.2f}" for r in rates) + " |")


if __name__ == "__main__":
    main()
