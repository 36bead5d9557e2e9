"""Compile LTLf formulas with Spot; run with a Python that has the `spottl` wheel.

Reads {"formula": ..., "props": [...]} on standard input and prints
{"seconds": ..., "states": ...} (states without the rejecting sink).
"""

import json
import sys
import time

import spot

job = json.load(sys.stdin)
start = time.perf_counter()
# Spot's LTLf X is the weak next; X[!] is the strong next of nmrl and ltlf2dfa.
ltl = spot.from_ltlf(spot.formula(job["formula"].replace("X ", "X[!] ")))
aut = spot.translate(ltl, "deterministic", "sbacc")
aut = spot.to_finite(aut)
seconds = time.perf_counter() - start
print(json.dumps({"seconds": seconds, "states": aut.num_states()}))
