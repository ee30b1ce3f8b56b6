"""The cable-buoy command line: analysis, the paper's figures and bag tools.

Every failure the user can cause (bad arguments, unreadable or invalid
files, infeasible systems) ends with one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys

from cable_buoy_ros.bags.bag_io import BagError
from cable_buoy_ros.tools import bag_cli
from cable_buoy_ros.tools.figures import FIGURES, save_figure, table1_strain
from cable_buoy_ros.monitor.monitor import Monitor, check_node_parameters
from cable_buoy_ros.monitor.params_file import ParamsFileError, load_params_file
from cable_buoy_ros.monitor.threads import limit_blas_threads
from cable_buoy_ros.physics import (MAX_MASS_RATIO, MODELS, InfeasibleSystemError,
                                    ParameterError, analyze, in_plane_eigenvalues,
                                    out_of_plane_eigenvalues, settings_from_mapping,
                                    system_from_mapping)
from cable_buoy_ros.resources import share_path

__all__ = ["main", "CliError"]

MAX_LAMBDA_OVER_PI = 1.0e6
"""Largest lambda/pi ``modes`` takes (the paper's figures span 0 to 10; lambda^2 overflows
from 1e153)."""

MIN_STRAIN = 1e-100
"""Smallest strain ``modes`` takes: eq (30)'s roots are the same (within 1e-12) from
1e-15 down to 1e-150 and overflow below about 1e-155 (a spurious root appears); a
line's strain T / EA is above 1e-18 for a micronewton on EA 1e12 N."""


class CliError(Exception):
    """A user error: reported as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise CliError(message)


def _print_json(value) -> None:
    """``value`` as strict JSON: RFC 8259 has no Infinity or NaN (a neutrally buoyant
    cable's weight ratio, ``--z1 inf``), so they are null, as JavaScript writes them."""
    print(json.dumps(_finite(value), indent=2, allow_nan=False))


def _finite(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: _finite(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(item) for item in value]
    return value

def load_model(path):
    """SystemParameters and AnalysisSettings from the node's ROS params file.

    Checked as the node checks it at start-up: a name the node does not know (a typo
    such as ``buoy.mas``) is an error naming the nearest valid name, and the node's
    own options (``frame_id``, ``stale_timeout``, ...) are validated, then left to
    the node.
    """
    split = check_node_parameters(load_params_file(path))
    Monitor(options=split.options)  # validates the options as the node does
    return system_from_mapping(split.model), settings_from_mapping(split.model)


def _analyze(args) -> int:
    system, settings = load_model(args.params)
    overrides = {}
    if args.model is not None:
        overrides["modes.model"] = args.model
    if args.modes is not None:
        overrides["modes.count"] = args.modes
    settings = settings_from_mapping(overrides, settings)
    if len(args.current) == 1:
        east, north = args.current[0], 0.0
    elif len(args.current) == 2:
        east, north = args.current
    else:
        raise CliError("--current takes SPEED or VE VN")
    result = analyze(system, east, north, settings)
    if args.json:
        _print_json(result.to_dict())
    else:
        _print_table(result)
    return 0


def _percent(fraction) -> str:
    """A deviation as a percentage; "none" where the closed form has no value (its squared
    tension, eq 20, negative: a buoyant cable in a fast current)."""
    return "none" if fraction is None or not math.isfinite(fraction) else f"{100 * fraction:.3g} %"


def _print_table(result) -> None:
    summary = result.to_dict()
    equilibrium = summary["equilibrium"]
    east, north, up = equilibrium["buoy_position"]
    print(f"current            {result.current_east:.4g} E, {result.current_north:.4g} N m/s "
          f"(speed {result.speed:.4g} m/s)   model {result.settings.model}")
    print(f"tension buoy       {equilibrium['tension_buoy']:10.2f} N    "
          f"anchor {equilibrium['tension_anchor']:10.2f} N")
    print(f"angle buoy         {equilibrium['angle_buoy_deg']:10.3f} deg  "
          f"anchor {equilibrium['angle_anchor_deg']:10.3f} deg")
    print(f"buoy position      E {east:.3f}  N {north:.3f}  U {up:.3f} m")
    print(f"R_w                {equilibrium['weight_ratio']:.4g}   closed form "
          f"{'valid' if equilibrium['closed_form_valid'] else 'NOT valid'} (angle "
          f"{_percent(equilibrium['closed_form_angle_deviation'])}, tension "
          f"{_percent(equilibrium['closed_form_tension_deviation'])})")
    nondimensional = summary["nondimensional"]
    print(f"lambda/pi          {nondimensional['lambda_over_pi']:.4g}   z1 "
          f"{nondimensional['z1']:.4g}   eps {nondimensional['eps']:.4g}")
    print(" mode   in-plane [Hz]   out-of-plane [Hz]")
    for number, (in_plane, out_of_plane) in enumerate(
            zip(summary["in_plane_hz"], summary["out_of_plane_hz"]), start=1):
        print(f" {number:4d}   {in_plane:13.5f}   {out_of_plane:17.5f}")
    print(" vortex shedding:")
    for item in result.shedding:
        print(f"  {item.source:5s} {item.direction:10s} f_e {item.excitation_hz:9.4f} Hz  "
              f"nearest {item.mode_family} mode {item.nearest_mode} at {item.nearest_hz:.4f} Hz"
              f"  ratio {item.frequency_ratio:.3f}  Vr {item.reduced_velocity:.3g}  "
              f"{item.classification}"
              + (f" (modes {item.band_modes[0]}-{item.band_modes[-1]})"
                 if len(item.band_modes) > 1 else ""))


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if math.isnan(value):
        raise argparse.ArgumentTypeError(f"not a number: {text!r}")
    return value


def _modes(args) -> int:
    if not 0 <= args.lambda_over_pi <= MAX_LAMBDA_OVER_PI:
        raise CliError(f"--lambda-over-pi {args.lambda_over_pi:g} must be >= 0 and <= "
                       f"{MAX_LAMBDA_OVER_PI:g}")
    if args.z1 < 0 or MAX_MASS_RATIO < args.z1 < math.inf:
        raise CliError(f"--z1 {args.z1:g} must be >= 0 and <= {MAX_MASS_RATIO:g}, or inf "
                       "(beyond, eq (30)'s lowest roots lose their accuracy)")
    eps = table1_strain() if args.eps is None else args.eps
    if not (MIN_STRAIN <= eps < math.inf):
        raise CliError(f"--eps {eps:g} must be finite and >= {MIN_STRAIN:g} (below, eq (30)'s "
                       "axial terms overflow)")
    if not 1 <= args.modes <= 100000:
        raise CliError(f"--modes {args.modes} must be between 1 and 100000")
    lambda_squared = (args.lambda_over_pi * math.pi)**2
    result = {
        "lambda_over_pi": args.lambda_over_pi, "z1": args.z1, "eps": eps,
        "in_plane": (in_plane_eigenvalues(lambda_squared, args.z1, eps, count=args.modes)
                     / math.pi).tolist(),
        "out_of_plane": (out_of_plane_eigenvalues(args.z1, count=args.modes) / math.pi).tolist(),
    }
    if args.json:
        _print_json(result)
    else:
        print(" n   in-plane eta/pi   out-of-plane eta/pi")
        for number, (in_plane, out_of_plane) in enumerate(
                zip(result["in_plane"], result["out_of_plane"]), start=1):
            print(f"{number:3d}   {in_plane:15.8f}   {out_of_plane:19.8f}")
    return 0


def _sweep(args) -> int:
    path = save_figure(args.figure, args.out)
    print(f"wrote Figure {args.figure} to {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="cable-buoy", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    default_params = share_path("config", "table1.yaml")
    analyze_parser = commands.add_parser(
        "analyze", help="equilibrium, frequencies and VIV screen for one current")
    analyze_parser.add_argument("--params", default=default_params,
                                help=f"ROS params file (default {default_params})")
    analyze_parser.add_argument("--current", nargs="+", type=_number, default=[1.0],
                                metavar="V",
                                help="SPEED (towards east) or VE VN [m/s] (default: 1 m/s east)")
    analyze_parser.add_argument("--model", choices=MODELS)
    analyze_parser.add_argument("--modes", type=int, help="number of modes per family")
    analyze_parser.add_argument("--json", action="store_true")
    analyze_parser.set_defaults(run=_analyze)

    modes_parser = commands.add_parser(
        "modes", help="lowest roots eta/pi of eqs (30) and (32) (axes of Figs 4 and 5)")
    modes_parser.add_argument("--lambda-over-pi", type=_number, required=True)
    modes_parser.add_argument("--z1", type=_number, required=True, help="z1 from 0 to 1e5, or inf")
    modes_parser.add_argument("--eps", type=_number,
                              help="P^L/EA (default Table 1 at 1 m/s)")
    modes_parser.add_argument("--modes", type=int, default=10)
    modes_parser.add_argument("--json", action="store_true")
    modes_parser.set_defaults(run=_modes)

    sweep_parser = commands.add_parser(
        "sweep", help="reproduce Figure 3, 4, 5 or 9, or the models against MoorDyn, as a PNG")
    sweep_parser.add_argument("--figure", choices=sorted(FIGURES), required=True)
    sweep_parser.add_argument("--out", required=True, help="output PNG path")
    sweep_parser.set_defaults(run=_sweep)

    bag_cli.register(commands)

    return parser


def main(argv=None) -> int:
    """Entry point of the ``cable-buoy`` console script."""
    try:
        args = build_parser().parse_args(argv)
        limit_blas_threads()  # the replay applies its params file's blas_threads itself
        status = args.run(args)
        sys.stdout.flush()    # a reader gone (| head) is met here, not at the exit
        return status
    except BrokenPipeError:
        # the reader has what it wanted: end quietly, as cat and grep do, and keep the
        # interpreter's own flush at exit from meeting the closed pipe again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    except (CliError, ParameterError, InfeasibleSystemError,
            ParamsFileError, BagError, OSError) as error:
        print(f"cable-buoy: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
