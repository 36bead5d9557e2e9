"""Compile LTLf formulas with ltlf2dfa (MONA); run with a Python that has ltlf2dfa.

Reads {"formula": ..., "props": [...], "repeat": k} on standard input and
prints {"seconds": ..., "states": ...} (MONA's states, its extra initial state
included): the best of k runs, stopping after the first run over a second.
"""

import json
import re
import sys
import time

from ltlf2dfa.parser.ltlf import LTLfParser

job = json.load(sys.stdin)
formula = job["formula"].replace("!X true", "last").replace("(X true)", "!last")
best = float("inf")
for _ in range(job.get("repeat", 1)):
    start = time.perf_counter()
    dot = LTLfParser()(formula).to_dfa()
    best = min(best, time.perf_counter() - start)
    if best > 1.0:
        break
states = {int(m) for m in re.findall(r"^\s*(\d+)\s*(?:\[|;|->)", dot, flags=re.M)}
print(json.dumps({"seconds": best, "states": len(states)}))
