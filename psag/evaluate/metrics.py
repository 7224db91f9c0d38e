"""reports/metrics/evaluate.json: Table I (rates, Wilson intervals, n), the failures by cause, the
bounds in force, and the issue's goals checked against the paper's Table I: PSAG at or above the
paper's rate and above every baseline on every task, and the baselines' ordering beside the paper's.
"""
from __future__ import annotations

import dataclasses

from psag.evaluate.config import TASKS, EvaluateConfig
from psag.evaluate.table import LABELS, METHODS, PAPER, PAPER_TRIALS, TASK_LABELS

BASELINES = tuple(m for m in METHODS if m != "psag")


def goals(table: dict) -> dict:
    """Per task: PSAG's rate against the paper's and against each baseline's; the baselines' ranking."""
    rates = table["rates"]
    out = {}
    for t in table["tasks"]:
        mine = {m: rates[m][t]["rate"] for m in rates if rates[m][t]["n"]}
        paper = {m: PAPER[m][TASKS.index(t)] / 100 for m in PAPER}
        g: dict = {"paper_psag": paper["psag"]}
        if "psag" in mine:
            others = {m: r for m, r in mine.items() if m in BASELINES}
            g.update(psag=mine["psag"], psag_at_or_above_paper=mine["psag"] >= paper["psag"],
                     psag_above_every_baseline=bool(others) and all(mine["psag"] > r for r in others.values()),
                     baselines_compared=sorted(others))
        ranked = [m for m in BASELINES if m in mine]
        g["baseline_ranking"] = sorted(ranked, key=lambda m: (-mine[m], BASELINES.index(m)))
        g["paper_baseline_ranking"] = sorted(ranked, key=lambda m: (-paper[m], BASELINES.index(m)))
        out[t] = g
    return out


def comparison_lines(g: dict) -> list[str]:
    lines = []
    for t, x in g.items():
        if "psag" not in x:
            lines.append(f"- {TASK_LABELS[t]}: PSAG not run")
            continue
        vs = "at or above" if x["psag_at_or_above_paper"] else "below"
        base = ("above every baseline run" if x["psag_above_every_baseline"] else "not above every baseline run") \
            if x["baselines_compared"] else "no baseline run"
        rank = " > ".join(LABELS[m] for m in x["baseline_ranking"])
        prank = " > ".join(LABELS[m] for m in x["paper_baseline_ranking"])
        lines.append(f"- {TASK_LABELS[t]}: PSAG {100 * x['psag']:.0f} %, {vs} the paper's {100 * x['paper_psag']:.0f} %; "
                     f"{base}" + (f"; baselines here {rank}, in the paper {prank}" if rank else ""))
    return lines


def bounds_lines(cfg: EvaluateConfig) -> list[str]:
    b = cfg.bounds
    lines = [f"- pieces: particles within {b.link_factor} lattice spacings are linked; parts with less than "
             f"{100 * b.crumb_fraction:.0f} % of the body are crumbs; material within {b.cavity_margin} spacings "
             "outside a cavity counts as inside"]
    for t in TASKS:
        d = dataclasses.asdict(b.of(t))
        lines.append(f"- {TASK_LABELS[t]}: " + ", ".join(f"{k} = {v}" for k, v in d.items()))
    return lines


def summary(cfg: EvaluateConfig, table: dict, trials: dict) -> dict:
    return {"bounds": dataclasses.asdict(cfg.bounds), "z": cfg.z, "trials": trials,
            "table": {k: table[k] for k in ("methods", "tasks", "rates", "trials")},
            "failures": table["failures"], "goals": goals(table),
            "paper": {"trials_per_cell": PAPER_TRIALS,
                      "success_pct": {m: dict(zip(TASKS, v)) for m, v in PAPER.items()}}}
