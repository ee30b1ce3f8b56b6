#!/usr/bin/env python3
"""Print model / MoorDyn - 1 for the package's taut and variable_tension models.

Reads moordyn_reference.json (next to this file; or another reference named after the
options, e.g. moordyn_buoyant_reference.json) and analyses every case with
``cable_buoy_ros.physics.analyze``; no MoorDyn needed.  Run by hand:

    python test/data/moordyn/compare_models.py [--markdown] [--extrapolated] [FILE]

``--extrapolated`` compares with ``*_hz_extrapolated`` (MoorDyn at N -> infinity segments,
see the README) instead of the 50-segment ``*_hz``.
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))

from cable_buoy_ros.physics import AnalysisSettings, SystemParameters, analyze  # noqa: E402


def system_for(case: dict) -> SystemParameters:
    """Table 1 with the case's buoy and cable density."""
    base = SystemParameters()
    return replace(base, buoy=replace(base.buoy, mass=float(case["buoy_mass"]),
                                      volume=float(case["buoy_volume"])),
                   cable=replace(base.cable, density=float(case.get("cable_density",
                                                                    base.cable.density))))


def main() -> int:
    markdown = "--markdown" in sys.argv
    suffix = "_hz_extrapolated" if "--extrapolated" in sys.argv else "_hz"
    names = [arg for arg in sys.argv[1:] if not arg.startswith("--")]
    name = names[0] if names else "moordyn_reference.json"
    reference = json.loads((HERE / name).read_text())
    if any(f"in_plane{suffix}" not in case for case in reference["cases"]):
        print(f"compare_models: {name} has no in_plane{suffix} (no segment study)",
              file=sys.stderr)
        return 2
    head = "| M [kg] | V [m/s] | model | family | " + " | ".join(
        f"mode {k}" for k in range(1, 6)) + " |"
    print(head if markdown else head.replace("|", " "))
    if markdown:
        print("|" + "---|" * 9)
    for case in reference["cases"]:
        system = system_for(case)
        for model in ("taut", "variable_tension"):
            result = analyze(system, case["current_speed"],
                             settings=AnalysisSettings(model=model, mode_count=5))
            for family, ours in (("in_plane", result.in_plane_hz),
                                 ("out_of_plane", result.out_of_plane_hz)):
                theirs = case[f"{family}{suffix}"]
                cells = [f"{100.0 * (a / b - 1.0):+.2f} %" for a, b in zip(ours, theirs)]
                row = (f"| {case['buoy_mass']:g} | {case['current_speed']:g} | {model} | "
                       f"{family} | " + " | ".join(cells) + " |")
                print(row if markdown else row.replace("|", " "))
    return 0


if __name__ == "__main__":
    sys.exit(main())
