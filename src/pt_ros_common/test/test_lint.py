"""The ament_python template's lint test: this package against the project's ruff.toml."""

from pathlib import Path

from pt_core.testing import check_lint


def test_ruff_finds_nothing():
    check_lint(Path(__file__).resolve().parents[1])
