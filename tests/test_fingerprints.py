"""Every shipped example still gives the same sampled-data run, bit for bit, as at the commit
that wrote ``tests/data/example_fingerprints.json`` (tools/fingerprint_examples.py).
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PINNED = json.loads((ROOT / "tests/data/example_fingerprints.json").read_text())


def _tool():
    spec = importlib.util.spec_from_file_location("fp", ROOT / "tools/fingerprint_examples.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("name", sorted(PINNED["examples"]))
def test_example_run_is_bit_identical_to_the_pinned_commit(name):
    got = _tool().fingerprint(ROOT / "src/pt_bringup/config" / f"{name}.yaml")
    assert got == PINNED["examples"][name], (
        f"{name}: simulate_sampled changed since commit {PINNED['commit']}")


def test_every_shipped_example_is_pinned():
    shipped = {p.stem for p in (ROOT / "src/pt_bringup/config").glob("example*.yaml")}
    assert shipped <= set(PINNED["examples"])
