"""Table I: Wilson intervals against published values and their definition; rates and failure counts
on a small synthetic set of verdicts; the paper's numbers as its LaTeX source has them."""
import pathlib
import re

import numpy as np
import pytest
from scipy.optimize import brentq

from psag.evaluate import metrics, table
from psag.evaluate.config import TASKS, EvaluateConfig

# R. G. Newcombe, "Two-sided confidence intervals for the single proportion: comparison of seven
# methods", Statistics in Medicine 17 (1998) 857-872, Table II, method 3 (Wilson score, no correction)
NEWCOMBE = {(81, 263): (0.2553, 0.3662), (15, 148): (0.0624, 0.1605), (0, 20): (0.0, 0.1611),
            (1, 29): (0.0061, 0.1718)}


@pytest.mark.parametrize("k, n", sorted(NEWCOMBE))
def test_wilson_matches_newcombes_table(k, n):
    lo, hi = table.wilson(k, n)
    assert (round(lo, 4), round(hi, 4)) == NEWCOMBE[(k, n)]


@pytest.mark.parametrize("k, n", [(15, 20), (3, 4), (1, 1), (7, 13)])
def test_wilson_bounds_are_where_the_score_test_reaches_z(k, n):
    """The interval is {p : |k/n - p| <= z sqrt(p (1 - p) / n)}: its ends solve the equality."""
    z, ph = 1.959964, k / n
    score = lambda p: abs(ph - p) - z * np.sqrt(p * (1 - p) / n)
    lo, hi = table.wilson(k, n, z)
    expect_lo = brentq(score, 1e-12, ph - 1e-9) if k > 0 else 0.0
    expect_hi = brentq(score, ph + 1e-9, 1 - 1e-12) if k < n else 1.0
    assert lo == pytest.approx(expect_lo, abs=1e-9) and hi == pytest.approx(expect_hi, abs=1e-9)


def _records():
    """3 dough trials and 2 pour trials; PSAG succeeds on 2/3 and 2/2, YODO on 0/3 and 1/2."""
    r = []
    for i, ok in enumerate([True, True, False]):
        r.append(dict(trial=f"dough-s{i}", task="rolling_dough", method="psag", success=ok, cause="" if ok else "lost_contact"))
        r.append(dict(trial=f"dough-s{i}", task="rolling_dough", method="yodo", success=False, cause="not_flat"))
        r.append(dict(trial=f"dough-s{i}", task="rolling_dough", method="psag_no_force", success=False,
                      cause="force_limit" if i else "pieces"))
    for i, ok in enumerate([True, False]):
        r.append(dict(trial=f"pour-s{i}", task="pouring_liquid", method="psag", success=True, cause=""))
        r.append(dict(trial=f"pour-s{i}", task="pouring_liquid", method="yodo", success=ok, cause="" if ok else "spill"))
    return r


def test_the_table_counts_rates_and_causes():
    t = table.build(_records())
    assert t["methods"] == ["psag", "yodo", "psag_no_force"] and t["tasks"] == ["pouring_liquid", "rolling_dough"]
    assert t["trials"] == 5
    p = t["rates"]["psag"]
    assert (p["rolling_dough"]["k"], p["rolling_dough"]["n"], p["rolling_dough"]["rate"]) == (2, 3, 0.6667)
    assert (p["pouring_liquid"]["k"], p["pouring_liquid"]["n"]) == (2, 2) and p["all"]["rate"] == 0.8
    assert (p["rolling_dough"]["lo"], p["rolling_dough"]["hi"]) == tuple(round(v, 4) for v in table.wilson(2, 3))
    y = t["rates"]["yodo"]
    assert y["rolling_dough"]["rate"] == 0.0 and y["pouring_liquid"]["rate"] == 0.5 and y["all"]["k"] == 1
    assert t["failures"]["yodo"]["all"] == {"not_flat": 3, "spill": 1}
    assert t["failures"]["psag_no_force"]["rolling_dough"] == {"force_limit": 2, "pieces": 1}
    assert t["failures"]["psag"]["pouring_liquid"] == {}


def test_goals_compare_with_the_paper_and_the_baselines():
    g = metrics.goals(table.build(_records()))
    # dough: PSAG 67 % < the paper's 70 %, above YODO's 0 %; pour: 100 % >= 80 %, above YODO's 50 %
    assert g["rolling_dough"]["psag_at_or_above_paper"] is False and g["rolling_dough"]["psag_above_every_baseline"]
    assert g["pouring_liquid"]["psag_at_or_above_paper"] is True and g["pouring_liquid"]["baselines_compared"] == ["yodo"]


def test_the_markdown_has_the_run_the_ablations_and_the_papers_table():
    t = table.build(_records())
    md = table.markdown(t, metrics.bounds_lines(EvaluateConfig()), metrics.comparison_lines(metrics.goals(t)))
    assert "| Ours (PSAG) | 100 % [34, 100] (2/2) | 67 % [21, 94] (2/3) | 80 % [38, 96] (4/5) |" in md
    assert "## Ablations of PSAG" in md and "Ours w/o force feedback" in md
    assert "| IW | 10 % | 65 % | 80 % | 25 % | 60 % |" in md
    assert "min_reduction = 0.3" in md


def test_the_plot_rows_are_one_bar_per_task_and_method():
    rows = table.csv_rows(table.build(_records()))
    assert len(rows) == 5                  # psag and yodo on both tasks, the ablation on the dough only
    r = next(r for r in rows if r["label"] == "pouring_liquid / yodo")
    assert (r["success_rate"], r["successes"], r["n"], r["paper_rate"]) == (0.5, 1, 2, 0.15)
    assert (r["ci_low"], r["ci_high"]) == tuple(round(v, 4) for v in table.wilson(1, 2))


PAPER_TEX = pathlib.Path("/work/shared/paper/psag-paper.tex")


@pytest.mark.skipif(not PAPER_TEX.is_file(), reason="the paper's source is not on this machine")
def test_the_papers_table_is_transcribed_as_its_source_has_it():
    tex = PAPER_TEX.read_text()
    body = tex[tex.index(r"\label{tab:result}") - 2000:tex.index(r"\label{tab:result}")]
    names = {"YODO": "yodo", "TF": "tf", "IRL": "irl", "IW": "iw", "Ours": "psag"}
    found = {}
    for line in re.findall(r"^(YODO|TF|IRL|IW|Ours)\s*&(.*)$", body, flags=re.M):
        found[names[line[0]]] = tuple(int(v) for v in re.findall(r"(\d+)\\%", line[1]))
    assert found == table.PAPER
    assert len(TASKS) == len(found["psag"])
