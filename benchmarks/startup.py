"""Start-up: the wall time of fresh processes that import nmrl or run its command.

Usage::

    python benchmarks/startup.py [--repeats 15]

Each row is one command run as a fresh process ``--repeats`` times (best and
median, in seconds, start-up of the interpreter included), after one run
that is not counted; the first rows are the interpreter alone and the
libraries every compile needs, for scale. The processes may write bytecode
(``PYTHONDONTWRITEBYTECODE`` is dropped from their environment), as an
installed package has: compiling nmrl's modules from source on every start
would add about 0.15 s.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

PY = sys.executable


def commands() -> list[tuple[str, list[str]]]:
    beside = Path(sys.executable).with_name("nmrl")  # the venv's, activated or not
    nmrl = str(beside) if beside.exists() else shutil.which("nmrl") or "nmrl"
    return [
        ("python -c pass", [PY, "-c", "pass"]),
        ("python -c 'import numpy'", [PY, "-c", "import numpy"]),
        ("python -c 'import numpy, lark'", [PY, "-c", "import numpy, lark"]),
        ("python -c 'import nmrl'", [PY, "-c", "import nmrl"]),
        ("python -c 'import gymnasium, nmrl'", [PY, "-c", "import gymnasium, nmrl"]),
        ("nmrl --help", [nmrl, "--help"]),
        ("nmrl compile bandit/reward1", [nmrl, "compile", "bandit/reward1"]),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error("--repeats takes at least 1")
    print(f"Python {platform.python_version()}, {platform.machine()}, {args.repeats} runs each\n")
    print("| command | best s | median s |")
    print("|---|---:|---:|")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    for name, argv in commands():
        times = []
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, env=env)
        for _ in range(args.repeats):
            start = time.perf_counter()
            subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, env=env)
            times.append(time.perf_counter() - start)
        print(f"| `{name}` | {min(times):.3f} | {statistics.median(times):.3f} |", flush=True)


if __name__ == "__main__":
    main()
