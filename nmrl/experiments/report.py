"""The report of a sweep: the paper's figures, IQM curves, a steps-to-95 % table, a page.

:func:`write_report` reads a results folder (``results.csv`` and
``config.json``, as :func:`~nmrl.experiments.run_sweep` leaves them) and
writes into ``<folder>/report``:

- ``returns.png``: the paper's figure, one panel per task, the evaluation
  return (mean discounted return of the greedy policy over the evaluation
  episodes) against steps, mean ± one standard deviation over the runs;
- ``normalised.png``: the exact normalised value (0: random play, 1: the
  optimum), interquartile mean over the runs with a 95 % stratified
  bootstrap interval, one panel per task and one over all tasks;
- ``steps_to_95.md``: per (task, agent), the steps until the normalised value
  stays at or above 0.95 (median and 25–75 % over runs, how many runs got
  there, the ratio to the oracle agent with the same RL algorithm), and the
  final normalised value's IQM;
- ``report.md`` and ``report.html``: a page with both figures and the table.

Plots need matplotlib and the intervals scipy: ``pip install 'nmrl[experiments]'``.
"""

from __future__ import annotations

import html
import json
import math
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from nmrl._files import write_atomically
from nmrl.errors import FormatError, NmrlError
from nmrl.experiments.results import read_results
from nmrl.experiments.stats import iqm_interval, steps_quantiles, steps_to

__all__ = ["Report", "steps_table", "write_report"]

LEVEL = 0.95


@dataclass
class Report:
    """The files :func:`write_report` wrote."""

    folder: Path
    figures: list[Path]
    table: Path
    markdown: Path
    html: Path


def _curves(rows: list[dict[str, Any]], column: str) -> dict[tuple[str, str], np.ndarray]:
    """Per (task, agent): an array (runs, checkpoints) of ``column``, and the steps."""
    by: dict[tuple[str, str], dict[int, list[tuple[int, float]]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for row in rows:
        by[(row["task"], row["agent"])][row["run"]].append((row["step"], row[column]))
    out: dict[tuple[str, str], np.ndarray] = {}
    for key, runs in by.items():
        n = min(len(points) for points in runs.values())  # unfinished sweeps: common prefix
        out[key] = np.array([[v for _, v in sorted(points)[:n]] for points in runs.values()])
    return out


def _steps(rows: list[dict[str, Any]]) -> dict[tuple[str, str], np.ndarray]:
    by: dict[tuple[str, str], set[int]] = defaultdict(set)
    for row in rows:
        by[(row["task"], row["agent"])].add(row["step"])
    return {key: np.array(sorted(steps)) for key, steps in by.items()}


def _order(rows: list[dict[str, Any]], key: str) -> list[str]:
    seen: dict[str, None] = {}
    for row in rows:
        seen.setdefault(row[key], None)
    return list(seen)


def steps_table(rows: list[dict[str, Any]], level: float = LEVEL) -> list[dict[str, Any]]:
    """Per (task, agent): steps until the normalised value stays at or above ``level``.

    Returns
    -------
    list of dict
        Keys ``task``, ``agent``, ``runs``, ``reached``, ``median``, ``low``,
        ``high`` (25th / 75th percentile; ``inf``: not reached), ``ratio`` (the
        median over the oracle's with the same RL algorithm, or None),
        ``final_iqm``, ``final_low``, ``final_high`` (IQM of the last
        normalised value and its 95 % bootstrap interval).
    """
    by: dict[tuple[str, str], dict[int, list[tuple[int, float]]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for row in rows:
        by[(row["task"], row["agent"])][row["run"]].append((row["step"], row["normalised"]))
    table: list[dict[str, Any]] = []
    medians: dict[tuple[str, str], float] = {}
    for (task, agent), runs in by.items():
        curves = [sorted(points) for points in runs.values()]
        reached = [steps_to(c, level) for c in curves]
        median, low, high = steps_quantiles(reached)
        medians[(task, agent)] = median
        final = [c[-1][1] for c in curves]
        iqm, flow, fhigh = iqm_interval([final])
        table.append(
            {"task": task, "agent": agent, "runs": len(curves),
             "reached": sum(math.isfinite(r) for r in reached), "median": median, "low": low,
             "high": high, "final_iqm": iqm, "final_low": flow, "final_high": fhigh}
        )  # fmt: skip
    for entry in table:
        oracle = medians.get((entry["task"], entry["agent"].partition("+")[0] + "+oracle"))
        ok = oracle is not None and math.isfinite(oracle) and math.isfinite(entry["median"])
        entry["ratio"] = entry["median"] / oracle if ok and oracle else None
    return table


def _k(steps: float) -> str:
    if math.isinf(steps):
        return "never"
    return f"{steps / 1e6:g}M" if steps >= 1e6 else f"{steps / 1e3:g}k"


def _table_markdown(table: list[dict[str, Any]]) -> str:
    lines = [
        f"| task | agent | steps to {LEVEL:.0%} (median) | 25–75 % | reached | × oracle "
        "| final normalised (IQM, 95 % CI) |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for e in table:
        ratio = f"{e['ratio']:.2f}" if e["ratio"] is not None else "–"
        ci = "" if math.isnan(e["final_low"]) else f" [{e['final_low']:.3f}, {e['final_high']:.3f}]"
        lines.append(
            f"| {e['task']} | {e['agent']} | {_k(e['median'])} | {_k(e['low'])}–{_k(e['high'])} "
            f"| {e['reached']}/{e['runs']} | {ratio} | {e['final_iqm']:.3f}{ci} |"
        )
    return "\n".join(lines) + "\n"


def _figures(rows: list[dict[str, Any]], folder: Path, title: str) -> list[Path]:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise NmrlError("the plots need matplotlib: pip install 'nmrl[experiments]'") from None
    tasks, agents = _order(rows, "task"), _order(rows, "agent")
    colours = {a: plt.get_cmap("tab10")(i % 10) for i, a in enumerate(agents)}
    styles = {a: "--" if "+" not in a else ("-" if "oracle" not in a else ":") for a in agents}
    steps = _steps(rows)
    paths = []

    returns = _curves(rows, "eval_return")
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.2 * len(tasks), 3.4), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        for agent in agents:
            values = returns.get((task, agent))
            if values is None or values.size == 0:
                continue
            x = steps[(task, agent)][: values.shape[1]]
            mean, std = values.mean(axis=0), values.std(axis=0)
            ax.plot(x, mean, styles[agent], color=colours[agent], label=agent, lw=1.4)
            ax.fill_between(x, mean - std, mean + std, color=colours[agent], alpha=0.15, lw=0)
        ax.set_title(task)
        ax.set_xlabel("steps")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("evaluation return (mean ± std)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(agents), 8), frameon=False)
    fig.suptitle(f"{title}: average discounted return of the greedy policy")
    fig.tight_layout(rect=(0, 0.1, 1, 0.95))
    paths.append(folder / "returns.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    normalised = _curves(rows, "normalised")
    panels = [*tasks, "all tasks"]
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.4), squeeze=False)
    for ax, panel in zip(axes[0], panels, strict=True):
        for agent in agents:
            members = tasks if panel == "all tasks" else [panel]
            arrays = [normalised[(t, agent)] for t in members if (t, agent) in normalised]
            if not arrays:
                continue
            n = min(a.shape[1] for a in arrays)
            x = steps[(members[0], agent)][:n]
            stats = np.array(
                [iqm_interval([a[:, i] for a in arrays], resamples=1000, seed=i) for i in range(n)]
            )
            ax.plot(x, stats[:, 0], styles[agent], color=colours[agent], label=agent, lw=1.4)
            ax.fill_between(x, stats[:, 1], stats[:, 2], color=colours[agent], alpha=0.15, lw=0)
        ax.set_title(panel)
        ax.set_xlabel("steps")
        ax.set_ylim(-0.1, 1.05)
        ax.axhline(LEVEL, color="grey", lw=0.6, ls=":")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("normalised value (IQM, 95 % CI)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(agents), 8), frameon=False)
    fig.suptitle(f"{title}: exact value of the greedy policy (0 random play, 1 optimal)")
    fig.tight_layout(rect=(0, 0.1, 1, 0.95))
    paths.append(folder / "normalised.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def _html_table(table: list[dict[str, Any]]) -> str:
    rows: list[str] = []
    for line in _table_markdown(table).splitlines():
        if line.startswith("|---"):
            continue
        cells = [html.escape(c.strip()) for c in line.strip("|").split("|")]
        tag = "th" if not rows else "td"
        rows.append("<tr>" + "".join(f"<{tag}>{c}</{tag}>" for c in cells) + "</tr>")
    return "<table>\n" + "\n".join(rows) + "\n</table>"


def write_report(results: str | Path) -> Report:
    """Draw the figures and write the table and pages of a results folder.

    Parameters
    ----------
    results : str or Path
        A folder written by :func:`~nmrl.experiments.run_sweep`.

    Returns
    -------
    Report

    Raises
    ------
    FormatError
        If the folder holds no results.
    NmrlError
        If matplotlib or scipy is missing.
    """
    folder = Path(results)
    rows = read_results(folder)
    if not rows:
        raise FormatError("no finished runs yet", where=str(folder / "results.csv"))
    config: dict[str, Any] = {}
    if (folder / "config.json").exists():
        config = json.loads((folder / "config.json").read_text())
    title = config.get("description") or config.get("name") or folder.name
    out = folder / "report"
    out.mkdir(parents=True, exist_ok=True)
    figures = _figures(rows, out, title)
    table = steps_table(rows)
    table_md = _table_markdown(table)
    table_path = out / "steps_to_95.md"
    write_atomically(table_path, table_md)
    runs = {(r["task"], r["agent"], r["run"]) for r in rows}
    seconds = sum(
        max(r["wall_time"] for r in rows if (r["task"], r["agent"], r["run"]) == key)
        for key in runs
    )
    facts = (
        f"{len(runs)} runs, {config.get('steps', '?')} steps each, evaluated every "
        f"{config.get('eval_every', '?')} steps over {config.get('eval_episodes', '?')} "
        f"episodes; {seconds:.0f} s of run time in all"
        + (" (the --quick variant)" if config.get("quick") else "")
        + (f"; nmrl {config['nmrl_version']}" if "nmrl_version" in config else "")
    )
    markdown = (
        f"# {title}\n\n{facts}.\n\n"
        "## Evaluation return (the paper's measure: mean ± std over runs)\n\n"
        "![returns](returns.png)\n\n"
        "## Exact normalised value (IQM over runs, 95 % stratified bootstrap interval)\n\n"
        "![normalised](normalised.png)\n\n"
        f"## Steps until the normalised value stays at or above {LEVEL:.0%}\n\n{table_md}"
    )
    md_path = out / "report.md"
    write_atomically(md_path, markdown)
    page = (
        "<!DOCTYPE html>\n<html><head><meta charset='utf-8'>"
        f"<title>{html.escape(title)}</title>"
        "<style>body{font-family:sans-serif;max-width:1400px;margin:2em auto}"
        "img{max-width:100%}table{border-collapse:collapse}"
        "td,th{border:1px solid #ccc;padding:2px 8px;text-align:right}</style></head><body>\n"
        f"<h1>{html.escape(title)}</h1>\n<p>{html.escape(facts)}.</p>\n"
        "<h2>Evaluation return (mean ± std over runs)</h2>\n<img src='returns.png'>\n"
        "<h2>Exact normalised value (IQM, 95 % stratified bootstrap interval)</h2>\n"
        "<img src='normalised.png'>\n"
        f"<h2>Steps until the normalised value stays at or above {LEVEL:.0%}</h2>\n"
        f"{_html_table(table)}\n</body></html>\n"
    )
    html_path = out / "report.html"
    write_atomically(html_path, page)
    return Report(folder=out, figures=figures, table=table_path, markdown=md_path, html=html_path)
