"""The README documents every parameter and CI runs the README's test command."""

import re

import pytest

from cable_buoy_ros.monitor.monitor import OPTION_SPECS
from cable_buoy_ros.physics import PARAMETER_SPECS
from conftest import REPO

README = (REPO / "README.md").read_text()


def test_every_parameter_is_in_the_readme_table_with_its_default_and_range():
    rows = {match.group(1): (match.group(2), match.group(3)) for match in
            re.finditer(r"^\| `([\w.]+)` \| \w+ \| ([^|]+) \| [^|]+ \| ([^|]+) \|", README,
                        re.MULTILINE)}
    for spec in list(PARAMETER_SPECS.values()) + list(OPTION_SPECS.values()):
        assert spec.name in rows, spec.name
        assert rows[spec.name][1].strip() == spec.range_text(), spec.name
        documented = rows[spec.name][0].strip().strip("`")
        if isinstance(spec.default, bool):
            assert documented == str(spec.default).lower(), spec.name
        elif isinstance(spec.default, float):
            assert float(documented) == pytest.approx(spec.default, rel=1e-9), spec.name
        else:
            assert documented == str(spec.default), spec.name


def test_ci_runs_the_readme_test_command():
    commands = re.findall(r"```bash\n(python3 -m venv .*)\n```", README)
    assert len(commands) == 2                      # the main job and the tests
    ci = (REPO / ".ci" / "run").read_text()
    assert commands[1] in ci.splitlines()
    assert "pytest" in commands[1] and "cable-buoy demo" in commands[0]
