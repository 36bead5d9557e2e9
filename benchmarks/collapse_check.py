"""Do EDSM agents collapse? Many seeds of the EDSM agents, best checkpoint against last.

Usage::

    python benchmarks/collapse_check.py --config experiments/robot_world --out DIR
    python benchmarks/collapse_check.py --config experiments/bandit --out DIR --runs 20

Runs (or resumes, in ``DIR``) the shipped config cut to its EDSM agents and,
as the yardstick of what the RL algorithm's own exploration does to a curve,
the same algorithms given the true automata (the oracle agents), with
``--runs`` runs of ``--steps`` steps evaluated every ``--eval-every`` (by
default 20 runs of the quick protocol: 4M steps, every 200k on Robot World),
then prints, for each task and agent, how each run's last checkpoint compares
with its best: the exact normalised value and the greedy policy's expected
payments against the optimum's. A run has *dropped* when its last
normalised value is more than ``--drop`` below its best; its deepest dip is
the most it fell below its best so far at any checkpoint, the measure of the
RL algorithm's own noise when read off the oracle agents.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
from pathlib import Path
from typing import Any

from nmrl.errors import NmrlError
from nmrl.experiments import load_config, run_sweep

EDSM = ("qlearning+edsm", "rmax+edsm")
AGENTS = (*EDSM, "qlearning+oracle", "rmax+oracle")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--config", default="experiments/robot_world")
    parser.add_argument("--out", required=True)
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--steps", type=float, default=None, help="default: the [quick] table's")
    parser.add_argument("--eval-every", type=float, default=None)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--drop", type=float, default=0.05)
    parser.add_argument("--analyse-only", action="store_true", help="run nothing, read DIR")
    args = parser.parse_args()
    if args.runs < 1 or args.workers < 1:
        parser.error("--runs and --workers take at least 1")
    if any(v is not None and v < 1 for v in (args.steps, args.eval_every)):
        parser.error("--steps and --eval-every take at least 1")
    try:
        if not args.analyse_only:
            quick = load_config(args.config, quick=True)
            config = dataclasses.replace(
                load_config(args.config),
                name=f"{quick.name}_edsm{args.runs}",
                agents=tuple(a for a in quick.agents if a in AGENTS),
                runs=args.runs,
                steps=int(args.steps or quick.steps),
                eval_every=int(args.eval_every or quick.eval_every),
            )
            run_sweep(config, args.out, workers=args.workers)
    except NmrlError as err:
        parser.error(str(err))  # exit 2, the message as nmrl's command gives it
    if not any((Path(args.out) / "runs").glob("*/*/run-*.json")):
        parser.error(f"{args.out} holds no finished runs")
    report(Path(args.out), args.drop)


def report(out: Path, drop: float) -> None:
    runs: dict[tuple[str, str], list[list[dict[str, Any]]]] = {}
    for path in (out / "runs").glob("*/*/run-*.json"):
        rows = json.loads(path.read_text())["rows"]
        runs.setdefault((rows[0]["task"], rows[0]["agent"]), []).append(rows)
    for curves in runs.values():
        curves.sort(key=lambda c: int(c[0]["run"]))
    print(f"{out}: a drop is a last normalised value more than {drop} below the run's best\n")
    print(
        "| task | agent | runs | last normalised, median (min) | best − last, max "
        "| dropped | deepest dip, max | last payments / optimum's, min "
        "| s a run, median (max) |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for (task, agent), curves in sorted(runs.items()):
        last = [c[-1]["normalised"] for c in curves]
        gaps = [max(r["normalised"] for r in c) - c[-1]["normalised"] for c in curves]
        paid = [c[-1]["payments"] / c[-1]["optimal_payments"] for c in curves]
        seconds = [c[-1]["wall_time"] for c in curves]
        dropped = [c[0]["run"] for c, g in zip(curves, gaps, strict=True) if g > drop]
        dips = [_deepest_dip([r["normalised"] for r in c]) for c in curves]
        print(
            f"| {task} | {agent} | {len(curves)} | {statistics.median(last):.3f} "
            f"({min(last):.3f}) | {max(gaps):.3f} | {len(dropped)}"
            f"{' (runs ' + ', '.join(map(str, dropped)) + ')' if dropped else ''} "
            f"| {max(dips):.3f} | {min(paid):.2f} | {statistics.median(seconds):.0f} ({max(seconds):.0f}) |"
        )


def _deepest_dip(values: list[float]) -> float:
    """The most a curve falls below its best so far, at any checkpoint."""
    best, dip = float("-inf"), 0.0
    for v in values:
        best = max(best, v)
        dip = max(dip, best - v)
    return dip


if __name__ == "__main__":
    main()
