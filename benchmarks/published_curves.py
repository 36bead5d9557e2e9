"""nmrl's training curves on a reward-machine benchmark over the published ones.

Usage::

    nmrl run specs/experiments/office.toml --quick --out results/office-quick
    python benchmarks/published_curves.py results/office-quick --figure docs/img/office_t3.png
    nmrl run specs/experiments/craft.toml --quick --out results/craft-quick
    python benchmarks/published_curves.py results/craft-quick --figure docs/img/craft_t10.png
    nmrl run specs/experiments/office_tasks.toml --quick --out results/office-tasks-quick
    python benchmarks/published_curves.py results/office-tasks-quick

Reads a results folder whose config has a ``training_window`` (the
``training`` column: the benchmarks' measure; the runs of tasks that share a
spec, such as Craft's task 10 on its ten maps, pooled), and the published
curves (single-task, or multi-task for a config whose tasks are lists of specs) of
``../shared/benchmarks/reward-machines/results/`` (or ``--published``). For
each agent it prints the first checkpoint from which the median stays at or
above 0.95, and for those with a published counterpart (Q-learning on the
product: ``ql``; with counterfactual experience: ``crm``; with shaping:
``ql-rs``, ``crm-rs``) the published one
and at how many checkpoints nmrl's median lies within the published 25-75 %
band; with ``--figure`` it draws those, and R-max with counterfactual
experience.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from nmrl.experiments.results import read_results

#: nmrl's agent name -> the published method it reproduces.
METHODS = {
    "qlearning+oracle": "ql",
    "qlearning+oracle+rs": "ql-rs",
    "qlearning+oracle+crm": "crm",
    "qlearning+oracle+crm+rs": "crm-rs",
}
#: nmrl's agents without a published counterpart, drawn too.
EXTRA = {"rmax+oracle+crm": "R-max + CRM"}
DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "benchmarks" / "reward-machines"


def published(folder: Path, name: str) -> dict[int, tuple[float, float, float]]:
    """Checkpoint (steps) -> (25 %, median, 75 %) of a published curve."""
    out = {}
    for line in (folder / "results" / f"{name}.txt").read_text().splitlines():
        thousands, *quartiles = (float(v) for v in line.split())
        out[round(thousands * 1000)] = (quartiles[0], quartiles[1], quartiles[2])
    return out


def held_from(steps: list[int], median: np.ndarray, level: float = 0.95) -> int | None:
    """The first checkpoint from which ``median`` stays at or above ``level``."""
    held = np.flatnonzero(np.minimum.accumulate(median[::-1] >= level)[::-1])
    return steps[int(held[0])] if held.size else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("results")
    parser.add_argument("--published", type=Path, default=DEFAULT)
    parser.add_argument("--figure", type=Path)
    args = parser.parse_args()
    folder = Path(args.results)
    config = json.loads((folder / "config.json").read_text())
    domain = config["env"].split("/")[1].removesuffix("World-v0").lower()
    rows = read_results(folder)
    # Tasks with one spec (Craft's task 10 on each map) are one published curve;
    # a multi-task world's (a list of specs, one per task) the multi-task one.
    spec_of = {
        name: task["spec"] if isinstance(task["spec"], str) else f"{len(task['spec'])} tasks"
        for name, task in config["tasks"].items()
    }
    multi = {name for name, task in config["tasks"].items() if not isinstance(task["spec"], str)}
    curves: dict[tuple[str, str], dict[int, list[float]]] = {}
    for row in rows:
        key = (spec_of[row["task"]], row["agent"])
        curves.setdefault(key, {}).setdefault(row["step"], []).append(row["training"])
    single = not multi
    drawn = []
    print("| task | agent | runs | nmrl: median >= 0.95 from | published | within the band |")
    print("|---|---|---:|---|---|---|")
    for (task, agent), by_step in curves.items():
        steps = sorted(by_step)
        values = np.array([by_step[s] for s in steps])
        median = np.median(values, axis=1)
        mine = held_from(steps, median)
        method = METHODS.get(agent)
        theirs_text, inside_text = "", ""
        if agent in EXTRA:
            drawn.append((task, agent, steps, values, None))
        if method is not None:
            name = f"{domain}-single-{method}" if single else f"{domain}-{method}"
            theirs = published(args.published, name)
            ks = sorted(theirs)
            held = held_from(ks, np.array([theirs[k][1] for k in ks]))
            theirs_text = f"{held:,}" if held is not None else "never"
            common = [i for i, s in enumerate(steps) if s in theirs]
            inside = sum(theirs[steps[i]][0] <= median[i] <= theirs[steps[i]][2] for i in common)
            inside_text = f"{inside} of {len(common)}"
            drawn.append((task, agent, steps, values, theirs))
        print(
            f"| {task} | {agent} | {values.shape[1]} | "
            f"{f'{mine:,}' if mine is not None else 'never'} | {theirs_text} | {inside_text} |"
        )
    if args.figure and drawn:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.4, 3.6))
        for (_task, agent, steps, values, theirs), colour in zip(
            drawn,
            ("tab:blue", "tab:orange", "tab:red", "tab:purple", "tab:green", "tab:brown"),
            strict=False,
        ):
            low, centre, high = np.percentile(values, [25, 50, 75], axis=1)
            label = METHODS.get(agent) or EXTRA[agent]
            ax.plot(steps, centre, color=colour, label=f"nmrl {label}")
            ax.fill_between(steps, low, high, color=colour, alpha=0.2, lw=0)
            if theirs is not None:
                ks = sorted(theirs)
                ax.plot(ks, [theirs[k][1] for k in ks], "--", color=colour,
                        label=f"published {label}")  # fmt: skip
        ax.axhline(0.95, color="grey", lw=0.6, ls=":")
        ax.set_xlabel("steps")
        ax.set_ylabel("reward per step / optimum's")
        ax.set_title(f"{config.get('name', '')}: median and 25-75 % over runs", fontsize=10)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        args.figure.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.figure, dpi=100)
        print(f"\nfigure: {args.figure}")


if __name__ == "__main__":
    main()
