"""Results of a sweep as tidy rows: one row per (task, agent, run, checkpoint).

The columns (:data:`COLUMNS`):

``task``, ``agent``, ``run`` (the run's index), ``seed`` (the agent's seed),
``step`` (the checkpoint), ``agent_steps`` (steps actually taken: agents that
learn whole episodes may pass the checkpoint by less than an episode),
``eval_return`` (mean discounted return of the greedy policy over the
evaluation episodes, the paper's measure), ``value`` (its exact expected
discounted return), ``normalised`` ((value − random) / (optimal − random):
0 is uniformly random play, 1 the optimum), ``optimal``, ``regret``
((optimal − value) in units of the task's largest reward: 1 is one payment
short), ``payments`` (the expected number of steps per episode at which the
greedy policy is paid a reward of the spec, any type, undiscounted) and
``optimal_payments`` (the same for an optimal policy; both NaN without a
step limit), ``automaton_states`` (states of the automata the policy sees, summed over
reward types), ``training`` (with a ``training_window``: the last that many
training episodes' mean reward per step over an optimal policy's played with
ε = 0.1, the reward-machine benchmarks' measure; NaN otherwise),
``membership_queries`` and ``equivalence_queries`` (L*
agents; 0 otherwise), ``wall_time`` (seconds since the run started).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from nmrl._files import read_input, write_atomically
from nmrl.errors import FormatError

if TYPE_CHECKING:
    from nmrl.experiments.runner import RunPlan

__all__ = ["COLUMNS", "read_results", "read_runs", "write_results"]

COLUMNS = (
    "task",
    "agent",
    "run",
    "seed",
    "step",
    "agent_steps",
    "eval_return",
    "value",
    "normalised",
    "optimal",
    "regret",
    "payments",
    "optimal_payments",
    "automaton_states",
    "training",
    "membership_queries",
    "equivalence_queries",
    "wall_time",
)
#: Columns added since the first results files, which read as NaN there.
_ADDED = ("regret", "payments", "optimal_payments", "training")
_TEXT = ("task", "agent")
_INT = ("run", "seed", "step", "agent_steps", "automaton_states", "membership_queries",
        "equivalence_queries")  # fmt: skip


def read_runs(out: str | Path) -> list[dict[str, Any]]:
    """Every finished run's document in ``out/runs`` (see :func:`~nmrl.experiments.run_one`)."""
    folder = Path(out) / "runs"
    documents = []
    for path in sorted(folder.glob("*/*/run-*.json")):
        try:
            documents.append(json.loads(path.read_text()))
        except (OSError, json.JSONDecodeError):
            continue  # the runner does such a run again
    return documents


def write_results(out: str | Path, grid: Sequence[RunPlan] | None = None) -> Path:
    """Write ``out/results.csv`` from the finished runs, atomically.

    Rows follow the order of ``grid`` (the sweep's plans), so the file is the
    same whatever order the runs finished in; without a grid, sorted.
    """
    out = Path(out)
    documents = read_runs(out)
    if grid is not None:
        order = {(p.task, p.agent, p.run): i for i, p in enumerate(grid)}
        documents = [d for d in documents if _key(d) in order]
        documents.sort(key=lambda d: order[_key(d)])
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for document in documents:
        for row in document["rows"]:
            writer.writerow({k: _format(row.get(k, math.nan)) for k in COLUMNS})
    path = out / "results.csv"
    write_atomically(path, buffer.getvalue())
    return path


def _key(document: dict[str, Any]) -> tuple[str, str, int]:
    plan = document["plan"]
    return plan["task"], plan["agent"], plan["run"]


def _format(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)  # round-trips exactly
    return str(value)


def read_results(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a ``results.csv`` (or of the folder that holds one), typed.

    Raises
    ------
    FormatError
        If the file is missing or its header is not :data:`COLUMNS`.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "results.csv"
    text = read_input(path, what="results file")
    reader = csv.DictReader(io.StringIO(text))
    header = tuple(reader.fieldnames or ())
    # Files written before a column was added lack it (in COLUMNS' order otherwise).
    older = header == tuple(c for c in COLUMNS if c in header) and set(COLUMNS) - set(
        header
    ) <= set(_ADDED)
    if not older:
        raise FormatError(f"the header is not {','.join(COLUMNS)}", where=f"{path}:1")
    missing = dict.fromkeys((c for c in _ADDED if c not in header), "nan")
    rows = []
    for line, raw in enumerate(reader, start=2):
        try:
            row: dict[str, Any] = {}
            for key, value in {**raw, **missing}.items():
                if key in _TEXT:
                    row[key] = value
                elif key in _INT:
                    row[key] = int(value)
                else:
                    row[key] = float(value) if value not in ("", "nan") else math.nan
        except (TypeError, ValueError) as err:
            raise FormatError(f"bad value: {err}", where=f"{path}:{line}") from None
        rows.append(row)
    return rows
