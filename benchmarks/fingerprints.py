"""Fingerprints of the agents: what each one learns from fixed seeds, as hashes.

Usage::

    python benchmarks/fingerprints.py > fingerprints.json
    python benchmarks/fingerprints.py --compare benchmarks/fingerprints.json

For every agent name, on the bandit's four tasks and Robot World's rewards 1
and 4, with two seeds, on the compiled path and (for a shorter budget) on the
Python path: the agent learns a fixed number of steps, then its greedy
policy's actions, its automata and the exact value of that policy are hashed.
A change of structure that keeps every algorithm as it was leaves every
fingerprint as it was; ``--compare`` names the ones that moved.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from typing import Any

import gymnasium as gym
import numpy as np

import nmrl  # noqa: F401  (registers the environments)
from nmrl.agents import make
from nmrl.solve import Evaluator

AGENTS = (
    "qlearning",
    "rmax",
    "qlearning+oracle",
    "rmax+oracle",
    "qlearning+lstar",
    "rmax+lstar",
    "qlearning+edsm",
    "rmax+edsm",
)
TASKS = {
    **{f"bandit{i}": ("nmrl/NonMarkovianBandit-v0", f"bandit/reward{i}") for i in range(1, 5)},
    "rw1": ("nmrl/RobotWorld-v0", "robot_world/reward1"),
    "rw4": ("nmrl/RobotWorld-v0", "robot_world/reward4"),
}
OPTIONS: dict[str, dict[str, Any]] = {
    "bandit": {"epsilon_decay": 1e-4, "replan_interval": 500},
    "rw": {"epsilon_decay": 1e-5, "replan_interval": 5_000},
}
STEPS = {"bandit": (20_000, 3_000), "rw": (200_000, 5_000)}


def fingerprint(task: str, agent_name: str, seed: int, compiled: bool) -> dict[str, Any]:
    env_id, spec = TASKS[task]
    env = gym.make(env_id, reward_spec=spec)
    kind = "bandit" if task.startswith("bandit") else "rw"
    options = dict(OPTIONS[kind])
    if not agent_name.startswith("rmax"):
        options.pop("replan_interval")
    agent = make(agent_name, env, seed=seed, compiled=compiled, **options)
    evaluator = Evaluator(env)
    agent.learn(STEPS[kind][0 if compiled else 1])
    policy = agent.greedy_policy()
    digest = hashlib.sha256(np.ascontiguousarray(policy.actions, dtype=np.int64).tobytes())
    for dfa in policy.automata:
        digest.update(json.dumps(dfa.to_json(), sort_keys=True).encode())
    return {
        "key": f"{task}/{agent_name}/seed{seed}/{'compiled' if compiled else 'python'}",
        "steps": int(agent.steps),
        "episodes": int(agent.episodes),
        "value": repr(float(evaluator.value(policy))),
        "policy": digest.hexdigest()[:16],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--compare", help="a JSON file this script wrote before")
    parser.add_argument("--tasks", nargs="*", default=list(TASKS))
    parser.add_argument("--agents", nargs="*", default=list(AGENTS))
    args = parser.parse_args()
    rows = []
    for task in args.tasks:
        for agent_name in args.agents:
            for seed in (0, 1):
                for compiled in (True, False):
                    rows.append(fingerprint(task, agent_name, seed, compiled))
                    print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    if args.compare is None:
        print(json.dumps(rows, indent=1))
        return
    with open(args.compare, encoding="utf-8") as handle:
        before = {row["key"]: row for row in json.load(handle)}
    moved = [row for row in rows if row["key"] in before and before[row["key"]] != row]
    for row in moved:
        print(f"moved: {row['key']}: {before[row['key']]} -> {row}")
    print(f"{len(rows) - len(moved)} of {len(rows)} fingerprints unchanged")
    sys.exit(1 if moved else 0)


if __name__ == "__main__":
    main()
