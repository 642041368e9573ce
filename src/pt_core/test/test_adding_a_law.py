"""docs/architecture.md's "Adding a control law", checked on a throw-away law.

``demo_p_law.py`` is the one module (u = -c x1, ``demo_p.c`` > 0); these tests add the one
registry line (``LAWS["demo_p"] = LAW``, in a temporary registry) and nothing else, then
run what a law must work with: the parameter file reader, the controller's declared
parameters, ``pt-sim``, and the law tests of this directory (the fuzz, the registry's
rules, the reference rule), which must pick the law up by themselves.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from pt_core import cli, registry
from pt_core.config import ClosedLoopConfig, build_controller
from pt_core.control import Law, LawSpec
from pt_core.nodes import law_parameter, node_specs, resolve_params
from pt_core.paramfile import load_params_file

HERE = Path(__file__).resolve().parent
LAW_MODULE = HERE / "demo_p_law.py"


def _load_law_module():
    spec = importlib.util.spec_from_file_location("demo_p_law", LAW_MODULE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


DEMO = _load_law_module()


@pytest.fixture
def demo_registered(monkeypatch):
    """The registry with the throw-away law's one line added, for this test only."""
    monkeypatch.setitem(registry.LAWS, DEMO.LAW.name, DEMO.LAW)
    return DEMO.LAW


def _params_file(path: Path, controller: dict, duration: float = 2.0) -> Path:
    path.write_text(
        "/**:\n  ros__parameters:\n    order: 3\n    system.a: [0.0, 0.0, 0.0]\n"
        "    system.c: [1.0, 0.0, 0.0]\n    rate_hz: 100.0\n"
        f"/**/plant:\n  ros__parameters:\n    x0: [1.0, -0.5, 0.25]\n"
        f"    duration: {duration}\n"
        "/**/controller:\n  ros__parameters:\n"
        + "".join(f"    {k}: {v}\n" for k, v in controller.items()))
    return path


def test_the_parameter_file_and_the_controllers_parameters_know_the_law(demo_registered,
                                                                         tmp_path):
    assert "demo_p" in law_parameter().choices
    assert "demo_p (u = -c x1, the throw-away law of the recipe test)" in \
        law_parameter().description
    specs = node_specs("controller", "demo_p")
    assert DEMO.C in specs and law_parameter() in specs
    assert not {s.name for s in specs} & {"ntv.k", "smc.k"}     # only the selected law's
    assert resolve_params("controller", {"law": "demo_p"})["demo_p.c"] == 1.0
    f = _params_file(tmp_path / "ok.yaml", {"law": "demo_p", "demo_p.c": 2.5})
    assert load_params_file(str(f))["controller"]["demo_p.c"] == 2.5
    cfg = ClosedLoopConfig.from_file(str(f))
    assert cfg.controller["demo_p.c"] == 2.5 and cfg.tp is None       # has_tp: never
    with pytest.raises(ValueError, match=r"controller\.demo_p\.c: must be > 0"):
        ClosedLoopConfig.from_file(str(_params_file(tmp_path / "bad.yaml",
                                                    {"law": "demo_p", "demo_p.c": -1.0})))
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['ntv.k'\]"):
        ClosedLoopConfig.from_file(str(_params_file(tmp_path / "other.yaml",
                                                    {"law": "demo_p", "ntv.k": 6.0})))
    with pytest.raises(ValueError, match="reference: law 'demo_p' does not track"):
        build_controller(resolve_params("controller", {"law": "demo_p",
                                                       "reference.setpoint": 1.0}))


def test_pt_sim_runs_the_law_as_the_exact_sampled_loop(demo_registered, tmp_path, capsys):
    """``pt-sim`` on a parameter file with ``law: demo_p``: the states against the exact
    zero-order-hold discretisation of x' = A x + B u, u_k = -c x1(t_k) (scipy's expm).
    """
    c, rate, duration = 2.5, 100.0, 2.0
    f = _params_file(tmp_path / "demo.yaml", {"law": "demo_p", "demo_p.c": c}, duration)
    out = tmp_path / "run"
    assert cli.main(["--params-file", str(f), "--out", str(out), "--no-plots"]) == 0
    assert "law" in capsys.readouterr().out
    data = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    t, x, u = data[:, 0], data[:, 1:4], data[:, 4]
    h = 1.0 / rate
    A = np.diag([1.0, 1.0], 1)
    M = expm(np.block([[A, np.eye(3)[:, [2]]], [np.zeros((1, 4))]]) * h)
    Ad, Bd = M[:3, :3], M[:3, 3]
    ref = [np.array([1.0, -0.5, 0.25])]
    for _ in range(len(t) - 1):
        ref.append(Ad @ ref[-1] + Bd * (-c * ref[-1][0]))
    ref = np.array(ref)
    assert len(t) == round(duration * rate) + 1
    np.testing.assert_array_equal(u, -c * x[:, 0])
    err = np.max(np.abs(x - ref))
    print(f"max |x - x_exact_zoh| = {err:.3g}")
    assert err < 5e-14                      # measured 6.7e-15 (RK4 sub-steps of the plant)


def test_the_spec_is_checked_against_the_class(demo_registered):
    """A spec that promises what the class lacks fails when built, naming what is missing."""
    from dataclasses import replace
    p = resolve_params("controller", {"law": "demo_p"})
    with pytest.raises(TypeError, match="tracks=True but DemoP has no error_law"):
        replace(DEMO.LAW, tracks=True).make(p)
    with pytest.raises(TypeError, match="has_tp is true .* DemoP.schedule is not a "
                                        "PhaseSchedule"):
        replace(DEMO.LAW, has_tp=lambda p: True).make(p)
    assert isinstance(DEMO.LAW.make(p), Law) and isinstance(DEMO.LAW, LawSpec)


#: The law tests of this directory that must take the law up by themselves, with the
#: test names (``name[...demo_p...]``) each must run for it.
LAW_TESTS = {
    "test_fuzz.py": ["test_every_law_finite_for_any_state_and_time",
                     "test_law_builders_raise_only_value_error",
                     "test_build_controller_from_any_parameters_raises_only_value_error",
                     "test_compute_with_a_bad_state_raises_only_value_error",
                     "test_a_huge_state_just_before_tp_gives_the_same_output_in_batch"],
    "test_registry.py": ["test_each_law_builds_from_its_defaults",
                         "test_each_law_is_what_its_spec_says",
                         "test_the_law_class_refuses_what_its_spec_refuses"],
    "test_reference.py": ["test_a_reference_is_taken_only_by_a_law_that_tracks"],
}


def test_the_law_tests_pick_the_law_up_by_themselves(tmp_path):
    """pytest on the law tests in a process whose registry has the one line added (a
    plugin that runs it before collection): every test above runs for demo_p and passes,
    and so does the registry's check of every law (names, parameter prefixes).
    """
    plugin = tmp_path / "demo_p_registered.py"
    plugin.write_text(
        "import importlib.util\n"
        "from pt_core import registry\n"
        f"spec = importlib.util.spec_from_file_location('demo_p_law', {str(LAW_MODULE)!r})\n"
        "mod = importlib.util.module_from_spec(spec)\n"
        "spec.loader.exec_module(mod)\n"
        "registry.LAWS[mod.LAW.name] = mod.LAW   # the one registry line\n")
    junit = tmp_path / "junit.xml"
    repo = HERE.parents[2]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(tmp_path)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]),
        PT_CORE_FUZZ_EXAMPLES="50")
    cmd = [sys.executable, "-m", "pytest", "-p", "demo_p_registered", "-p", "no:cacheprovider",
           "-c", str(repo / "pytest.ini"), "--rootdir", str(repo), "-q",
           f"--junitxml={junit}", "-k", "demo_p or lists_every_law",
           *[str(HERE / name) for name in LAW_TESTS]]
    res = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-2000:]
    cases = ET.parse(junit).getroot().iter("testcase")
    ran = [(c.get("classname"), c.get("name")) for c in cases
           if not any(ch.tag in ("skipped", "failure", "error") for ch in c)]
    for module, tests in LAW_TESTS.items():
        for test in tests:
            assert any(cls.endswith(module[:-3]) and name.startswith(test + "[")
                       and "demo_p" in name for cls, name in ran), (module, test, ran)
    assert any(name == "test_registry_lists_every_law_once_with_its_own_parameters"
               for _, name in ran)
