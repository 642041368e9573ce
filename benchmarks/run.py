"""Run every benchmark and print one table, or one JSON object with ``--json``.

    python benchmarks/run.py            # full (make bench), under ten minutes
    python benchmarks/run.py --quick --json

Benchmarks are not tests: they measure on a shared, noisy machine and report
ratios measured in the same run (see docs/BENCHMARKS.md).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _run(script: str, quick: bool) -> dict:
    cmd = [sys.executable, str(HERE / script), "--json"] + (["--quick"] if quick else [])
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    text = out.stdout
    return json.loads(text[text.index("{"):])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    result = {"laws": _run("bench_laws.py", a.quick), "loop": _run("bench_loop.py", a.quick)}
    if a.json:
        print(json.dumps(result, indent=2))
        return 0
    for part, figures in result.items():
        print(f"== {part}")
        for key, val in figures.items():
            print(f"{key}: {val}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
