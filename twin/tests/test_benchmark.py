"""The table's arithmetic: Wilson intervals and the paper's layout."""

import math
import sys

from dynamac_twin.benchmark import PAPER_CELLS, Cell, markdown, wilson


def test_wilson_matches_the_closed_form():
    lo, hi = wilson(20, 25)
    # statsmodels' proportion_confint(20, 25, method="wilson"): (0.6087, 0.9114)
    assert math.isclose(lo, 0.6087, abs_tol=1e-4) and math.isclose(hi, 0.9114, abs_tol=1e-4)
    assert wilson(0, 25)[0] == 0.0 and wilson(25, 25)[1] == 1.0


def test_markdown_has_the_papers_cells_and_marks_them():
    cells = [Cell("dynamac", t, c, 25, 24, ["cube dropped"]) for t, c in PAPER_CELLS]
    cells.append(Cell("dynamac", "lift_jointly", "teleport", 25, 20, ["tray tilted 12 deg"] * 5))
    md = markdown(cells, {"base": "midigap", "seed": 0, "episodes": 25, "demos": 5,
                          "command": "x", "times": {}})
    assert "| dynamac | 0.96 [" in md
    assert "| paper: DynaMAC | 0.96 | 0.96 | 0.96 | 1.00 | 0.92 | 0.88 | 0.92 | 0.96 | 0.95 |" in md
    assert "| dynamac | lift_jointly | teleport |  | 20/25 |" in md
    assert "tray tilted 12 deg ×5" in md


class _FakeRunner:
    """serve_cell's bookkeeping without a network: deploy sleeps; the 'twin' loses its
    link after its first episode on the first run, then serves what it is asked for."""

    def __init__(self, tmp, fault="twin: deploy stopped answering; giving up", code=2):
        from dynamac_twin.benchmark import Runner
        self.r = Runner("unused", tmp, 0, True)
        self.state = tmp / "lost-once"
        self.script = tmp / "twin.py"
        self.script.write_text(
            "import sys, pathlib\n"
            "a = sys.argv[1:]\n"
            "first = int(a[a.index('--first-episode') + 1])\n"
            "n = int(a[a.index('--episodes') + 1])\n"
            f"state = pathlib.Path({str(self.state)!r})\n"
            "if not state.exists():\n"
            "    state.write_text('x')\n"
            "    print(f'episode {first}: success (1.0 s)')\n"
            f"    print({fault!r}, file=sys.stderr)\n"
            f"    sys.exit({code})\n"
            "for k in range(first, first + n):\n"
            "    said = 'success' if k % 2 else 'failure: dropped'\n"
            "    print(f'episode {k}: {said} (1.0 s)')\n")
        self.r.dyn = lambda *a, ros=False: [sys.executable, "-c", "import time; time.sleep(30)"]
        self.r.twin = lambda *a: [sys.executable, str(self.script), *a]


def test_a_lost_link_restarts_the_cell_and_serves_the_remaining_episodes(tmp_path):
    from dynamac_twin.benchmark import serve_cell
    f = _FakeRunner(tmp_path)
    cell = serve_cell(f.r, Cell("dynamac", "handover", "static"), tmp_path / "m.json", 5, 0,
                      tmp_path / "s.toml")
    # Episode 0 judged before the link was lost; 1-4 by the restarted pair.
    assert (cell.episodes, cell.successes, cell.restarts) == (5, 3, 1)
    assert cell.failures == ["dropped", "dropped"]
    served = (tmp_path / "logs" / "handover-dynamac-static-restart1-serve.log").read_text()
    assert "--first-episode 1" in served and "--episodes 4" in served


def test_another_simulators_commands_restart_the_cell_from_the_episode_they_spoilt(tmp_path):
    """A twin that hears another cell's deploy stops unjudged (exit 3) rather than serve
    the episode with foreign targets; the cell restarts from that episode."""
    from dynamac_twin.benchmark import serve_cell
    f = _FakeRunner(tmp_path, fault="twin: 2 commands stamped 309.00 s arrived at sim time "
                                    "6.00 s: another simulator's deploy is on this ROS domain "
                                    "(or a restarted one); stopping, episode 1 not judged",
                    code=3)
    cell = serve_cell(f.r, Cell("dynamac", "handover", "static"), tmp_path / "m.json", 5, 0,
                      tmp_path / "s.toml")
    assert (cell.episodes, cell.successes, cell.restarts) == (5, 3, 1)
    served = (tmp_path / "logs" / "handover-dynamac-static-restart1-serve.log").read_text()
    assert "--first-episode 1" in served


def test_a_cell_that_keeps_losing_its_link_is_given_up_with_what_it_judged(tmp_path):
    """After LINK_RETRIES restarts a cell that loses its link again is given up, keeping
    its judged episodes, rather than stopping every other cell of the bench."""
    from dynamac_twin import benchmark
    from dynamac_twin.benchmark import LINK_RETRIES, markdown, serve_cell
    f = _FakeRunner(tmp_path)
    # A twin that judges one episode and loses its link, every time.
    f.script.write_text(
        "import sys\n"
        "a = sys.argv[1:]\n"
        "first = int(a[a.index('--first-episode') + 1])\n"
        "print(f'episode {first}: success (1.0 s)')\n"
        "print('twin: deploy stopped answering; giving up', file=sys.stderr)\n"
        "sys.exit(2)\n")
    cell = serve_cell(f.r, Cell("dynamac", "handover", "static"), tmp_path / "m.json", 25, 0,
                      tmp_path / "s.toml")
    assert cell.given_up and cell.restarts == LINK_RETRIES
    assert (cell.episodes, cell.successes) == (LINK_RETRIES + 1, LINK_RETRIES + 1)
    md = markdown([cell], {"base": "midigap", "seed": 0, "episodes": 25, "demos": 5,
                           "command": "x", "times": {}})
    assert "**given up**" in md
    assert benchmark.Cell("a", "b", "c").given_up is False


def test_the_default_tasks_are_the_papers_four_each_once():
    """The default once listed a task per paper cell (HandOver four times, StoreItem twice),
    so a default run taught and served them again and again."""
    import argparse

    from dynamac_twin.benchmark import PAPER_TASKS, add_parser
    p = argparse.ArgumentParser()
    add_parser(p.add_subparsers())
    a = p.parse_args(["bench", "--out", "x"])
    assert a.tasks.split(",") == list(PAPER_TASKS)
    assert PAPER_TASKS == ("store_item", "handover", "sweep_blocks", "lift_jointly")


def test_a_failure_reason_ends_where_the_episode_time_begins():
    """A push's description holds parentheses of its own ("(it moved 6.5 cm)"), and the
    reason took everything up to the last one: no two reasons of a cell were alike."""
    from dynamac_twin.benchmark import _EPISODE
    line = ("episode 3: failure: time out (the item is not in the drawer) (30.0 s, push cabinet "
            "by 6.6 cm (it moved 6.5 cm) at 0.9 s)")
    assert _EPISODE.match(line).group(3) == "time out (the item is not in the drawer)"
    assert _EPISODE.match("episode 5: success (12.5 s)").group(2) == "success"
    reflex = "episode 4: failure: reflex left: joint 6 at -12 (limit 12) (7.4 s)"
    assert _EPISODE.match(reflex).group(3) == "reflex left: joint 6 at -12 (limit 12)"
