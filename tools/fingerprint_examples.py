"""Fingerprints of pt_core's sampled-data run of every shipped example, bit for bit.

    tools/with_env.sh .venv python tools/fingerprint_examples.py \\
        > tests/data/example_fingerprints.json

writes, per parameter file in src/pt_bringup/config, the SHA-256 of the exact bytes of each
array of :func:`pt_core.simulate.simulate_sampled` (t, x, u, y, xhat, phase, mu) and the
commit it was computed at.  ``tests/test_fingerprints.py`` recomputes them: a refactoring that
must not change behaviour (issue 14) keeps every fingerprint; an intended change of behaviour
regenerates the file in the same commit and says so.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "src" / "pt_bringup" / "config"
FIELDS = ("t", "x", "u", "y", "xhat", "phase", "mu")


def fingerprint(path: Path) -> dict[str, str]:
    """``{field: sha256 of its float64 / int64 bytes}`` of the example's sampled run."""
    from pt_core.config import ClosedLoopConfig
    from pt_core.simulate import simulate_sampled

    tr = simulate_sampled(ClosedLoopConfig.from_file(str(path)))
    out = {}
    for name in FIELDS:
        arr = getattr(tr, name)
        if arr is None:
            continue
        arr = np.ascontiguousarray(arr, dtype=np.int64 if name == "phase" else np.float64)
        out[name] = hashlib.sha256(arr.tobytes()).hexdigest()
    return out


def main() -> int:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    doc = {"commit": commit, "examples": {p.stem: fingerprint(p)
                                          for p in sorted(CONFIG.glob("example*.yaml"))}}
    json.dump(doc, sys.stdout, indent=1, sort_keys=True)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
