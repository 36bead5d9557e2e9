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
- ``steps_to_paid.md``: the same for the greedy policy's expected payments
  per episode against an optimal policy's (:func:`paid_fraction`): the steps
  until they stay within 5 % of the optimum's (results that have payments);
- ``report.md`` and ``report.html``: a page with both figures and the table.

Plots need matplotlib and the intervals scipy: ``pip install 'nmrl[experiments]'``.
"""

from __future__ import annotations

import html
import math
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from nmrl._files import parse_json, read_input, write_atomically
from nmrl.agents.registry import kind_of
from nmrl.errors import FormatError, NmrlError
from nmrl.experiments.results import read_results
from nmrl.experiments.stats import iqm_interval, iqm_intervals, steps_quantiles, steps_to

__all__ = ["Report", "paid_fraction", "steps_table", "write_report"]

LEVEL = 0.95


@dataclass
class Report:
    """The files :func:`write_report` wrote."""

    folder: Path
    figures: list[Path]
    table: Path
    markdown: Path
    html: Path


def _points(rows: list[dict[str, Any]], column: str) -> dict[tuple[str, str], list[list[Any]]]:
    """Per (task, agent): each run's (step, ``column``) pairs, in step order."""
    by: dict[tuple[str, str], dict[int, list[tuple[int, float]]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for row in rows:
        by[(row["task"], row["agent"])][row["run"]].append((row["step"], row[column]))
    return {key: [sorted(points) for points in runs.values()] for key, runs in by.items()}


def _curves(rows: list[dict[str, Any]], column: str) -> dict[tuple[str, str], np.ndarray]:
    """Per (task, agent): an array (runs, checkpoints) of ``column``."""
    out: dict[tuple[str, str], np.ndarray] = {}
    for key, curves in _points(rows, column).items():
        n = min(len(c) for c in curves)  # unfinished sweeps: the common prefix
        out[key] = np.array([[v for _, v in c[:n]] for c in curves])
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


def paid_fraction(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows with ``paid``: the greedy policy's expected payments over an
    optimal policy's (NaN where the optimum is never paid or not known).

    A policy that ignores the non-Markovian reward is paid by chance only, so
    this separates agents that learned the reward from those that did not
    where the normalised value, dominated by the costs of moving, does not.
    """
    out = []
    for row in rows:
        best = row.get("optimal_payments", math.nan)
        ok = isinstance(best, float) and math.isfinite(best) and best > 0.0
        out.append({**row, "paid": row["payments"] / best if ok else math.nan})
    return out


def steps_table(
    rows: list[dict[str, Any]], level: float = LEVEL, column: str = "normalised"
) -> list[dict[str, Any]]:
    """Per (task, agent): steps until ``column`` (by default the normalised value)
    stays at or above ``level``.

    With ``column="paid"`` (on :func:`paid_fraction`'s rows): until the greedy
    policy's expected payments stay within ``1 - level`` of the optimum's.

    Returns
    -------
    list of dict
        Keys ``task``, ``agent``, ``runs``, ``reached``, ``median``, ``low``,
        ``high`` (25th / 75th percentile; ``inf``: not reached), ``ratio`` (the
        median over the oracle's with the same RL algorithm, or None),
        ``final_iqm``, ``final_low``, ``final_high`` (IQM of the last
        value of ``column`` and its 95 % bootstrap interval).
    """
    table: list[dict[str, Any]] = []
    medians: dict[tuple[str, str], float] = {}
    for (task, agent), curves in _points(rows, column).items():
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
        oracle_name = kind_of(entry["agent"]).algorithm.name + "+oracle"
        oracle = medians.get((entry["task"], oracle_name))
        ok = oracle is not None and math.isfinite(oracle) and math.isfinite(entry["median"])
        entry["ratio"] = entry["median"] / oracle if ok and oracle else None
    return table


def _k(steps: float) -> str:
    if math.isinf(steps):
        return "never"
    return f"{steps / 1e6:g}M" if steps >= 1e6 else f"{steps / 1e3:g}k"


def _table_markdown(table: list[dict[str, Any]], final: str = "normalised") -> str:
    lines = [
        f"| task | agent | steps to {LEVEL:.0%} (median) | 25–75 % | reached | × oracle "
        f"| final {final} (IQM, 95 % CI) |",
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


_KINDS = {
    "vanilla": "vanilla", "oracle": "oracle", "lstar": "L*", "kv": "KV", "lsharp": "L#",
    "edsm": "EDSM",
}  # fmt: skip
_COLOURS = {
    "vanilla": "tab:grey", "oracle": "black", "L*": "tab:red", "KV": "tab:orange",
    "L#": "tab:purple", "EDSM": "tab:blue",
}  # fmt: skip
_STYLES = {"vanilla": ":", "oracle": "--", "L*": "-", "KV": "-", "L#": "-", "EDSM": "-"}
_MODIFIER_STYLES: dict[tuple[str, ...], Any] = {
    ("crm",): "-.",
    ("rs",): (0, (6, 2)),
    ("crm", "rs"): (0, (3, 1, 1, 1, 1, 1)),
}
Band = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # steps, centre, low, high


def _grid(
    plt: Any,
    agents: list[str],
    panels: list[str],
    band: Any,
    ylabel: str,
    title: str,
    path: Path,
    level: float | None = None,
) -> Path:
    """One row per RL algorithm, one column per panel, one line per automaton kind (as the
    paper's Figure 2 splits Q-learning and R-max)."""
    from matplotlib.ticker import EngFormatter

    algorithms = list(dict.fromkeys(kind_of(a).algorithm.name for a in agents))
    fig, axes = plt.subplots(
        len(algorithms), len(panels), figsize=(3.6 * len(panels), 2.9 * len(algorithms) + 0.9),
        squeeze=False, sharex=True, sharey="row",
    )  # fmt: skip
    for i, algorithm in enumerate(algorithms):
        for j, panel in enumerate(panels):
            ax = axes[i][j]
            for agent in agents:
                kind = kind_of(agent)
                if kind.algorithm.name != algorithm:
                    continue
                found: Band | None = band(panel, agent)
                if found is None:
                    continue
                x, centre, low, high = found
                name = _KINDS.get(kind.source.name, kind.source.name)
                colour = _COLOURS.get(name)
                style = _MODIFIER_STYLES.get(kind.modifiers) or _STYLES.get(name, "-")
                label = " + ".join([name, *(m.upper() for m in kind.modifiers)])
                ax.plot(x, centre, ls=style, color=colour, label=label, lw=1.5)
                ax.fill_between(x, low, high, color=colour, alpha=0.15, lw=0)
            if level is not None:
                ax.axhline(level, color="grey", lw=0.6, ls=":")
            ax.set_title(f"{panel}: {algorithm}", fontsize=10)
            ax.xaxis.set_major_formatter(EngFormatter(sep=""))
            ax.grid(alpha=0.3)
            if i == len(algorithms) - 1:
                ax.set_xlabel("steps")
        axes[i][0].set_ylabel(ylabel)
        axes[i][0].legend(fontsize=8, loc="lower right")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _figures(rows: list[dict[str, Any]], folder: Path, title: str) -> list[Path]:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise NmrlError("the plots need matplotlib: pip install 'nmrl[experiments]'") from None
    tasks, agents = _order(rows, "task"), _order(rows, "agent")
    steps = _steps(rows)
    returns = _curves(rows, "eval_return")
    normalised = _curves(rows, "normalised")

    def mean_std(task: str, agent: str) -> Band | None:
        values = returns.get((task, agent))
        if values is None or values.size == 0:
            return None
        mean, std = values.mean(axis=0), values.std(axis=0)
        return steps[(task, agent)][: values.shape[1]], mean, mean - std, mean + std

    def iqm(panel: str, agent: str) -> Band | None:
        members = tasks if panel == "all tasks" else [panel]
        arrays = [normalised[(t, agent)] for t in members if (t, agent) in normalised]
        if not arrays:
            return None
        n = min(a.shape[1] for a in arrays)
        centre, low, high = iqm_intervals([a[:, :n] for a in arrays], resamples=1000)
        return steps[(members[0], agent)][:n], centre, low, high

    figures = [
        _grid(plt, agents, tasks, mean_std, "evaluation return\n(mean ± std over runs)",
              f"{title}: discounted return of the greedy policy", folder / "returns.png"),
        _grid(plt, agents, [*tasks, "all tasks"], iqm, "normalised value\n(IQM, 95% CI)",
              f"{title}: exact value of the greedy policy (0: random play, 1: optimal)",
              folder / "normalised.png", level=LEVEL),
    ]  # fmt: skip
    training = _curves(rows, "training")
    if any(np.isfinite(a).any() for a in training.values()):

        def quartiles(task: str, agent: str) -> Band | None:
            values = training.get((task, agent))
            if values is None or values.size == 0:
                return None
            low, centre, high = np.percentile(values, [25, 50, 75], axis=0)
            return steps[(task, agent)][: values.shape[1]], centre, low, high

        figures.append(
            _grid(plt, agents, tasks, quartiles, "reward per step / optimum's\n(median, 25-75 %)",
                  f"{title}: the training episodes' reward per step", folder / "training.png",
                  level=LEVEL)
        )  # fmt: skip
    return figures


def training_table(rows: list[dict[str, Any]], level: float = LEVEL) -> str:
    """Per (task, agent), as markdown: the first checkpoint from which the median over
    runs of ``training`` stays at or above ``level`` (the reward-machine benchmarks'
    criterion), and the median and 25-75 % at the last checkpoint."""
    lines = [
        f"| task | agent | median ≥ {level:.0%} from | final median | final 25–75 % |",
        "|---|---|---|---|---|",
    ]
    steps = _steps(rows)
    for (task, agent), values in _curves(rows, "training").items():
        if not values.size or not np.isfinite(values).all():
            continue
        median = np.median(values, axis=0)
        x = steps[(task, agent)][: values.shape[1]]
        held = np.flatnonzero(np.minimum.accumulate(median[::-1] >= level)[::-1])
        start = _k(float(x[held[0]])) if held.size else "never"
        low, high = np.percentile(values[:, -1], [25, 75])
        lines.append(f"| {task} | {agent} | {start} | {median[-1]:.3f} | {low:.3f}–{high:.3f} |")
    return "\n".join(lines) + "\n"


def _html_table(markdown: str) -> str:
    rows: list[str] = []
    for line in markdown.splitlines():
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
    config_path = folder / "config.json"
    if config_path.exists():
        config = parse_json(read_input(config_path, what="config"), where=str(config_path))
        if not isinstance(config, dict):
            raise FormatError("not a config (a JSON object)", where=str(config_path))
    title = config.get("description") or config.get("name") or folder.name
    out = folder / "report"
    out.mkdir(parents=True, exist_ok=True)
    figures = _figures(rows, out, title)
    table = steps_table(rows)
    table_md = _table_markdown(table)
    table_path = out / "steps_to_95.md"
    write_atomically(table_path, table_md)
    paid_rows = paid_fraction(rows)
    paid_md = paid_html = ""
    if any(math.isfinite(r["paid"]) for r in paid_rows):
        paid = steps_table(paid_rows, column="paid")
        paid_table = _table_markdown(paid, final="payments / optimum's")
        write_atomically(out / "steps_to_paid.md", paid_table)
        heading = f"Steps until the expected payments stay within {1 - LEVEL:.0%} of the optimum's"
        paid_md = f"\n## {heading}\n\n{paid_table}"
        paid_html = f"<h2>{html.escape(heading)}</h2>\n{_html_table(paid_table)}\n"
    run_seconds: dict[tuple[str, str, int], float] = {}
    for r in rows:
        key = (r["task"], r["agent"], r["run"])
        run_seconds[key] = max(run_seconds.get(key, 0.0), r["wall_time"])
    runs, seconds = run_seconds, sum(run_seconds.values())
    facts = (
        f"{len(runs)} runs, {config.get('steps', '?')} steps each, evaluated every "
        f"{config.get('eval_every', '?')} steps over {config.get('eval_episodes', '?')} "
        f"episodes; {seconds:.0f} s of run time in all"
        + (" (the --quick variant)" if config.get("quick") else "")
        + (f"; nmrl {config['nmrl_version']}" if "nmrl_version" in config else "")
    )
    training_md = training_html = ""
    if any(p.name == "training.png" for p in figures):
        trained = training_table(rows)
        write_atomically(out / "training.md", trained)
        heading = "The training episodes' reward per step over the optimum's (median, 25–75 %)"
        training_md = f"\n## {heading}\n\n![training](training.png)\n\n{trained}"
        training_html = (
            f"<h2>{html.escape(heading)}</h2>\n<img src='training.png'>\n{_html_table(trained)}\n"
        )
    markdown = (
        f"# {title}\n\n{facts}.\n\n"
        "## Evaluation return (the paper's measure: mean ± std over runs)\n\n"
        "![returns](returns.png)\n\n"
        "## Exact normalised value (IQM over runs, 95 % stratified bootstrap interval)\n\n"
        "![normalised](normalised.png)\n\n"
        f"## Steps until the normalised value stays at or above {LEVEL:.0%}\n\n{table_md}"
        f"{paid_md}{training_md}"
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
        f"{_html_table(table_md)}\n{paid_html}{training_html}</body></html>\n"
    )
    html_path = out / "report.html"
    write_atomically(html_path, page)
    return Report(folder=out, figures=figures, table=table_path, markdown=md_path, html=html_path)
