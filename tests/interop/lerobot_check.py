"""Checks a `dynamac export lerobot` folder against the values our reader gives.

    python lerobot_check.py OUT EXPECTED.json [--lerobot]

Reads the export with Hugging Face `datasets` and pyarrow (CI's venv) and compares every
feature of every frame with EXPECTED (written by tests/tests/lerobot_check/mod.rs) to 1e-6,
timestamps to float32; checks info.json, tasks.parquet (the task text as pandas' index),
the episode table and stats.json (recomputed from the frames). With `--lerobot`, also loads
the export with lerobot's own `LeRobotDataset` offline (scripts/test-lerobot's venv), checks
its frames, tasks and decoded video frames, and its statistics against lerobot's
`compute_episode_stats` and `aggregate_stats` on the same frames.
"""

import itertools
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
from datasets import load_dataset

TOL = 1e-6
DEFAULTS = ["timestamp", "frame_index", "episode_index", "index", "task_index"]


def fail(msg):
    print(f"FAIL: {msg}")
    sys.exit(1)


def close(a, b, what, tol=TOL):
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        fail(f"{what}: shape {a.shape} vs expected {b.shape}")
    err = np.abs(a - b)
    if err.size and err.max() > tol:
        i = np.unravel_index(np.argmax(err), err.shape)
        fail(f"{what}: off by {err.max():.3g} at {i}: {a[i]} vs expected {b[i]}")


def main():
    out, expected = Path(sys.argv[1]), json.loads(Path(sys.argv[2]).read_text())
    with_lerobot = "--lerobot" in sys.argv[3:]
    fps, task, eps = expected["fps"], expected["task"], expected["episodes"]
    keys = [k for k in ("observation.state", "observation.joints",
                        "observation.environment_state", "action") if k in eps[0]]
    lengths = [len(e["observation.state"]) for e in eps]
    total = sum(lengths)

    info = json.loads((out / "meta/info.json").read_text())
    for k, v in [("codebase_version", "v3.0"), ("fps", fps), ("total_episodes", len(eps)),
                 ("total_frames", total), ("total_tasks", 1)]:
        if info[k] != v:
            fail(f"info.json {k} = {info[k]!r}, expected {v!r}")
    if info["data_path"] != "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet":
        fail(f"info.json data_path {info['data_path']}")
    for k in keys + DEFAULTS:
        if k not in info["features"]:
            fail(f"info.json has no feature {k}")
    for k, names in expected["names"].items():
        if k in keys and info["features"][k]["names"] != names:
            fail(f"{k} names {info['features'][k]['names']} vs expected {names}")
    for k in keys:
        width = len(eps[0][k][0])
        if info["features"][k]["shape"] != [width] or info["features"][k]["dtype"] != "float32":
            fail(f"{k}: {info['features'][k]} vs width {width} float32")

    ds = load_dataset("parquet", data_files=str(out / "data/chunk-000/file-000.parquet"),
                      split="train")
    if len(ds) != total:
        fail(f"datasets reads {len(ds)} frames, expected {total}")
    cols = ds.with_format("numpy")[:]
    ep_index = np.concatenate([np.full(n, e) for e, n in enumerate(lengths)])
    frame_index = np.concatenate([np.arange(n) for n in lengths])
    close(cols["episode_index"], ep_index, "episode_index", 0)
    close(cols["frame_index"], frame_index, "frame_index", 0)
    close(cols["index"], np.arange(total), "index", 0)
    close(cols["task_index"], np.zeros(total), "task_index", 0)
    if cols["timestamp"].dtype != np.float32:
        fail(f"timestamp is {cols['timestamp'].dtype}, LeRobot's is float32")
    close(cols["timestamp"], (frame_index / fps).astype(np.float32), "timestamp", 0)
    for k in keys:
        want = np.concatenate([np.asarray(e[k], dtype=np.float64) for e in eps])
        close(cols[k], want, k)
    print(f"datasets: {total} frames of {len(eps)} episodes match the reader's values "
          f"({', '.join(keys)}) to {TOL}")

    tasks = pd.read_parquet(out / "meta/tasks.parquet")
    if list(tasks.index) != [task] or list(tasks["task_index"]) != [0]:
        fail(f"tasks.parquet: index {list(tasks.index)}, task_index {list(tasks['task_index'])}")

    table = pq.read_table(out / "meta/episodes/chunk-000/file-000.parquet").to_pydict()
    starts = np.cumsum([0] + lengths)
    for k, (n, a, b) in enumerate(zip(lengths, starts[:-1], starts[1:])):
        got = (table["length"][k], table["dataset_from_index"][k], table["dataset_to_index"][k],
               table["tasks"][k], table["episode_index"][k])
        if got != (n, a, b, [task], k):
            fail(f"episode {k}: (length, from, to, tasks, index) {got} vs {(n, a, b, [task], k)}")

    stats = json.loads((out / "meta/stats.json").read_text())
    for k in keys + DEFAULTS:
        v = np.asarray(cols[k], dtype=np.float64).reshape(total, -1)
        s = stats[k]
        if s["count"] != [total]:
            fail(f"stats {k} count {s['count']} vs {total}")
        for name, want in [("min", v.min(0)), ("max", v.max(0)), ("mean", v.mean(0)),
                           ("std", v.std(0))]:
            close(s[name], want, f"stats {k} {name}", 1e-6 + 1e-5 * np.abs(want).max())
        qs = np.asarray([s[q] for q in ("q01", "q10", "q50", "q90", "q99")])
        if (np.diff(qs, axis=0) < -1e-9).any() or (qs < v.min(0) - 1e-6).any() \
                or (qs > v.max(0) + 1e-6).any():
            fail(f"stats {k} quantiles out of order or range: {qs}")
    print("stats.json: min, max, mean, std, count of every feature match the frames")

    if with_lerobot:
        check_with_lerobot(out, expected, keys, lengths, stats)


def check_with_lerobot(out, expected, keys, lengths, stats):
    from lerobot.datasets.compute_stats import aggregate_stats, compute_episode_stats
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("local/dynamac-export", root=out)
    total = sum(lengths)
    if len(ds) != total or ds.num_episodes != len(lengths) or ds.fps != expected["fps"]:
        fail(f"LeRobotDataset: {len(ds)} frames, {ds.num_episodes} episodes, {ds.fps} fps")
    eps = expected["episodes"]
    starts = np.cumsum([0] + lengths)
    for e, ep in enumerate(eps):
        for i in sorted({0, lengths[e] // 2, lengths[e] - 1}):
            item = ds[int(starts[e] + i)]
            if item["task"] != expected["task"]:
                fail(f"LeRobotDataset frame {starts[e] + i}: task {item['task']!r}")
            for k in keys:
                close(item[k].numpy(), ep[k][i], f"LeRobotDataset episode {e} frame {i} {k}")
            for cam, shades in expected.get("videos", {}).items():
                img = item[cam].numpy()
                if img.shape[0] != 3:
                    fail(f"{cam}: frame of shape {img.shape}, expected channels first")
                got = img.mean() * 255
                if abs(got - shades[e][i]) > 8:
                    fail(f"{cam} episode {e} frame {i}: mean {got:.1f}, expected {shades[e][i]}")
    print(f"LeRobotDataset: {total} frames, tasks and sampled frames match"
          + (f", videos decode ({', '.join(expected['videos'])})" if expected.get("videos") else ""))

    # lerobot's own statistics of the same frames, per episode and aggregated.
    features = {k: {"dtype": "float32" if k in keys or k == "timestamp" else "int64"}
                for k in keys + DEFAULTS}
    hf = ds.hf_dataset.with_format("numpy")[:]
    per_episode = []
    for a, b in itertools.pairwise(starts):
        data = {k: np.asarray(hf[k][a:b]) for k in keys + DEFAULTS}
        per_episode.append(compute_episode_stats(data, features))
    theirs = aggregate_stats(per_episode)
    # lerobot sums float32 frames one after another (numpy reduces axis 0 of a 2-D array
    # without pairwise summation) and takes std as sqrt(E[x^2] - E[x]^2): its mean is off by
    # up to ~n float32 roundings and its variance by ~n roundings of E[x^2], which for a
    # quaternion component near 1 with a spread of 0.01 is 5 % of its std. Ours are summed in
    # float64; they are compared within lerobot's own rounding.
    n = max(lengths)
    eps32 = 2.0**-24
    for k in keys + DEFAULTS:
        mean = np.asarray(stats[k]["mean"], np.float64)
        std = np.asarray(stats[k]["std"], np.float64)
        sq = mean**2 + std**2
        var_tol = 4 * n * eps32 * sq + 1e-12
        var_theirs = np.asarray(theirs[k]["std"], np.float64) ** 2
        if (np.abs(std**2 - var_theirs) > var_tol).any():
            fail(f"stats {k} std {std} vs lerobot's {np.sqrt(var_theirs)} beyond float32 rounding")
        for name, v in theirs[k].items():
            want = np.asarray(v, dtype=np.float64)
            tol = 1e-6 + 1e-5 * max(1.0, float(np.abs(want).max()))
            if name == "std":
                continue
            if name == "mean":
                tol = 1e-6 + 4 * n * eps32 * float(np.abs(want).max())
            if name.startswith("q"):
                # A 5000-bin histogram in float32 (theirs) or float64 (ours): a bin apart.
                span = np.asarray(theirs[k]["max"], np.float64) - np.asarray(
                    theirs[k]["min"], np.float64)
                tol = 1e-6 + float(span.max()) / 5000 * 1.01
            close(stats[k][name], want, f"stats {k} {name} vs lerobot's", tol)
    print("stats.json matches lerobot's compute_episode_stats + aggregate_stats")


if __name__ == "__main__":
    main()
