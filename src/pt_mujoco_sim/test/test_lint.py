"""The ament_python template's lint test: this package against the project's ruff.toml."""

import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1]


def test_ruff_finds_nothing():
    res = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", str(PACKAGE)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
