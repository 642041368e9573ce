"""pt-sim (pt_core.cli.main): output files, metrics, exit codes."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from pt_core.cli import main

METRIC_KEYS = {"norm_x_at_tp", "max_abs_u", "int_u2", "settle_time_1e-3", "final_norm_x"}


def _png(path):
    data = path.read_bytes()
    return data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000


def test_writes_trajectory_metrics_and_figures(tmp_path, example_path, capsys):
    out = tmp_path / "ex1"
    rc = main(["--params-file", example_path("example1_ntv"), "--out", str(out),
               "--duration", "7.0"])
    assert rc == 0
    lines = (out / "trajectory.csv").read_text().splitlines()
    assert lines[0] == "t,x1,x2,x3,u"
    data = np.loadtxt(lines[1:], delimiter=",")      # the rows below the header
    assert data.shape == (7001, 5)
    np.testing.assert_allclose(data[:, 0], np.arange(7001) / 1000.0, rtol=0,
                               atol=1e-15)                # measured: identical
    np.testing.assert_array_equal(data[0, 1:4], [-1.0, 0.0, 1.0])
    m = json.loads((out / "metrics.json").read_text())
    assert METRIC_KEYS <= set(m)
    # the metrics are those of the written trajectory (recomputed independently)
    t, x, u = data[:, 0], data[:, 1:4], data[:, 4]
    pre = t < 6.0
    nx = np.linalg.norm(x, axis=1)
    # the metrics of the written trajectory: measured identical, int_u2 to 1.9e-16 (summation)
    assert m["norm_x_at_tp"] == pytest.approx(nx[pre][-1], rel=1e-15, abs=1e-300)
    assert m["norm_x_at_tp"] < 2e-13                       # measured 2.3e-14
    assert m["max_abs_u"] == pytest.approx(np.max(np.abs(u[pre])), rel=1e-15)
    assert m["int_u2"] == pytest.approx(np.sum(u[pre] ** 2) * 1e-3, rel=2e-15)
    above = np.nonzero(nx >= 1e-3)[0]
    assert m["settle_time_1e-3"] == t[above[-1] + 1]
    assert m["final_norm_x"] == pytest.approx(nx[-1], rel=1e-15, abs=1e-300)
    assert m["law"] == "ntv" and m["mode"] == "sampled" and m["rate_hz"] == 1000.0
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert {"states.png", "control.png", "norm.png"} <= set(pngs)
    assert all(_png(out / p) for p in pngs)
    printed = capsys.readouterr().out
    assert "norm_x_at_tp" in printed and "max_abs_u" in printed


def test_asymptotic_law_metrics_and_no_plots(tmp_path, example_path):
    out = tmp_path / "guas"
    rc = main(["--params-file", example_path("example1_guas"), "--out", str(out),
               "--duration", "2.0", "--no-plots"])
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["tp"] is None and m["settle_time_1e-3"] is None
    assert not list(out.glob("*.png"))


def test_continuous_mode(tmp_path, example_path, capsys):
    out = tmp_path / "cont"
    rc = main(["--params-file", example_path("example1_ntv"), "--out", str(out),
               "--mode", "continuous", "--duration", "1.0", "--no-plots"])
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["mode"] == "continuous" and m["finite"]
    # the sign law of Example 3 defeats the implicit solver near the sliding surface:
    # a clean failure (exit 1, reason on stderr), not a traceback
    capsys.readouterr()
    rc = main(["--params-file", example_path("example3_smc_tp2"), "--out", str(tmp_path / "c3"),
               "--mode", "continuous", "--duration", "2.5", "--no-plots"])
    assert rc == 1
    assert "pt-sim: run failed: continuous reference failed" in capsys.readouterr().err


def test_output_feedback_writes_estimates(tmp_path, example_path):
    out = tmp_path / "ex2"
    rc = main(["--params-file", example_path("example2_output_feedback"), "--out", str(out),
               "--duration", "1.0", "--no-plots"])
    assert rc == 0
    header = (out / "trajectory.csv").read_text().splitlines()[0]
    assert header == "t,x1,x2,u,xhat1,xhat2"


@pytest.mark.parametrize("content,reason", [
    ("controller:\n  ros__parameters:\n    ntv.k: 6\n", r"controller\.ntv\.k: expected double"),
    ("controller:\n  ros__parameters:\n    law: pid\n", r"controller\.law: must be one of"),
    ("controller:\n  ros__parameters:\n    ntv.k: 2.0\n", r"ntv\.k: must be > order n = 3"),
    ("plant: [\n", "invalid YAML"),
])
def test_bad_file_exit_code_2(tmp_path, capsys, content, reason):
    import re
    p = tmp_path / "bad.yaml"
    p.write_text(textwrap.dedent(content))
    rc = main(["--params-file", str(p), "--out", str(tmp_path / "o")])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith("pt-sim: error:") and re.search(reason, err), err
    assert not (tmp_path / "o" / "metrics.json").exists()


def test_missing_file_exit_code_2(tmp_path, capsys):
    rc = main(["--params-file", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "o")])
    assert rc == 2
    assert "nope.yaml" in capsys.readouterr().err


def test_usage_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--out", "x"])
    assert exc.value.code == 2
