"""Compile LTLf formulas with ltlf2dfa (MONA); run with a Python that has ltlf2dfa.

Reads {"formula": ..., "props": [...]} on standard input and prints
{"seconds": ..., "states": ...} (MONA's states, its extra initial state included).
"""

import json
import re
import sys
import time

from ltlf2dfa.parser.ltlf import LTLfParser

job = json.load(sys.stdin)
formula = job["formula"].replace("!X true", "last").replace("(X true)", "!last")
start = time.perf_counter()
dot = LTLfParser()(formula).to_dfa()
seconds = time.perf_counter() - start
states = {int(m) for m in re.findall(r"^\s*(\d+)\s*(?:\[|;|->)", dot, flags=re.M)}
print(json.dumps({"seconds": seconds, "states": len(states)}))
