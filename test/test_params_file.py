"""load_params_file reads ROS 2 params files the way the node does.

Every accepted layout and every error is exercised on real files; a cross-check
starts a real rclpy node with ``--ros-args --params-file`` in a subprocess and
compares the parameters it received with what load_params_file returns.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
import subprocess
import sys
import textwrap

import pytest

from cable_buoy_ros.monitor.params_file import ParamsFileError, load_params_file
from cable_buoy_ros.physics import (
    PARAMETER_SPECS,
    AnalysisSettings,
    SystemParameters,
    settings_from_mapping,
    system_from_mapping,
)

REPO = Path(__file__).resolve().parents[1]
TABLE1 = REPO / "config" / "table1.yaml"
NODE_ONLY = {   # the node's options in config/table1.yaml: every one, at its default
    "current.deadband": 0.005,
    "stale_timeout": 10.0,
    "diagnostic_updater.period": 1.0,
    "fast_path": True,
    "table_store": "",
    "blas_threads": 1,
    "mooring_id": "",
    "frame_id": "",
    "viv.warn_multi_mode": False,
    "viv.warn_strumming": True,
}


@pytest.fixture
def write(tmp_path):
    def _write(text: str, name: str = "params.yaml") -> Path:
        path = tmp_path / name
        path.write_text(textwrap.dedent(text), encoding="utf-8")
        return path
    return _write


# --- accepted layouts -------------------------------------------------------------------

NESTED = """\
    {key}:
      ros__parameters:
        cable:
          length: 41.5
        buoy:
          mass: 60
        modes:
          model: variable_tension
    """


@pytest.mark.parametrize("key", ["mooring_monitor", "/mooring_monitor", "/**",
                                 "/ns/mooring_monitor", "/**/mooring_monitor", "/*"])
def test_top_level_key_forms(write, key):
    path = write(NESTED.format(key=key))
    assert load_params_file(path) == {
        "cable.length": 41.5, "buoy.mass": 60, "modes.model": "variable_tension"}


def test_nested_namespace_levels(write):
    path = write("""\
        /fleet:
          buoy7:
            mooring_monitor:
              ros__parameters:
                cable.length: 12.0
        """)
    assert load_params_file(path) == {"cable.length": 12.0}
    assert load_params_file(path, "/fleet/buoy7/mooring_monitor") == {"cable.length": 12.0}
    with pytest.raises(ParamsFileError, match="no ros__parameters for node '/mooring_monitor'"):
        load_params_file(path, "/mooring_monitor")


def test_nested_and_dotted_keys_are_the_same_names(write):
    nested = write("""\
        mooring_monitor:
          ros__parameters:
            cable: {length: 40, diameter: 0.02}
            viv:
              band: 0.1
            gravity: 9.8
        """, "nested.yaml")
    dotted = write("""\
        mooring_monitor:
          ros__parameters:
            cable.length: 40
            cable.diameter: 0.02
            viv.band: 0.1
            gravity: 9.8
        """, "dotted.yaml")
    mixed = write("""\
        mooring_monitor:
          ros__parameters:
            cable.length: 40
            cable:
              diameter: 0.02
            viv: {band: 0.1}
            gravity: 9.8
        """, "mixed.yaml")
    expected = {"cable.length": 40, "cable.diameter": 0.02, "viv.band": 0.1, "gravity": 9.8}
    assert load_params_file(nested) == expected
    assert load_params_file(dotted) == expected
    assert load_params_file(mixed) == expected


def test_name_given_twice_in_a_section_later_wins(write):
    path = write("""\
        mooring_monitor:
          ros__parameters:
            cable:
              length: 1.0
            cable.length: 2.0
        """)
    assert load_params_file(path) == {"cable.length": 2.0}


def test_values_are_returned_as_parsed(write):
    path = write("""\
        mooring_monitor:
          ros__parameters:
            count: 6
            length: 40.0
            stiffness: 3.1e6
            big: 1e5
            quoted: "1e5"
            flag: false
            name: anchor
            list: [1, 2, 3]
            underscored: 1_000
        """)
    params = load_params_file(path)
    assert params == {"count": 6, "length": 40.0, "stiffness": 3.1e6, "big": 1e5,
                      "quoted": "1e5", "flag": False, "name": "anchor", "list": [1, 2, 3],
                      "underscored": "1_000"}
    assert type(params["count"]) is int
    assert type(params["stiffness"]) is float and type(params["big"]) is float


def test_wildcard_then_node_section_node_wins(write):
    path = write("""\
        /**:
          ros__parameters:
            cable.length: 10.0
            water.density: 1000.0
        mooring_monitor:
          ros__parameters:
            cable:
              length: 20.0
        other_node:
          ros__parameters:
            cable.length: 30.0
        """)
    assert load_params_file(path) == {"cable.length": 20.0, "water.density": 1000.0}
    assert load_params_file(path, "other_node") == {"cable.length": 30.0,
                                                     "water.density": 1000.0}
    assert load_params_file(path, "unlisted") == {"cable.length": 10.0,
                                                   "water.density": 1000.0}


def test_sections_merge_in_file_order_like_rcl(write):
    # rcl/rclpy apply every matching section in file order: a /** section written
    # after the node's own section overrides it (checked against rclpy below).
    path = write("""\
        mooring_monitor:
          ros__parameters:
            cable.length: 20.0
            buoy.mass: 55.0
        /**:
          ros__parameters:
            cable.length: 10.0
        """)
    assert load_params_file(path) == {"cable.length": 10.0, "buoy.mass": 55.0}


def test_namespaced_node_names(write):
    path = write("""\
        /**:
          ros__parameters:
            gravity: 9.8
        /a/mooring_monitor:
          ros__parameters:
            cable.length: 1.0
        /b/mooring_monitor:
          ros__parameters:
            cable.length: 2.0
        """)
    assert load_params_file(path, "/a/mooring_monitor") == {"gravity": 9.8, "cable.length": 1.0}
    assert load_params_file(path, "/b/mooring_monitor") == {"gravity": 9.8, "cable.length": 2.0}
    assert load_params_file(path, "/mooring_monitor") == {"gravity": 9.8}
    with pytest.raises(ParamsFileError, match="several sections match node 'mooring_monitor'"):
        load_params_file(path)


def test_empty_ros_parameters_is_an_empty_mapping(write):
    path = write("mooring_monitor:\n  ros__parameters:\n")
    assert load_params_file(path) == {}


def test_path_may_be_str(write):
    path = write(NESTED.format(key="mooring_monitor"))
    assert load_params_file(str(path))["cable.length"] == 41.5


# --- errors -----------------------------------------------------------------------------

def _error(path, node_name="mooring_monitor") -> str:
    with pytest.raises(ParamsFileError) as info:
        load_params_file(path, node_name)
    message = str(info.value)
    assert "\n" not in message
    assert str(path) in message
    assert isinstance(info.value, ValueError)
    return message


def test_missing_file(tmp_path):
    assert "not found" in _error(tmp_path / "absent.yaml")


def test_directory_is_not_a_params_file(tmp_path):
    assert "cannot read" in _error(tmp_path)


def test_yaml_syntax_error_names_the_line(write):
    path = write("""\
        mooring_monitor:
          ros__parameters:
            cable.length: 40.0
           buoy.mass: [50
        """)
    message = _error(path)
    assert "YAML syntax error at line 4" in message


def test_yaml_unclosed_flow_sequence(write):
    path = write("mooring_monitor:\n  ros__parameters:\n    x: [1, 2\n")
    assert "YAML syntax error at line" in _error(path)


@pytest.mark.parametrize("value, reason", [
    ("!!float abc", "a value cannot be read"),
    ('!!float ""', "a value cannot be read (IndexError"),
    ("9" * 5000, "a value cannot be read"),
    ("[" * 1000 + "]" * 1000, "nested too deeply"),
])
def test_unreadable_values_are_a_one_line_error(write, value, reason):
    message = _error(write(f"mooring_monitor:\n  ros__parameters:\n    buoy.mass: {value}\n"))
    assert "YAML syntax error" in message and reason in message and "\n" not in message


def test_aliases_are_refused_as_rcl_refuses_them(write):
    """rcl: "Will not support aliasing"; nested aliases also expand exponentially."""
    path = write("defaults: &d {cable.length: 40.0}\n"
                 "mooring_monitor:\n  ros__parameters: *d\n")
    assert "YAML syntax error at line 3" in _error(path) and "aliases" in _error(path)


@pytest.mark.parametrize("text, kind", [("", "empty"), ("# only a comment\n", "empty"),
                                        ("- a\n- b\n", "list"), ("42\n", "int"),
                                        ("just text\n", "str")])
def test_top_level_not_a_mapping(write, text, kind):
    message = _error(write(text))
    assert "top level" in message and kind in message


def test_no_section_for_the_node(write):
    path = write("""\
        other_node:
          ros__parameters:
            cable.length: 40.0
        """)
    message = _error(path)
    assert "no ros__parameters for node 'mooring_monitor'" in message
    assert "/other_node" in message


@pytest.mark.parametrize("text", [
    "mooring_monitor:\n  cable.length: 40.0\n",
    "mooring_monitor:\n  parameters:\n    cable.length: 40.0\n",
    "mooring_monitor: 3\n",
    "mooring_monitor:\n",
    "/**:\n  ros__parameters:\n    gravity: 9.8\nmooring_monitor:\n  cable.length: 40.0\n",
])
def test_no_ros_parameters(write, text):
    message = _error(write(text))
    assert "section /mooring_monitor has no ros__parameters" in message


def test_ros_parameters_not_a_mapping(write):
    message = _error(write("mooring_monitor:\n  ros__parameters: [1, 2]\n"))
    assert "ros__parameters must be a mapping" in message


def test_parameter_name_not_a_string(write):
    message = _error(write("mooring_monitor:\n  ros__parameters:\n    1: x\n"))
    assert "parameter name 1" in message


def test_parameter_names_are_not_validated(write):
    path = write("mooring_monitor:\n  ros__parameters:\n    no.such.parameter: -1\n")
    assert load_params_file(path) == {"no.such.parameter": -1}


# --- config/table1.yaml -----------------------------------------------------------------

def test_table1_has_every_model_input_at_its_default():
    params = load_params_file(TABLE1)
    model = {name: value for name, value in params.items() if name in PARAMETER_SPECS}
    assert set(model) == set(PARAMETER_SPECS)
    for name, spec in PARAMETER_SPECS.items():
        assert model[name] == spec.default, name
        assert type(model[name]) is type(spec.default), name
    node = {name: value for name, value in params.items() if name not in PARAMETER_SPECS}
    assert node == NODE_ONLY


def test_table1_reproduces_the_defaults_with_weight_ratio_5():
    params = load_params_file(TABLE1)
    model = {name: value for name, value in params.items() if name in PARAMETER_SPECS}
    system = system_from_mapping(model)
    settings = settings_from_mapping(model)
    assert system == SystemParameters()
    assert settings == AnalysisSettings()
    assert math.isclose(system.weight_ratio, 5.0, rel_tol=0.0, abs_tol=1e-9)
    assert system.buoy.diameter == 0.6 and system.buoy.mass == 50.0


# --- cross-check with the real ROS parser -----------------------------------------------

_RCLPY_PROBE = """
import json, sys
import rclpy
from rclpy.node import Node
path, namespace = sys.argv[1], sys.argv[2] or None
context = rclpy.Context()
rclpy.init(args=["--ros-args", "--params-file", path], context=context)
node = Node("mooring_monitor", namespace=namespace, context=context,
            automatically_declare_parameters_from_overrides=True)
values = {}
for name, parameter in node._parameters.items():
    if name in ("use_sim_time", "start_type_description_service"):
        continue
    value = parameter.value
    values[name] = [type(value).__name__, list(value) if hasattr(value, "__len__")
                    and not isinstance(value, str) else value]
print(json.dumps(values))
node.destroy_node()
rclpy.shutdown(context=context)
"""

CROSS_CHECK = """\
    /**:
      ros__parameters:
        shared: wildcard
        cable.length: 10.0
        exponent: 2e3
    /ns:
      mooring_monitor:
        ros__parameters:
          shared: namespaced
    mooring_monitor:
      ros__parameters:
        shared: specific
        cable:
          diameter: 0.02
          density: 1
        cable.density: 4000
        buoy:
          volume: 1.5e-1
        flag: yes
        text: "3.5"
        underscored: 1_000
        sexagesimal: 1:20
        hex: 0x1f
        numbers: [1, 2, 3]
    /*:
      ros__parameters:
        late: 1
"""


@pytest.mark.parametrize("source, namespace", [("cross_check", ""), ("cross_check", "/ns"),
                                               ("table1", "")])
def test_matches_what_an_rclpy_node_receives(write, tmp_path, source, namespace):
    pytest.importorskip("rclpy")
    path = TABLE1 if source == "table1" else write(CROSS_CHECK)
    env = dict(os.environ, ROS_DOMAIN_ID=str(100 + os.getpid() % 100),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    result = subprocess.run([sys.executable, "-c", _RCLPY_PROBE, str(path), namespace],
                            cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    received = json.loads(result.stdout.strip().splitlines()[-1])
    node_name = f"{namespace}/mooring_monitor" if namespace else "/mooring_monitor"
    ours = load_params_file(path, node_name)
    assert set(ours) == set(received)
    for name, value in ours.items():
        kind, theirs = received[name]
        if isinstance(value, list):
            assert value == theirs, name
            continue
        assert value == theirs, name
        assert type(value).__name__ == kind, name
