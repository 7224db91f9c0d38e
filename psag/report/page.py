"""reports/index.html: one static page, no script, every picture a relative link beside it.

Sections: the pictures across videos (the report's own), one per video (the stages' pictures), one
per test scene (fused cloud, tool path, robot replays), Table I, and each stage's metrics with the
parameter version they came from. Whatever has not run yet says so and names the stage."""
from __future__ import annotations

import html
import math
from typing import Any, Iterable

from markdown_it import MarkdownIt

from .contents import Contents, Picture, Section, StageSummary

STYLE = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1400px; color: #222; }
nav a { margin-right: 0.8em; }
section { border-top: 1px solid #ccc; margin-top: 1.2em; }
figure { display: inline-block; vertical-align: top; margin: 0.4em; max-width: 100%; }
figure img { max-width: 100%; max-height: 300px; border: 1px solid #ddd; }  /* a thumbnail: click for the picture */
figcaption { font-size: 0.8em; color: #555; }
.missing { display: inline-block; margin: 0.4em; padding: 1.5em; border: 1px dashed #aaa; color: #777; font-size: 0.85em; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0; }
td, th { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: left; }
code { font-size: 0.95em; }
"""


def esc(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _figure(p: Picture, ran: frozenset[str] = frozenset()) -> str:
    if not p.present:
        why = "not written (see its metrics)" if p.stage in ran else "not run yet"
        return f'<div class="missing">{esc(p.caption)}: {why} (stage <code>{esc(p.stage)}</code>)</div>'
    return (f'<figure><a href="{esc(p.path)}"><img src="{esc(p.path)}" alt="{esc(p.caption)}"></a>'
            f"<figcaption>{esc(p.caption)}</figcaption></figure>")


def _section(kind: str, s: Section, ran: frozenset[str]) -> str:
    parts = [f'<section id="{kind}-{esc(s.id)}"><h3>{esc(s.id)}</h3>']
    parts += [_figure(p, ran) for p in s.pictures]
    if kind == "scene":
        if s.links:
            parts.append("<ul>" + "".join(f'<li><a href="{esc(href)}">{esc(text)}</a></li>'
                                          for text, href in s.links) + "</ul>")
        else:
            parts.append('<p class="missing">robot replay: not run yet (stage <code>execute</code>)</p>')
    return "\n".join(parts + ["</section>"])


def _value(v: Any) -> str:
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.4g}"
    if isinstance(v, list):
        return f"[{len(v)} values]" if len(v) > 6 else "[" + ", ".join(_value(x) for x in v) + "]"
    return str(v)


def flatten(d: Any, prefix: str = "") -> Iterable[tuple[str, str]]:
    """Nested metrics as (dotted key, shown value) rows."""
    if isinstance(d, dict):
        for k, v in d.items():
            yield from flatten(v, f"{prefix}.{k}" if prefix else str(k))
    else:
        yield prefix, _value(d)


def _stage_rows(stages: tuple[StageSummary, ...]) -> str:
    head = "<tr><th>stage</th><th>metrics</th><th>git commit</th><th>params hash</th></tr>"
    rows = []
    for s in stages:
        v = s.version
        if s.metrics is None:
            rows.append(f"<tr><td>{esc(s.name)}</td><td>not run yet</td><td></td><td></td></tr>")
            continue
        commit = f"{v.commit} ({v.state})" if v.commit else v.state
        rows.append(f'<tr><td>{esc(s.name)}</td><td><a href="metrics/{esc(s.name)}.json">metrics/{esc(s.name)}.json</a>'
                    f"</td><td><code>{esc(commit)}</code></td><td><code>{esc(v.params or 'no params section')}</code></td></tr>")
    return "<table>" + head + "".join(rows) + "</table>"


def _stage_metrics(s: StageSummary) -> str:
    if s.metrics is None:
        return ""
    rows = "".join(f"<tr><td><code>{esc(k)}</code></td><td>{esc(v)}</td></tr>" for k, v in flatten(s.metrics))
    return f"<details><summary>{esc(s.name)} metrics</summary><table>{rows}</table></details>"


def render(c: Contents, title: str, overview: list[Picture], screenshot: tuple[str, str]) -> str:
    """The page's HTML. overview: the report's own pictures; screenshot: (href, caption)."""
    ran = frozenset(s.name for s in c.stages if s.metrics is not None)
    table1 = (MarkdownIt("commonmark").enable("table").render(c.table1) if c.table1 is not None
              else '<p class="missing">Table I: not run yet (stage <code>evaluate</code>)</p>')
    nav = ['<a href="#overview">overview</a>', '<a href="#videos">videos</a>', '<a href="#scenes">test scenes</a>',
           '<a href="#table1">Table I</a>', '<a href="#stages">stages</a>']
    body = [f"<h1>{esc(title)}</h1>", "<nav>" + "".join(nav) + "</nav>",
            f'<p><a href="{esc(screenshot[0])}">{esc(screenshot[1])}</a></p>',
            '<section id="overview"><h2>Across videos</h2>', *[_figure(p, ran) for p in overview], "</section>",
            '<section id="videos"><h2>Videos</h2>', *[_section("video", s, ran) for s in c.videos], "</section>",
            '<section id="scenes"><h2>Test scenes</h2>', *[_section("scene", s, ran) for s in c.scenes], "</section>",
            f'<section id="table1"><h2>Table I</h2>{table1}', *[_figure(p, ran) for p in c.evaluation], "</section>",
            '<section id="stages"><h2>Stages: metrics and the parameter version they came from</h2>',
            _stage_rows(c.stages), *[_stage_metrics(s) for s in c.stages], "</section>"]
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f'<link rel="icon" href="data:,"><title>{esc(title)}</title><style>{STYLE}</style></head>\n<body>\n'
            + "\n".join(body) + "\n</body></html>\n")
