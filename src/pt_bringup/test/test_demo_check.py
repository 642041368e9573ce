"""The demo's verdict: a lockstep run that is not pt_core's simulation exits non-zero."""

from __future__ import annotations

import math

from pt_bringup.demo import reference_failure

OK = {"samples_recorded_vs_pt_core": "10001/10001", "max_rel_diff_u_vs_pt_core": 0.0}


def test_an_exact_run_passes_and_an_unchecked_one_is_not_judged() -> None:
    assert reference_failure(OK) is None
    assert reference_failure({**OK, "max_rel_diff_u_vs_pt_core": 1e-12}) is None
    assert reference_failure({"samples": 10001}) is None  # --realtime: no reference


def test_a_lost_sample_or_a_different_control_fails() -> None:
    lost = reference_failure({**OK, "samples_recorded_vs_pt_core": "10000/10001"})
    assert lost == "10000 of the 10001 samples of pt_core's simulation were recorded"
    off = reference_failure({**OK, "max_rel_diff_u_vs_pt_core": 2e-12})
    assert off is not None and "2e-12 > 1e-12" in off
    assert reference_failure({**OK, "max_rel_diff_u_vs_pt_core": math.nan}) is not None


def test_a_non_finite_value_fails_every_run() -> None:
    why = reference_failure({**OK, "finite": False})
    assert why == "a recorded value is NaN or Inf"
    assert reference_failure({"samples": 10001, "finite": False}, realtime_samples=10001)


def test_a_realtime_run_needs_its_share_of_matched_samples() -> None:
    assert reference_failure({"samples": 9001, "finite": True}, realtime_samples=10001) is None
    short = reference_failure({"samples": 8000, "finite": True}, realtime_samples=10001)
    assert short == "only 8000 of 10001 samples have a control of their own (79.99% < 90%)"
    assert reference_failure({"samples": 8000, "finite": True}, realtime_samples=10001,
                             min_matched=0.5) is None
