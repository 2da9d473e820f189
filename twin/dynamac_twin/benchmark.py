"""`python -m dynamac_twin bench`: the paper's real-world table on the twin, through the path a
lab uses: teach, record over ROS 2, train, deploy closed-loop through the safety layer.

For each task, 5 demonstrations are taught while `dynamac record` records them; `dynamac
train` fits every method on that one dataset; then every (method, condition) cell runs
`python -m dynamac_twin serve` against `dynamac deploy` in lockstep sim time. The twin and the
Rust stack share no code, so nothing here takes an in-process shortcut: every figure went over
DDS both ways.
"""

from __future__ import annotations

import csv
import json
import math
import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from decimal import ROUND_HALF_UP, Decimal
from pathlib import Path

from .tasks import TASKS, task

#: The paper's eight cells (Table: real-world), in its column order.
PAPER_CELLS = (
    ("store_item", "static"),
    ("handover", "static"),
    ("sweep_blocks", "static"),
    ("lift_jointly", "static"),
    ("store_item", "dynamic"),
    ("handover", "dynamic"),
    ("handover", "coordination_left"),
    ("handover", "coordination_right"),
)
#: The paper's four tasks, each once, in its column order.
PAPER_TASKS = tuple(dict.fromkeys(t for t, _ in PAPER_CELLS))
#: The paper's numbers for those cells (MiDiGaP is vanilla MiDiGaP with frames frozen at
#: t = 0, our `static_frames`).
PAPER = {
    "dynamac": (0.96, 0.96, 0.96, 1.00, 0.92, 0.88, 0.92, 0.96),
    "static_frames": (0.96, 0.32, 0.96, 1.00, 0.00, 0.00, 0.00, 0.00),
}
REPO = Path(__file__).resolve().parents[2]


@dataclass
class Cell:
    method: str
    task: str
    condition: str
    episodes: int = 0
    successes: int = 0
    failures: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    #: Restarts of deploy and the twin after a lost DDS link (see serve_cell).
    restarts: int = 0
    #: Set when the cell lost its link again after its last restart: it holds only the
    #: episodes judged by then, and the bench reports it and fails at its end.
    given_up: bool = False

    @property
    def rate(self) -> float:
        return self.successes / self.episodes if self.episodes else float("nan")

    @property
    def paper(self) -> bool:
        return (self.task, self.condition) in PAPER_CELLS


def two(x: float) -> str:
    """Two decimals, halves rounded up, as the paper rounds its averages (0.945 -> 0.95)."""
    return str(Decimal(repr(round(x, 9))).quantize(Decimal("0.01"), rounding=ROUND_HALF_UP))


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of k successes in n."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def dynamac_binary(given: str | None) -> str:
    """`--dynamac`, DYNAMAC_BIN, `dynamac` on PATH, or the workspace's release build."""
    for c in (given, os.environ.get("DYNAMAC_BIN"), shutil.which("dynamac")):
        if c:
            return c
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    for profile in ("release", "debug"):
        p = target / profile / "dynamac"
        if p.exists():
            return str(p)
    raise SystemExit("no dynamac binary: pass --dynamac, set DYNAMAC_BIN, or "
                     "cargo build --release -p dynamac --features ros2")


class Runner:
    """Runs the programs, each run in a ROS domain of its own, logs in `out/logs`."""

    def __init__(self, dynamac: str, out: Path, domain: int, loopback: bool):
        self.dynamac = dynamac
        self.out = out
        self.logs = out / "logs"
        self.logs.mkdir(parents=True, exist_ok=True)
        self.domain = domain
        self.loopback = loopback

    def env(self, domain: int | None = None) -> dict[str, str]:
        e = dict(os.environ)
        e["ROS_DOMAIN_ID"] = str(self.domain if domain is None else domain)
        return e

    def twin(self, *args: str) -> list[str]:
        return [sys.executable, "-m", "dynamac_twin", *args,
                *(["--loopback"] if self.loopback else [])]

    def dyn(self, *args: str, ros: bool = False) -> list[str]:
        return [self.dynamac, *args, *(["--loopback"] if ros and self.loopback else [])]

    def start(self, name: str, cmd: list[str], domain: int | None = None) -> subprocess.Popen:
        log = open(self.logs / f"{name}.log", "w")  # noqa: SIM115 (closed with the process)
        log.write(" ".join(cmd) + "\n")
        log.flush()
        return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                env=self.env(domain), cwd=REPO, text=True)

    def run(self, name: str, cmd: list[str], timeout: float, domain: int | None = None) -> str:
        p = self.start(name, cmd, domain)
        try:
            p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            raise SystemExit(f"{name} took longer than {timeout:.0f} s; "
                             f"see {self.logs / (name + '.log')}") from None
        text = (self.logs / f"{name}.log").read_text()
        if p.returncode != 0:
            raise SystemExit(f"{name} failed ({p.returncode}); last lines of "
                             f"{self.logs / (name + '.log')}:\n" + "\n".join(
                                 text.splitlines()[-15:]))
        return text


def safety_file(task_name: str) -> Path:
    """The shipped safety file for a twin task: its reach boxes are the task's (a box that
    holds HandOver's arms away from the table would stop StoreItem's right hand above the
    item it must pick), the speed limits the twin's."""
    own = REPO / "assets" / "safety" / f"twin-{task_name}.toml"
    return own if own.is_file() else REPO / "assets" / "safety" / "twin.toml"


def stop(p: subprocess.Popen, timeout: float = 20.0) -> None:
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def record_demonstrations(r: Runner, name: str, demos: int, seed: int, dataset: Path) -> float:
    """Teaches `demos` demonstrations while `dynamac record` records them; wall seconds."""
    t0 = time.monotonic()
    rec = r.start(f"{name}-record", r.dyn("record", str(dataset), "--task", name, "--preset",
                                          "franka-bimanual", "--episodes", str(demos),
                                          "--use-sim-time", ros=True))
    try:
        r.run(f"{name}-teach", r.twin("teach", "--task", name, "--episodes", str(demos),
                                      "--seed", str(seed), "--no-camera", "--ground-truth",
                                      "--wait-for-recorder", "120"), timeout=1800)
        rec.wait(timeout=120)
    finally:
        stop(rec)
    if rec.returncode != 0:
        text = (r.logs / f"{name}-record.log").read_text()
        raise SystemExit(f"dynamac record failed for {name}:\n" + "\n".join(
            text.splitlines()[-15:]))
    return time.monotonic() - t0


#: A judged episode's line; the reason ends where the episode's own "(12.3 s" begins, since a
#: reason and a perturbation's description can hold parentheses of their own.
_EPISODE = re.compile(r"^episode (\d+): (success|failure: (.*?)) \(\d+\.\d s[,)]")


#: How often a cell restarts deploy and the twin after their DDS link was lost.
LINK_RETRIES = 3


def _link_fault(serve_log: str) -> str | None:
    """Why the twin stopped serving for the link's sake, from its log; None if it did not."""
    if "deploy stopped answering" in serve_log:
        return "the DDS link was lost"
    if "another simulator's deploy is on this ROS domain" in serve_log:
        return "another simulator's commands arrived"
    return None


def serve_cell(r: Runner, cell: Cell, model: Path, episodes: int, seed: int,
               safety: Path, domain: int | None = None) -> Cell:
    """One cell: `dynamac deploy` and `python -m dynamac_twin serve` on `domain` (the
    runner's when None), so cells on different domains can run side by side.

    When their DDS link is lost (the twin hears no answer for 30 s: it happens rarely, at the
    start or after thousands of periods, and is not traced yet; see docs/twin.md), or commands
    stamped on another clock reach the twin (another cell's deploy, heard across domains once,
    not traced either), both are restarted with fresh participants and serve the episodes not
    yet judged, the interrupted one again from its start (episode k is the same scene whichever
    run serves it). The restarts are counted on the cell and in results.md. A cell that loses
    its link again after LINK_RETRIES restarts is given up with the episodes judged so far: the
    other cells go on (one flaky link stopped a whole 25-episode run of the paper's table), and
    the bench fails at its end naming it. Any other failure stops the bench at once."""
    t0 = time.monotonic()
    while True:
        tag = f"{cell.task}-{cell.method}-{cell.condition}"
        if cell.restarts:
            tag += f"-restart{cell.restarts}"
        done = cell.episodes
        dep = r.start(f"{tag}-deploy", r.dyn("deploy", str(model), "--preset",
                                             "franka-bimanual", "--safety", str(safety),
                                             "--follow-jumps", "--use-sim-time", "--autostart",
                                             ros=True), domain)
        name = f"{tag}-serve"
        try:
            p = r.start(name, r.twin("serve", "--task", cell.task, "--episodes",
                                     str(episodes - done), "--first-episode", str(done),
                                     "--condition", cell.condition, "--seed", str(seed),
                                     "--connect-timeout", "30"), domain)
            try:
                p.wait(timeout=3600)
            except subprocess.TimeoutExpired:
                p.kill()
                raise SystemExit(f"{name} took longer than 3600 s; see "
                                 f"{r.logs / (name + '.log')}") from None
        finally:
            stop(dep)
        text = (r.logs / f"{name}.log").read_text(errors="replace")
        for line in text.splitlines():
            m = _EPISODE.match(line)
            if m:
                cell.episodes += 1
                if m.group(2) == "success":
                    cell.successes += 1
                else:
                    cell.failures.append(m.group(3))
        if p.returncode == 0:
            break
        why = _link_fault(text)
        lost = why is not None
        if lost and cell.restarts >= LINK_RETRIES:
            cell.given_up = True
            print(f"{cell.method:>14} {cell.task:>13} {cell.condition:>19}: {why} again "
                  f"after {cell.restarts} restarts; given up with "
                  f"{cell.episodes} of {episodes} episodes judged", flush=True)
            break
        if not lost:
            log = r.logs / f"{tag}-deploy.log"
            tail = log.read_text(errors="replace").splitlines()[-6:] if log.exists() else []
            raise SystemExit(f"{name} failed ({p.returncode}); last lines of "
                             f"{r.logs / (name + '.log')}:\n"
                             + "\n".join(text.splitlines()[-15:])
                             + f"\nlast lines of {log}:\n" + "\n".join(tail))
        cell.restarts += 1
        print(f"{cell.method:>14} {cell.task:>13} {cell.condition:>19}: {why} after "
              f"{cell.episodes - done} episodes; restart {cell.restarts}", flush=True)
    cell.wall_s = time.monotonic() - t0
    return cell


def write_results(cells: list[Cell], out: Path, meta: dict) -> None:
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["method", "task", "condition", "episodes", "successes", "rate", "paper",
                    "failures"])
        for c in cells:
            reasons = "; ".join(f"{k} x{n}" for k, n in Counter(c.failures).most_common(3))
            w.writerow([c.method, c.task, c.condition, c.episodes, c.successes,
                        f"{c.rate:.4f}", "yes" if c.paper else "no", reasons])
    (out / "results.md").write_text(markdown(cells, meta))


def markdown(cells: list[Cell], meta: dict) -> str:
    by = {(c.method, c.task, c.condition): c for c in cells}
    methods = list(dict.fromkeys(c.method for c in cells))
    head = ("| method | StoreItem | HandOver | SweepBlocks | LiftJointly | StoreItem dyn. "
            "| HandOver dyn. | Hand left | Hand right | average |")
    out = [f"# The real-world table on the twin ({meta['base']}, seed {meta['seed']}, "
           f"{meta['episodes']} episodes per cell, {meta['demos']} taught demos per task)", "",
           "Measured: " + meta["command"], "",
           "## The paper's eight cells", "", head, "|" + "---|" * 10]
    for m in methods:
        row, rates = [m], []
        for t, c in PAPER_CELLS:
            cell = by.get((m, t, c))
            if cell is None:
                row.append("–")
                continue
            lo, hi = wilson(cell.successes, cell.episodes)
            row.append(f"{cell.rate:.2f} [{lo:.2f}, {hi:.2f}]")
            rates.append(cell.rate)
        row.append(two(sum(rates) / len(rates)) if rates else "–")
        out.append("| " + " | ".join(row) + " |")
        if m in PAPER:
            out.append("| paper: " + ("MiDiGaP" if m == "static_frames" else "DynaMAC") + " | "
                       + " | ".join(f"{x:.2f}" for x in PAPER[m])
                       + f" | {two(sum(PAPER[m]) / len(PAPER[m]))} |")
    out += ["", "Brackets: 95 % Wilson intervals.", "", "## Every cell", "",
            "| method | task | condition | paper's | successes | rate [95 %] | most common "
            "failures | wall |", "|---|---|---|---|---|---|---|---|"]
    for c in cells:
        lo, hi = wilson(c.successes, c.episodes)
        reasons = "; ".join(f"{k} ×{n}" for k, n in Counter(c.failures).most_common(2)) or "–"
        out.append(f"| {c.method} | {c.task} | {c.condition} | {'yes' if c.paper else ''} | "
                   f"{c.successes}/{c.episodes} | {c.rate:.2f} [{lo:.2f}, {hi:.2f}] | "
                   f"{reasons} | {c.wall_s:.0f} s"
                   f"{f' ({c.restarts} link restarts)' if c.restarts else ''}"
                   f"{'; **given up**: the link was lost again' if c.given_up else ''} |")
    out += ["", "Times (wall, this machine): " + json.dumps(meta["times"])]
    return "\n".join(out) + "\n"


def cmd_bench(a) -> int:
    # Each task once, in the order given: a task named twice would be taught and served twice.
    tasks = list(dict.fromkeys(t.strip() for t in a.tasks.split(",") if t.strip()))
    for t in tasks:
        if t not in TASKS:
            raise SystemExit(f"unknown twin task {t!r}; tasks: {', '.join(sorted(TASKS))}")
    methods = [m.strip() for m in a.methods.split(",") if m.strip()]
    for m in methods:
        if m not in ("dynamac", "static_frames"):
            raise SystemExit(f"--methods takes dynamac and static_frames, got {m!r}")
    if a.jobs < 1:
        raise SystemExit(f"--jobs takes 1 or more, got {a.jobs}")
    out = Path(a.out)
    if out.exists() and any(out.iterdir()):
        raise SystemExit(f"{out} is not empty; pick a new --out")
    out.mkdir(parents=True, exist_ok=True)
    runner = Runner(dynamac_binary(a.dynamac), out, a.domain, a.loopback)
    for name in tasks:
        safety = Path(a.safety) if a.safety else safety_file(name)
        if not safety.is_file():
            raise SystemExit(f"no safety file at {safety}")
    wanted = None
    if a.conditions:
        wanted = {c.strip() for c in a.conditions.split(",") if c.strip()}
    cells: list[Cell] = []
    todo: list[Cell] = []
    times: dict[str, float] = {}
    t_all = time.monotonic()
    for name in tasks:
        t = task(name)
        dataset = out / name / "dataset"
        times[f"{name}: teach and record"] = round(
            record_demonstrations(runner, name, a.demos, a.seed, dataset), 1)
        for m in methods:
            model = out / name / f"{m}.dynamac.json"
            t0 = time.monotonic()
            runner.run(f"{name}-train-{m}", runner.dyn(
                "train", str(dataset), "-o", str(model), "--method", m, "--base", a.base),
                timeout=1800)
            times[f"{name}: train {m}"] = round(time.monotonic() - t0, 1)
        conds = [c for c in t.conditions()
                 if (wanted is None or c in wanted)
                 and (a.all_cells or (name, c) in PAPER_CELLS)]
        todo += [Cell(m, name, c) for c in conds for m in methods]
    t_cells = time.monotonic()
    # Each cell is a ping-pong of two processes (the twin steps while deploy waits, and back),
    # so one cell keeps about one core busy: `--jobs` cells run side by side, each on a
    # domain of its own. Lockstep sim time makes every episode's physics independent of how
    # fast the machine serves it.
    free = queue.SimpleQueue()
    for k in range(a.jobs):
        free.put(a.domain + 1 + k)
    lock = threading.Lock()

    def serve(cell: Cell) -> Cell:
        domain = free.get()
        try:
            model = out / cell.task / f"{cell.method}.dynamac.json"
            safety = Path(a.safety) if a.safety else safety_file(cell.task)
            serve_cell(runner, cell, model, a.episodes, a.seed, safety, domain)
        finally:
            free.put(domain)
        with lock:
            cells.append(cell)
            cells.sort(key=todo.index)
            print(f"{cell.method:>14} {cell.task:>13} {cell.condition:>19}: "
                  f"{cell.successes}/{cell.episodes} ({cell.wall_s:.0f} s)", flush=True)
            write_results(cells, out, _meta(a, times, t_all))
        return cell

    with ThreadPoolExecutor(max_workers=a.jobs) as pool:
        futures = [pool.submit(serve, c) for c in todo]
        try:
            for f in futures:
                f.result()
        except BaseException:
            for f in futures:
                f.cancel()
            raise
    times["cells"] = round(time.monotonic() - t_cells, 1)
    write_results(cells, out, _meta(a, times, t_all))
    print(f"wrote {out / 'results.csv'} and {out / 'results.md'} "
          f"({time.monotonic() - t_all:.0f} s)")
    given_up = [c for c in cells if c.given_up]
    if given_up:
        print("given up (DDS link lost after every restart; only the episodes judged by then "
              "are counted): " + ", ".join(f"{c.method} {c.task} {c.condition} "
                                          f"({c.episodes} of {a.episodes})" for c in given_up),
              file=sys.stderr)
        return 1
    return 0


def _meta(a, times, t_all) -> dict:
    return {"base": a.base, "seed": a.seed, "episodes": a.episodes, "demos": a.demos,
            "command": "python -m dynamac_twin " + " ".join(sys.argv[1:]),
            "times": {**times, "total": round(time.monotonic() - t_all, 1)}}


def add_parser(sub) -> None:
    pb = sub.add_parser("bench", help="the paper's real-world table: teach, record, train, "
                                      "and deploy every method in every condition")
    pb.add_argument("--tasks", default=",".join(PAPER_TASKS),
                    help="comma-separated (default: the paper's four)")
    pb.add_argument("--episodes", type=int, default=25, help="per cell (default 25)")
    pb.add_argument("--demos", type=int, default=5, help="taught per task (default 5)")
    pb.add_argument("--seed", type=int, default=0)
    pb.add_argument("--methods", default="dynamac,static_frames")
    pb.add_argument("--base", default="midigap", choices=("midigap", "tapas-gmm"))
    pb.add_argument("--conditions", default="", help="only these (default: every cell)")
    pb.add_argument("--all-cells", action="store_true",
                    help="also every condition beyond the paper's eight cells")
    pb.add_argument("--out", required=True, help="an empty or new folder")
    pb.add_argument("--dynamac", default=None, help="the dynamac binary (feature ros2)")
    pb.add_argument("--safety", default=None,
                    help="one safety file for every task (default: each task's own, "
                         "assets/safety/twin-<task>.toml, and twin.toml for handover)")
    pb.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    pb.add_argument("--loopback", action="store_true")
    pb.add_argument("--jobs", type=int, default=1,
                    help="cells served side by side, each on its own domain (--domain + 1 "
                         "+ k); teaching and recording use --domain")
    pb.set_defaults(func=cmd_bench)
