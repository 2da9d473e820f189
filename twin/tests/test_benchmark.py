"""The table's arithmetic: Wilson intervals and the paper's layout."""

import math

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
