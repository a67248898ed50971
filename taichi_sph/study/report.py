"""``report.html``: the study's table and plots (PNG files next to it, drawn with matplotlib).

A parameter study gets one plot per collected output and varied key with numeric values
(the output against the key; with several keys, one line per combination of the others).
The verification study gets its pass/fail table (each check's criterion and measured value)
and each case's comparison plot (:mod:`taichi_sph.validation_plots`).  The page has no
scripts and no external links: open it from the study directory.
"""

from __future__ import annotations

import html
import os
import re
from pathlib import Path

from .results import results_rows

from ..validation_plots import DPI, SIZE, _plt

PLOT_DIR = "plots"


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_\-]+", "_", text).strip("_")


def _number(v):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    return float(v)


def study_plots(study_dir: Path, meta: dict, tasks, results) -> list[Path]:
    """One PNG per (collected output, numeric varied key): the finished runs' values."""
    plt = _plt()
    out = Path(study_dir) / PLOT_DIR
    out.mkdir(exist_ok=True)
    for old in out.glob("*_vs_*.png"):  # the plots of outputs or keys the study no longer has
        old.unlink()
    paths = []
    keys = meta["keys"]
    done = [(t, r) for t, r in zip(tasks, results) if r is not None and r["status"] == "done"]
    for c in meta["collect"]:
        for key in keys:
            pts = [(t.params, _number(t.params.get(key)), r["outputs"].get(c.name)) for t, r in done]
            pts = [p for p in pts if p[1] is not None and p[2] is not None]
            if not pts:
                continue
            others = [k for k in keys if k != key]
            groups: dict = {}
            for params, x, y in pts:
                label = ", ".join(f"{k.split('.')[-1]} = {params.get(k)}" for k in others)
                groups.setdefault(label, []).append((x, y))
            fig, ax = plt.subplots(figsize=SIZE, dpi=DPI)
            for label, xy in groups.items():
                xy.sort()
                ax.plot([p[0] for p in xy], [p[1] for p in xy], "o-", label=label or None)
            ax.set_xlabel(key)
            ax.set_ylabel(f"{c.name} ({c.file}: {c.column}" + (f", {c.reduce}" if c.reduce else "")
                          + (f" over {c.window[0]:g}..{c.window[1]:g} s" if c.window else "") + ")")
            ax.set_title(f"{meta['name']}: {c.name} against {key.split('.')[-1]}", fontsize=10)
            if any(groups):
                ax.legend(fontsize=8)
            ax.grid(alpha=0.3)
            fig.tight_layout()
            path = out / f"{_slug(c.name)}_vs_{_slug(key)}.png"
            fig.savefig(path, dpi=DPI)
            plt.close(fig)
            paths.append(path)
    return paths


def _table(header, rows) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(v))}</td>" for v in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


STYLE = ("body{font-family:sans-serif;margin:1.5em;max-width:70em} table{border-collapse:collapse;font-size:0.85em}"
         " td,th{border:1px solid #bbb;padding:0.2em 0.5em;text-align:left} th{background:#eee}"
         " .PASS{background:#d8f0d8} .FAIL{background:#f6d0d0} .failed{background:#f6d0d0}"
         " img{max-width:100%;margin:0.5em 0} pre{background:#f6f6f6;padding:0.5em;font-size:0.8em}")


def _page(title: str, parts: list) -> str:
    return (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{html.escape(title)}</title>"
            f"<style>{STYLE}</style></head><body>\n<h1>{html.escape(title)}</h1>\n" + "\n".join(parts)
            + "\n</body></html>\n")


def write_study_report(study_dir, meta: dict, tasks, results) -> Path:
    study_dir = Path(study_dir)
    plots = study_plots(study_dir, meta, tasks, results)
    header, rows = results_rows(meta, tasks, results)
    n_done = sum(r is not None and r["status"] == "done" for r in results)
    n_failed = sum(r is not None and r["status"] != "done" for r in results)
    parts = [f"<p>Base case <code>{html.escape(meta['case'])}</code>"
             + (f", for every run <code>{html.escape(' '.join(meta['fixed']))}</code>" if meta.get("fixed") else "")
             + f". {len(tasks)} runs: {n_done} done, {n_failed} failed, {len(tasks) - n_done - n_failed} pending. "
               f"The numbers are in <a href=\"results.csv\">results.csv</a>.</p>",
             "<h2>Runs</h2>", _table(header, rows), "<h2>Plots</h2>"]
    parts += [f"<p><img src=\"{PLOT_DIR}/{p.name}\" alt=\"{html.escape(p.stem)}\"></p>" for p in plots]
    if not plots:
        parts.append("<p>No plot: no finished run has a numeric varied key and a collected value.</p>")
    path = study_dir / "report.html"
    path.write_text(_page(f"Study {meta['name']}", parts))
    return path


def write_verify_report(study_dir, meta: dict, tasks, results) -> Path:
    study_dir = Path(study_dir)
    rows, parts = [], []
    for task, res in zip(tasks, results):
        if res is None:
            rows.append((task.name, "-", "-", "-", "pending", ""))
            continue
        if "checks" not in res:
            rows.append((task.name, "(run)", "-", "-", "FAIL", res["message"]))
            continue
        for c in res["checks"]:
            rows.append((task.name, c["name"], c["measured"], c["criterion"], c["verdict"], c["note"]))
        if res["status"] != "done":
            rows.append((task.name, "(run)", "-", "-", "FAIL", res["message"]))
    graded = [r for r in rows if r[4] in ("PASS", "FAIL", "pending")]
    n_pass = sum(r[4] == "PASS" for r in graded)
    cases_ok = sum(r is not None and r["status"] == "done" and r.get("passed") for r in results)
    head = ["case", "check", "measured", "criterion", "verdict", "note"]
    table = ("<table><thead><tr>" + "".join(f"<th>{h}</th>" for h in head) + "</tr></thead><tbody>"
             + "".join(f"<tr class=\"{html.escape(r[4])}\">" + "".join(f"<td>{html.escape(str(v))}</td>" for v in r)
                       + "</tr>" for r in rows) + "</tbody></table>")
    parts.append(f"<p>{meta.get('description', '')} {cases_ok} of {len(tasks)} cases passed every check; "
                 f"{n_pass} of {len(graded)} checks passed. Numbers per case: "
                 f"<a href=\"results.csv\">results.csv</a>.</p>")
    parts += ["<h2>Checks</h2>", table, "<h2>Comparisons</h2>"]
    for task, res in zip(tasks, results):
        parts.append(f"<h3>{html.escape(task.name)}</h3>")
        if res is not None and res.get("plot") and task.plot and Path(task.plot).is_file():
            rel = Path(os.path.relpath(task.plot, study_dir.resolve())).as_posix()
            parts.append(f"<p><img src=\"{html.escape(rel)}\" alt=\"{html.escape(task.name)}\"></p>")
        if res is not None and res.get("report"):
            parts.append(f"<pre>{html.escape(res['report'])}</pre>")
        elif res is not None:
            parts.append(f"<p class=\"failed\">{html.escape(res['message'])}</p>")
        if task.overrides:
            parts.append(f"<p>Run with <code>{html.escape(' '.join('--set ' + o for o in task.overrides))}</code>"
                         f"</p>")
    path = study_dir / "report.html"
    path.write_text(_page(meta.get("title", "Verification"), parts))
    return path
