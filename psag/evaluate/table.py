"""Table I: success rate per task and method over the trials, with 95 % Wilson score intervals and n;
the ablations as rows of their own; the failures broken down by cause; the paper's Table I beside it.

A record is one method's verdict on one trial: {trial, task, method, success, cause}.
"""
from __future__ import annotations

import math
from collections import Counter

from psag.evaluate.config import TASKS

METHODS = ("psag", "yodo", "tf", "irl", "iw")                        # the paper's Table I rows
ABLATIONS = ("psag_no_contact", "psag_no_ref", "psag_no_force")
LABELS = {"psag": "Ours (PSAG)", "yodo": "YODO", "tf": "TF", "irl": "IRL", "iw": "IW",
          "psag_no_contact": "Ours w/o contact term", "psag_no_ref": "Ours w/o reference trajectory",
          "psag_no_force": "Ours w/o force feedback (k2 = 0)"}
TASK_LABELS = {"cutting_avocado": "Cutting Avocado", "cutting_vegetable": "Cutting Vegetable",
               "pouring_liquid": "Pouring Liquid", "rolling_dough": "Rolling Dough", "slicing_pizza": "Slicing Pizza"}
# the paper's Table I (psag-paper.tex, tab:result): success in % over 20 trials per task and method;
# it reports no ablation numbers
PAPER_TRIALS = 20
PAPER = {"yodo": (10, 55, 15, 10, 50), "tf": (5, 50, 5, 10, 40), "irl": (0, 0, 10, 0, 0),
         "iw": (10, 65, 80, 25, 60), "psag": (75, 75, 80, 70, 70)}


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The Wilson score interval of k successes in n trials (E. B. Wilson 1927), (0, 1) when n = 0."""
    if n == 0:
        return 0.0, 1.0
    p, q = k / n, z * z / n
    centre, half = (p + q / 2) / (1 + q), z / (1 + q) * math.sqrt(p * (1 - p) / n + q / (4 * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def rate(k: int, n: int, z: float) -> dict:
    lo, hi = wilson(k, n, z)
    return {"k": k, "n": n, "rate": round(k / n, 4) if n else None, "lo": round(lo, 4), "hi": round(hi, 4)}


def order_methods(names) -> list[str]:
    known = [m for m in METHODS + ABLATIONS if m in names]
    return known + sorted(set(names) - set(known))


def build(records: list[dict], z: float = 1.959964) -> dict:
    """Rates per method x task (and over all tasks), failure causes per method x task."""
    methods = order_methods({r["method"] for r in records})
    tasks = [t for t in TASKS if any(r["task"] == t for r in records)]
    rows, failures = {}, {}
    for m in methods:
        mine = [r for r in records if r["method"] == m]
        rows[m] = {t: rate(sum(r["success"] for r in mine if r["task"] == t),
                           sum(r["task"] == t for r in mine), z) for t in tasks}
        rows[m]["all"] = rate(sum(r["success"] for r in mine), len(mine), z)
        failures[m] = {t: dict(sorted(Counter(r["cause"] for r in mine if r["task"] == t and not r["success"]).items()))
                       for t in tasks}
        failures[m]["all"] = dict(sorted(Counter(r["cause"] for r in mine if not r["success"]).items()))
    return {"methods": methods, "tasks": tasks, "rates": rows, "failures": failures,
            "trials": len({r["trial"] for r in records})}


def _cell(r: dict) -> str:
    if not r["n"]:
        return "–"
    return f"{100 * r['rate']:.0f} % [{100 * r['lo']:.0f}, {100 * r['hi']:.0f}] ({r['k']}/{r['n']})"


def markdown(table: dict, bounds_lines: list[str], comparison_lines: list[str]) -> str:
    tasks = table["tasks"]
    head = "| Method | " + " | ".join(TASK_LABELS[t] for t in tasks) + " | All |"
    rule = "|---" * (len(tasks) + 2) + "|"
    out = ["# Table I: success rate per task and method", "",
           f"{table['trials']} trials. Each cell: success rate [95 % Wilson interval] (successes/trials).", ""]

    def block(names):
        lines = [head, rule]
        for m in names:
            r = table["rates"][m]
            lines.append(f"| {LABELS.get(m, m)} | " + " | ".join(_cell(r[t]) for t in tasks) + f" | {_cell(r['all'])} |")
        return lines

    main = [m for m in table["methods"] if m not in ABLATIONS]
    abl = [m for m in table["methods"] if m in ABLATIONS]
    out += ["## This run", ""] + block(main) + [""]
    if abl:
        out += ["## Ablations of PSAG", ""] + block(abl) + [""]
    out += ["## The paper's Table I (success over 20 trials per task and method)", "",
            "| Method | " + " | ".join(TASK_LABELS[t] for t in TASKS) + " |", "|---" * (len(TASKS) + 1) + "|"]
    out += [f"| {LABELS[m]} | " + " | ".join(f"{v} %" for v in PAPER[m]) + " |" for m in ("yodo", "tf", "irl", "iw", "psag")]
    out += ["", "## Against the paper", ""] + comparison_lines + [""]
    out += ["## Failures by cause", "", "| Method | " + " | ".join(TASK_LABELS[t] for t in tasks) + " | All |",
            "|---" * (len(tasks) + 2) + "|"]
    for m in table["methods"]:
        f = table["failures"][m]
        out.append(f"| {LABELS.get(m, m)} | " + " | ".join(
            ", ".join(f"{c} {k}" for c, k in f[t].items()) or "–" for t in tasks + ["all"]) + " |")
    out += ["", "## Success bounds", ""] + bounds_lines + [""]
    return "\n".join(out)


def csv_rows(table: dict) -> list[dict]:
    """The dvc plots data: one bar per task x method (label "<task> / <method>", rates 0..1), its
    interval and n, and the paper's rate where the paper has one."""
    rows = []
    for m in table["methods"]:
        for t in table["tasks"]:
            r = table["rates"][m][t]
            if not r["n"]:
                continue
            paper = PAPER[m][TASKS.index(t)] / 100 if m in PAPER else ""
            rows.append({"label": f"{t} / {m}", "task": t, "method": m, "success_rate": r["rate"],
                         "ci_low": r["lo"], "ci_high": r["hi"], "successes": r["k"], "n": r["n"], "paper_rate": paper})
    return rows
