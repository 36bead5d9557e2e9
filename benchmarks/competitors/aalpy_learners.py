"""Run AALpy 2.0's learners on nmrl's benchmark cases; run with a Python that has `aalpy`.

Reads one job as JSON on standard input and prints one JSON result:

- ``{"kind": "active", "algorithm": "lstar" | "kv" | "lsharp", "dfa": {...}, "repeat": n}``: L*
  (Rivest-Schapire counterexample processing, AALpy's defaults otherwise), KV, or L# (AALpy's
  defaults: separating-sequence extension, ADS separation) against a teacher
  that answers equivalence queries with a shortest counterexample (first in
  alphabet order, as nmrl's teacher). Prints AALpy's query counts (one per
  reset: its cache answers prefixes) and the learning time without the
  equivalence oracle's.
- ``{"kind": "edsm", "train": [[word, label], ...], "test": [...]}``: AALpy's EDSM;
  prints the seconds, the learned states and the test accuracy.
"""

import json
import sys
import time
from collections import deque

from aalpy.automata import Dfa, DfaState
from aalpy.base import Oracle
from aalpy.learning_algs import run_EDSM, run_KV, run_Lsharp, run_Lstar
from aalpy.SULs import AutomatonSUL


def to_aalpy(dfa_json):
    symbols = dfa_json["alphabet"]
    states = [
        DfaState(f"q{i}", is_accepting=i in set(dfa_json["accepting"]))
        for i in range(dfa_json["states"])
    ]
    for i, row in enumerate(dfa_json["delta"]):
        for a, t in zip(symbols, row, strict=True):
            states[i].transitions[a] = states[t]
    return Dfa(states[dfa_json["initial"]], states), symbols


class ShortestCounterexample(Oracle):
    """Breadth-first search of the product for a shortest word the hypothesis gets wrong."""

    def __init__(self, alphabet, sul, target):
        super().__init__(alphabet, sul)
        self.target = target
        self.seconds = 0.0

    def find_cex(self, hypothesis):
        began = time.perf_counter()
        try:
            return self.shortest(hypothesis)
        finally:
            self.seconds += time.perf_counter() - began

    def shortest(self, hypothesis):
        start = (hypothesis.initial_state, self.target.initial_state)
        seen = {start}
        queue = deque([(start, ())])
        while queue:
            (h, t), word = queue.popleft()
            if h.is_accepting != t.is_accepting:
                return word
            for a in self.alphabet:
                nxt = (h.transitions[a], t.transitions[a])
                if nxt not in seen:
                    seen.add(nxt)
                    queue.append((nxt, (*word, a)))
        return None


def active(job):
    run = {"lstar": run_Lstar, "kv": run_KV, "lsharp": run_Lsharp}[job["algorithm"]]
    options = {"return_data": True, "print_level": 0}
    if job["algorithm"] != "lsharp":
        options["cex_processing"] = "rs"
    best = None
    for _ in range(job.get("repeat", 1)):
        target, symbols = to_aalpy(job["dfa"])
        sul = AutomatonSUL(target)
        oracle = ShortestCounterexample(symbols, sul, target)
        start = time.perf_counter()
        model, data = run(symbols, sul, oracle, "dfa", **options)
        seconds = time.perf_counter() - start - oracle.seconds
        if best is None or seconds < best["seconds"]:
            best = {
                "states": model.size,
                "membership_queries": data["queries_learning"],
                "steps": data["steps_learning"],
                "equivalence_queries": data["learning_rounds"],
                "seconds": seconds,
            }
    return best


def edsm(job):
    train = [(tuple(w), bool(label)) for w, label in job["train"]]
    start = time.perf_counter()
    model = run_EDSM(train, "dfa", input_completeness="sink_state", print_info=False)
    seconds = time.perf_counter() - start
    right = sum(
        model.execute_sequence(model.initial_state, w)[-1] == bool(label)
        if w
        else model.initial_state.is_accepting == bool(label)
        for w, label in job["test"]
    )
    return {"seconds": seconds, "states": model.size, "accuracy": right / len(job["test"])}


if __name__ == "__main__":
    job = json.load(sys.stdin)
    print(json.dumps(active(job) if job["kind"] == "active" else edsm(job)))
