"""Whether two results folders of one sweep hold the same runs, row for row.

Usage::

    python benchmarks/same_runs.py BEFORE AFTER

Compares every run that both folders hold (``runs/<task>/<agent>/run-<i>.json``,
as :func:`nmrl.experiments.run_sweep` writes them): its checkpoint rows, in
the columns both versions record, but the wall time; and its learned
automata. Prints how many runs each folder holds, how many both do, and
each run that differs, with its first differing column; exits 1 if any does.
Used to show that a change of structure moved no result ("nothing moves").
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

#: Columns that depend on the machine, not on the run.
IGNORED = {"wall_time"}


def runs(folder: Path) -> dict[str, Path]:
    """Each run file under ``folder`` (a sweep's folder, or one that holds sweeps)."""
    return {str(p.relative_to(folder)): p for p in sorted(folder.glob("**/runs/*/*/run-*.json"))}


def difference(a: dict[str, Any], b: dict[str, Any]) -> str | None:
    """The first difference between two results of one run, or None."""
    if len(a["rows"]) != len(b["rows"]):
        return f"{len(a['rows'])} checkpoints against {len(b['rows'])}"
    for x, y in zip(a["rows"], b["rows"], strict=True):
        for column in sorted((x.keys() & y.keys()) - IGNORED):
            if x[column] != y[column] and not (x[column] != x[column] and y[column] != y[column]):
                return f"step {x['step']}: {column} {x[column]!r} against {y[column]!r}"
    if a["automata"] != b["automata"]:
        return "the learned automata differ"
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    args = parser.parse_args()
    before, after = runs(args.before), runs(args.after)
    both = sorted(before.keys() & after.keys())
    differ = 0
    for name in both:
        why = difference(json.loads(before[name].read_text()), json.loads(after[name].read_text()))
        if why is not None:
            differ += 1
            print(f"differs: {name}: {why}")
    print(f"{len(before)} runs before, {len(after)} after, {len(both)} in both, {differ} differ")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
