"""NMR-agent benchmark: environment steps until the greedy policy is near-optimal.

Usage::

    python benchmarks/nmr_agents.py                       # all 8 tasks, all agents, 20 seeds
    python benchmarks/nmr_agents.py --env bandit --seeds 5
    python benchmarks/nmr_agents.py --tasks rw4 --agents rmax+lstar rmax+oracle
    python benchmarks/nmr_agents.py --env rw --agents rmax+edsm --set 'relearn="always"'

For each (task, agent, seed) the agent learns in chunks of ``every`` steps;
after each chunk its greedy policy is evaluated exactly
(:meth:`nmrl.solve.Evaluator.evaluate`): its normalised value (0 is random
play, 1 the optimum) and its expected non-Markovian payments per episode
against an optimal policy's. A figure is the first checkpoint from which
every later checkpoint, up to the budget, meets a target. Three targets, one
table each:

* the normalised value at least 0.95 ("steps to 95 %", the first version's);
* the normalised value at least 0.99;
* the payments at least 95 % of the optimum's ("paid within 5 %").

The normalised value of a policy that ignores the non-Markovian reward can
be near 1 where the costs of moving dominate the scale (vanilla R-max is at
0.83-0.97 on Robot World rewards 3 and 4), so the vanilla agents (``rmax``,
``qlearning``: the observation alone) run beside the others: a target
separates where they do not reach it. Runs that never get there count as not
reached (shown as ``>budget``); medians and percentiles are taken over all
seeds, unreached runs ranked last. A table gives the median and the
25th–75th percentiles over the seeds, how many reached the target, the ratio
of the median to the oracle agent's with the same RL algorithm, and the
interquartile mean at the budget of what the target measures.

All agents with one RL algorithm on one environment share its settings
(``SETTINGS``: exploration schedule and RL options, chosen so that the oracle
agent gets there within the budget; the learned-automaton agents get the
same), and every agent's own options are its defaults. Runs go in parallel
over the cores (``--workers``) through the experiment runner
(:func:`nmrl.experiments.run_sweep`): each finished run is saved in
``--out`` (default ``benchmarks/.runs``), so an interrupted benchmark resumes
when run again with the same arguments. Seeds derive from ``--root-seed``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import nmrl
from nmrl.experiments import ExperimentConfig, Task, run_sweep
from nmrl.experiments.report import paid_fraction, steps_table
from nmrl.experiments.results import read_results
from nmrl.spec import load_spec

ENVS = {"bandit": "nmrl/NonMarkovianBandit-v0", "rw": "nmrl/RobotWorld-v0"}
TASKS = {
    **{f"bandit{i}": f"bandit/reward{i}" for i in range(1, 5)},
    **{f"rw{i}": f"robot_world/reward{i}" for i in range(1, 5)},
}
AGENTS = (
    "qlearning",
    "qlearning+oracle",
    "qlearning+lstar",
    "qlearning+edsm",
    "rmax",
    "rmax+oracle",
    "rmax+lstar",
    "rmax+edsm",
)
# Per environment: budget, checkpoint interval, and the options every agent gets.
SETTINGS: dict[str, dict[str, Any]] = {
    "bandit": {
        "budget": 300_000,
        "every": 1_000,
        "common": {"epsilon_decay": 1e-5},
        # Optimistic initial values: with 0, oracle Q-learning settles on a
        # cycle that pays every 7 steps on reward 2 (see the agents docs).
        "qlearning": {"initial_value": 20.0},
        "rmax": {"replan_interval": 2_000},
    },
    "rw": {
        "budget": 6_000_000,
        "every": 100_000,
        "common": {},
        "qlearning": {"epsilon_decay": 1e-6, "epsilon_end": 0.05},
        # R-max explores by itself: little extra randomness, and K = 5.
        "rmax": {
            "epsilon_start": 0.3,
            "epsilon_end": 0.05,
            "epsilon_decay": 1e-7,
            "known_threshold": 5,
        },
    },
}

# The targets, one table each: (title, column of paid_fraction's rows, level).
TARGETS = (
    ("normalised value >= 0.95", "normalised", 0.95),
    ("normalised value >= 0.99", "normalised", 0.99),
    ("payments within 5 % of the optimum's", "paid", 0.95),
)


def config(
    env: str, tasks: list[str], agents: list[str], args: argparse.Namespace, extra: dict[str, Any]
) -> ExperimentConfig:
    s = SETTINGS[env]
    options: dict[str, Any] = {**s["common"], "qlearning": s["qlearning"], "rmax": s["rmax"]}
    if extra:
        options.update({"lstar": extra, "edsm": extra})
    return ExperimentConfig(
        name=f"nmr_agents-{env}",
        env=ENVS[env],
        agents=tuple(agents),
        tasks=tuple(Task(t, TASKS[t], load_spec(TASKS[t]).source) for t in tasks),
        steps=args.budget or s["budget"],
        eval_every=args.every or s["every"],
        runs=args.seeds,
        root_seed=args.root_seed,
        eval_episodes=0,  # exact values only
        options=options,
    )


def fmt(x: float, budget: int) -> str:
    if math.isinf(x):
        return f">{budget / 1e3:.0f}k"
    return f"{x / 1e3:.1f}k" if x < 10_000 and x % 1_000 else f"{x / 1e3:.0f}k"


class Lines:
    """One line per finished run on standard error."""

    def start(self, total: int, done: int) -> None:
        self.total, self.done = total, done
        print(f"{total} runs, {done} already done", file=sys.stderr)

    def finished(self, result: dict[str, Any]) -> None:
        self.done += 1
        plan, last = result["plan"], result["rows"][-1]
        print(f"[{self.done}/{self.total}] {plan['task']} {plan['agent']} run {plan['run']}: "
              f"{last['normalised']:.3f}, {result['seconds']:.0f} s", file=sys.stderr, flush=True)  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", choices=["bandit", "rw", "all"], default="all")
    parser.add_argument("--tasks", nargs="*")
    parser.add_argument("--agents", nargs="*", default=list(AGENTS))
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--root-seed", type=int, default=0)
    parser.add_argument("--budget", type=int, help="override the environment's budget")
    parser.add_argument("--every", type=int, help="override the checkpoint interval")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", default=str(Path(__file__).parent / ".runs"))
    parser.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="KEY=JSON",
        help="extra options for the learned-automaton agents, e.g. relearn='\"always\"'",
    )
    args = parser.parse_args()
    extra = {k: json.loads(v) for k, _, v in (item.partition("=") for item in args.set)}
    tasks = args.tasks or [t for t in TASKS if args.env == "all" or t.startswith(args.env)]
    print(
        f"nmrl {nmrl.__version__}, Python {platform.python_version()}, "
        f"{platform.machine()}, {args.workers} workers, {args.seeds} seeds"
        + (f", learned-automaton agents with {extra}" if extra else "")
    )
    start = time.perf_counter()
    tables = []
    for env in ENVS:
        mine = [t for t in tasks if t.startswith(env)]
        if not mine:
            continue
        sweep = config(env, mine, args.agents, args, extra)
        tag = "-".join([env, f"{sweep.steps}", f"root{args.root_seed}",
                        *([f"every{args.every}"] if args.every else []),
                        *(f"{k}={v}" for k, v in sorted(extra.items()))])  # fmt: skip
        out = Path(args.out) / tag
        run_sweep(sweep, out, workers=args.workers, progress=Lines())
        rows = [r for r in read_results(out) if r["task"] in mine and r["agent"] in args.agents
                and r["run"] < args.seeds]  # fmt: skip
        tables.append((sweep.steps, paid_fraction(rows)))
    for title, column, level in TARGETS:
        print(f"\n{title}")
        print(f"{'task':8} {'agent':17} {'median':>8} {'25-75%':>15} {'reached':>8} "
              f"{'x oracle':>8} {'final':>6}")  # fmt: skip
        for budget, rows in tables:
            for e in steps_table(rows, level, column):
                ratio = f"{e['ratio']:.2f}" if e["ratio"] is not None else "-"
                print(
                    f"{e['task']:8} {e['agent']:17} {fmt(e['median'], budget):>8} "
                    f"{fmt(e['low'], budget) + '-' + fmt(e['high'], budget):>15} "
                    f"{e['reached']:>5}/{e['runs']:<2} {ratio:>8} {e['final_iqm']:6.3f}"
                )
    print(f"total {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
