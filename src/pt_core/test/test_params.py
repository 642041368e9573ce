"""Parameters: the ROS parameter files, types and ranges, cross-node rules, and every
invalid setting raising ValueError naming the parameter and the rule.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from pt_core.config import ClosedLoopConfig, build_controller
from pt_core.nodes import node_specs, resolve_params
from pt_core.paramfile import flatten, load_params_file, parse_params

SHIPPED_STATE = ["example1_ntv", "example1_guas", "example1_song2017", "example3_smc_tp2",
                 "example3_smc_tp3", "example3_smc_tp4"]
SHIPPED_OUTPUT = ["example2_output_feedback", "example2_output_feedback_noise"]


def _write(tmp_path, text, name="p.yaml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return str(p)


# --------------------------------------------------------------------------- shipped files

@pytest.mark.parametrize("name", SHIPPED_STATE)
def test_shipped_state_feedback_files_load(name, example_path):
    import yaml
    path = example_path(name)
    cfg = ClosedLoopConfig.from_file(path)
    raw = yaml.safe_load(open(path, encoding="utf-8"))
    # every value in the file arrives unchanged in the resolved node parameters
    common = raw.get("/**", {}).get("ros__parameters", {})
    for node in ("plant", "controller"):
        own = raw.get(f"/**/{node}", {}).get("ros__parameters", {})
        assert own, f"{path}: no /**/{node} section (shipped files apply in any namespace)"
        for key, val in {**common, **flatten(own)}.items():
            assert getattr(cfg, node)[key] == val, (node, key)
    assert not cfg.uses_observer
    build_controller(cfg.controller)


@pytest.mark.parametrize("name", SHIPPED_OUTPUT)
def test_shipped_output_feedback_files_load(name, example_path):
    cfg = ClosedLoopConfig.from_file(example_path(name))
    assert cfg.uses_observer and cfg.observer["T"] <= cfg.controller["tp"]


# the files named above and any other shipped one: the parameter set is never empty
ALL_SHIPPED = sorted(set(SHIPPED_STATE + SHIPPED_OUTPUT) | {
    p.stem for p in (Path(__file__).resolve().parents[2] / "pt_bringup" / "config").glob("*.yaml")})


@pytest.mark.parametrize("name", ALL_SHIPPED)
def test_every_shipped_file_loads(name, example_path):
    """Any parameter file shipped in pt_bringup/config is valid (new ones included)."""
    ClosedLoopConfig.from_file(example_path(name))


# --------------------------------------------------------------------------- file format

def test_common_section_namespaces_and_nesting(tmp_path):
    path = _write(tmp_path, """
        /**:
          ros__parameters:
            order: 2
            system.a: [0.0, 0.0]
            system.c: [1.0, 0.0]
        /robot/plant:
          ros__parameters:
            x0: [1.0, -1.0]
        controller:
          ros__parameters:
            law: smc
            tp: 3.0
            smc:
              k: 3.0
              dbar: [0.03, 0.03, 0.0]
              l: [2.0]
        """)
    secs = load_params_file(path)
    assert set(secs) == {"plant", "observer", "controller", "ros2_control_bridge", "mujoco_sim"}
    assert secs["observer"] == {"order": 2, "system.a": [0.0, 0.0], "system.c": [1.0, 0.0]}
    assert secs["controller"]["smc.k"] == 3.0 and secs["plant"]["x0"] == [1.0, -1.0]
    cfg = ClosedLoopConfig.from_sections(secs)
    assert cfg.controller["smc.l"] == [2.0] and cfg.controller["tp"] == 3.0
    # defaults depend on the order
    assert cfg.controller["smc.h_a"] == 1.0 and cfg.observer["r"] == [2.0, 1.0]


def test_node_section_overrides_common():
    secs = parse_params({"/**": {"ros__parameters": {"rate_hz": 500.0}},
                         "plant": {"ros__parameters": {"rate_hz": 250.0}}})
    assert secs["plant"]["rate_hz"] == 250.0 and secs["controller"]["rate_hz"] == 500.0
    with pytest.raises(ValueError, match="rate_hz: must be the same"):
        ClosedLoopConfig.from_sections(secs)


def test_order_dependent_defaults():
    p = resolve_params("controller", {"order": 4, "law": "smc"})
    assert p["system.a"] == [0.0] * 4 and p["smc.dbar"] == [0.0] * 5
    assert p["smc.l"] == [1.0, 3.0, 3.0]
    assert resolve_params("controller", {"order": 4, "law": "song2017"})["song2017.gains"] == \
        [0.6] * 3
    assert resolve_params("observer", {"order": 3})["r"] == [3.0, 3.0, 1.0]
    assert resolve_params("plant", {})["system.c"] == [1.0, 0.0, 0.0]


def test_the_controller_has_only_the_selected_laws_parameters():
    from pt_core.registry import LAWS
    for name, law in LAWS.items():
        names = {s.name for s in node_specs("controller", name)}
        assert {"law", "tp", "guard.freeze_before", "u_max"} <= names
        own = {s.name for s in law.params}
        assert own <= names
        for other in set(LAWS) - {name}:
            assert not ({s.name for s in LAWS[other].params} & names)
    # a parameter of another law is an error that names the law it belongs to
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['smc.k'\]; smc.k \(a "
                                         r"parameter of law 'smc'\)"):
        resolve_params("controller", {"law": "ntv", "smc.k": 4.0})


@pytest.mark.parametrize("doc,match", [
    ("- 1\n- 2\n", "top level must be a map"),
    ("plant:\n  x0: [1.0]\n", "has no 'ros__parameters'"),
    ("plant:\n  ros__parameters: 3\n", "ros__parameters must be a map"),
    ("plant: [\n", "invalid YAML"),
])
def test_malformed_files(tmp_path, doc, match):
    with pytest.raises(ValueError, match=match):
        load_params_file(_write(tmp_path, doc))


# --------------------------------------------------------------------------- invalid values

BAD = [
    # wrong YAML types (rclpy rejects an int for a double parameter too)
    ({"plant": {"duration": 10}}, r"plant\.duration: expected double, got 10"),
    ({"controller": {"ntv.k": 6}}, r"controller\.ntv\.k: expected double"),
    ({"plant": {"x0": [1, 0, 0]}}, r"plant\.x0: expected double_array"),
    ({"controller": {"ntv.r": 1.0}}, r"controller\.ntv\.r: expected int"),
    ({"controller": {"ntv.r": True}}, r"controller\.ntv\.r: expected int"),
    ({"controller": {"law": 3}}, r"controller\.law: expected string"),
    ({"controller": {"ntv.allow_low_gain": 1}}, r"controller\.ntv\.allow_low_gain: expected bool"),
    ({"/**": {"order": 3.0}}, r"order: expected int"),
    # unknown names
    ({"controller": {"ntv.kk": 1.0}}, r"controller: unknown parameter\(s\) \['ntv.kk'\]"),
    ({"plant": {"tp": 6.0}}, r"plant: unknown parameter\(s\) \['tp'\]"),
    # unknown choices
    ({"controller": {"law": "pid"}}, r"controller\.law: must be one of"),
    ({"controller": {"feedback": "output"}}, r"controller\.feedback: must be one of"),
    ({"controller": {"law": "song2017", "song2017.reading": "v4"}},
     r"song2017\.reading: must be one of"),
    ({"plant": {"noise.type": "pink"}}, r"plant\.noise\.type: must be one of"),
    ({"plant": {"disturbance.type": "gust"}}, r"plant\.disturbance\.type: must be one of"),
    # ranges: negative rates, guards, durations
    ({"/**": {"rate_hz": -1000.0}}, r"rate_hz: must lie in \[1, 100000\]"),
    ({"/**": {"rate_hz": 0.0}}, r"rate_hz: must lie in"),
    ({"controller": {"guard.switch_before": -0.1}}, r"controller\.guard\.switch_before: must lie"),
    ({"controller": {"guard.freeze_before": -1e-3}}, r"controller\.guard\.freeze_before: must lie"),
    ({"plant": {"duration": -1.0}}, r"plant\.duration: must lie"),
    ({"plant": {"noise.std": -0.1}}, r"plant\.noise\.std: must lie"),
    ({"plant": {"substeps": 0}}, r"plant\.substeps: must lie"),
    ({"controller": {"u_max": -1.0}}, r"controller\.u_max: must lie"),
    # wrong lengths
    ({"/**": {"system.a": [0.0, 0.0]}}, r"system\.a: must have length 3"),
    ({"plant": {"x0": [1.0, 0.0]}}, r"x0: must have length 3"),
    ({"controller": {"law": "smc", "smc.k": 4.0, "smc.dbar": [0.1, 0.0]}},
     r"smc\.dbar: must have length 4"),
    ({"controller": {"law": "smc", "smc.k": 4.0, "smc.l": [1.0]}}, r"smc\.l: must have length 2"),
    ({"controller": {"law": "linear", "linear.gains": [1.0, 2.0]}},
     r"linear\.gains: must have length 3"),
    ({"controller": {"law": "song2017", "song2017.gains": [0.6]}},
     r"song2017\.gains: must have length 2"),
    # theorem conditions
    ({"controller": {"ntv.k": 3.0}}, r"ntv\.k: must be > order n = 3 when r = 1"),
    ({"controller": {"ntv.k": 0.0, "ntv.r": 0}}, r"ntv\.k: must be > 0"),
    ({"controller": {"ntv.h_a": 1.0, "ntv.h_b": 2.0}}, r"ntv\.h_b: must be <= ntv\.h_a"),
    ({"controller": {"ntv.h_b": 0.0}}, r"ntv\.h_b: must lie in \[1e-09, 1e\+06\]"),
    ({"controller": {"law": "smc", "smc.k": 3.0}}, r"smc\.k: must be > order n = 3"),
    ({"controller": {"law": "smc", "smc.k": 4.0, "smc.h_a": 0.5}}, r"smc\.h_b"),
    ({"controller": {"law": "smc", "smc.k": 4.0, "smc.l": [1.0, -1.0]}}, r"smc\.l: .*Hurwitz"),
    ({"controller": {"law": "smc", "smc.k": 4.0, "smc.dbar": [0.1, -0.1, 0.0, 0.0]}},
     r"smc\.dbar: .*>= 0"),
    ({"controller": {"guard.switch_before": 6.0}}, r"guard\.switch_before: must be < tp = 6\.0"),
    ({"controller": {"guard.freeze_before": 6.5}}, r"guard\.freeze_before: must be < tp"),
    ({"controller": {"tp": 0.0}}, r"tp: must be > 0"),
    ({"plant": {"system.c": [0.0, 0.0, 0.0]}, "observer": {"system.c": [0.0, 0.0, 0.0]},
      "controller": {"system.c": [0.0, 0.0, 0.0]}}, r"system\.c: the output vector"),
    # mismatched common parameters between nodes
    ({"plant": {"order": 2, "x0": [0.0, 0.0]}}, r"order: must be the same for plant, observer"),
    ({"controller": {"system.a": [0.0, 0.0, 1.0]}}, r"system\.a: must be the same"),
    ({"observer": {"system.c": [0.0, 1.0, 0.0]}}, r"system\.c: must be the same"),
    ({"controller": {"rate_hz": 500.0}}, r"rate_hz: must be the same"),
]


@pytest.mark.parametrize("sections,match", BAD)
def test_invalid_parameters_raise(sections, match):
    secs = {k: dict(v) for k, v in sections.items()}
    common = secs.pop("/**", None)
    if common:
        secs = {node: {**common, **secs.get(node, {})}
                for node in ("plant", "observer", "controller")}
    with pytest.raises(ValueError, match=match):
        ClosedLoopConfig.from_sections(secs)


def test_invalid_parameter_in_yaml_file(tmp_path):
    path = _write(tmp_path, """
        /**:
          ros__parameters:
            order: 3
        controller:
          ros__parameters:
            ntv.k: 6
        """)
    with pytest.raises(ValueError, match=r"controller\.ntv\.k: expected double, got 6 "
                                         r"\(write doubles with a decimal point"):
        ClosedLoopConfig.from_file(path)


def test_low_gain_override_accepted():
    cfg = ClosedLoopConfig.from_sections({"controller": {"ntv.k": 3.0,
                                                         "ntv.allow_low_gain": True}})
    assert cfg.controller["ntv.k"] == 3.0
    cfg = ClosedLoopConfig.from_sections({"controller": {"law": "smc", "smc.k": 2.0,
                                                         "smc.allow_low_gain": True}})
    assert build_controller(cfg.controller).k == 2.0


def test_guas_linear_law_derives_gains():
    cfg = ClosedLoopConfig.from_sections({"controller": {"law": "linear", "linear.k": 0.5}})
    law = build_controller(cfg.controller)
    np.testing.assert_allclose(law.K, [0.5 ** 3 + 1.0, 3 * 0.25 + 2, 1.5],
                               rtol=1e-15)          # measured: identical


def test_output_feedback_needs_T_le_tp():
    with pytest.raises(ValueError, match=r"observer\.T: must be <= controller\.tp"):
        ClosedLoopConfig.from_sections({"controller": {"feedback": "state_estimate",
                                                       "tp": 3.0},
                                        "observer": {"T": 4.0}})
    cfg = ClosedLoopConfig.from_sections({"controller": {"feedback": "state_estimate",
                                                         "tp": 4.0},
                                          "observer": {"T": 4.0}})
    assert cfg.uses_observer


def test_observer_parameter_rules():
    with pytest.raises(ValueError, match=r"observer\.T: expected double"):
        ClosedLoopConfig.from_sections({"controller": {"feedback": "state_estimate"},
                                        "observer": {"T": 4}})
    with pytest.raises(ValueError, match=r"\br\b"):
        ClosedLoopConfig.from_sections({"controller": {"feedback": "state_estimate"},
                                        "observer": {"r": [1.0, 1.0]}})
