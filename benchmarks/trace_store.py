"""Trace-store memory: bytes per stored step and peak resident memory against steps.

Usage::

    python benchmarks/trace_store.py                      # 1M, 5M and 25M steps
    python benchmarks/trace_store.py --steps 1000000 --sample
    python benchmarks/trace_store.py --steps 1000000 --sample --tree

Each size runs in a fresh process, which fills a :class:`nmrl.learn.TraceStore`
with episodes of Robot World's shape (60 steps over its 8 labels, two reward
types, each paid at a step with probability 1/200) whose labels are drawn
uniformly: nearly every step is a new prefix, so this is the store's worst
case (an agent's own traces share more prefixes: R-max + L* on reward 4
stores about 0.8 new prefixes a step). It prints the prefixes stored, the
store's arrays in bytes per stored step, the process's peak resident memory
(``ru_maxrss``) after filling, and with ``--sample`` after building the full
sample of one reward type and learning from it with EDSM (with ``--tree``,
EDSM on the store's own tree, no sample built: what the EDSM agents and the
L* agents' passive model do). The numbers are what the process used; Python, numpy and
numba's loaded kernels take about 100 MB of it before the first trace.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import time

import numpy as np

LENGTH, LABELS = 60, 8


def paid_after(word: np.ndarray) -> list[str | None]:
    """What is paid at each step: ``r`` after two 7s in a row, ``q`` after 2 1 0."""
    r = np.zeros(word.size, dtype=bool)
    q = np.zeros(word.size, dtype=bool)
    r[1:] = (word[1:] == 7) & (word[:-1] == 7)
    q[2:] = (word[2:] == 0) & (word[1:-1] == 1) & (word[:-2] == 2)
    return ["r" if a else "q" if b else None for a, b in zip(r.tolist(), q.tolist(), strict=True)]


def peak_mb() -> float:
    """The process's peak resident memory so far, in MB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def array_bytes(store: object) -> int:
    """The bytes of every numpy array a store holds, in its attributes, their
    dicts and sequences (measured so, stores of other versions compare)."""
    total = 0
    for value in vars(store).values():
        parts = list(value.values()) if isinstance(value, dict) else value
        if isinstance(parts, np.ndarray):
            parts = [parts]
        elif not isinstance(parts, (list, tuple)) and type(parts).__name__ != "deque":
            continue
        total += sum(p.nbytes for p in parts if isinstance(p, np.ndarray))
    return total


def one(steps: int, sample: bool, seed: int, tree: bool = False) -> dict[str, float]:
    """Fill a store with ``steps`` steps; its figures."""
    from nmrl.automata import Alphabet
    from nmrl.learn import TraceStore, edsm

    alphabet = Alphabet.events([f"l{i}" for i in range(LABELS)])
    store = TraceStore(alphabet, ["r", "q"])
    rng = np.random.default_rng(seed)
    start_mb = peak_mb()
    started = time.perf_counter()
    for _ in range(steps // LENGTH):
        word = rng.integers(0, LABELS, LENGTH)
        store.add_indices(word.tolist(), paid_after(word))
    out = {
        "steps": steps,
        "prefixes": store.n_nodes,
        "fill_s": time.perf_counter() - started,
        "bytes_per_step": array_bytes(store) / steps,
        "start_mb": start_mb,
        "peak_mb": peak_mb(),
    }
    if sample:
        started = time.perf_counter()
        source = store.prefix_tree("r") if tree else store.sample("r")
        learned = edsm(source, max_hypothesis_states=20, retries=0, unseen="sink")
        out["sample_edsm_s"] = time.perf_counter() - started
        out["sample_edsm_states"] = learned.n_states
        out["sample_peak_mb"] = peak_mb()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=float, nargs="*", default=[1e6, 5e6, 25e6])
    parser.add_argument("--sample", action="store_true", help="also sample and learn with EDSM")
    parser.add_argument("--tree", action="store_true", help="EDSM on the store's tree, no sample")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--one", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        sys.stdout.write(
            json.dumps(one(int(args.steps[0]), args.sample, args.seed, args.tree)) + "\n"
        )
        return
    sys.stdout.write(
        f"# {platform.processor() or platform.machine()}, Python {platform.python_version()}\n"
    )
    sys.stdout.write("| steps | prefixes | store bytes / step | peak RSS (MB) | fill (s) |")
    sys.stdout.write(
        (
            " peak RSS with EDSM on the tree (MB) | EDSM (s) |\n"
            if args.tree
            else " peak RSS with sample + EDSM (MB) | sample + EDSM (s) |\n"
        )
        if args.sample
        else "\n"
    )
    sys.stdout.write("|---|---|---|---|---|" + ("---|---|\n" if args.sample else "\n"))
    for steps in args.steps:
        command = [
            sys.executable,
            __file__,
            "--one",
            "--steps",
            str(steps),
            "--seed",
            str(args.seed),
        ]
        if args.sample:
            command.append("--sample")
        if args.tree:
            command.append("--tree")
        r = json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout)
        row = (
            f"| {r['steps'] / 1e6:g}M | {r['prefixes']:,} | {r['bytes_per_step']:.1f} "
            f"| {r['peak_mb']:.0f} | {r['fill_s']:.1f} |"
        )
        if args.sample:
            row += f" {r['sample_peak_mb']:.0f} | {r['sample_edsm_s']:.1f} |"
        sys.stdout.write(row + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
