"""Reproductions of the paper's Figures 3, 4, 5 and 9 with matplotlib, and the models
against MoorDyn (``moordyn``).

Frequencies are plotted as the paper does, normalised by the fundamental
of a taut string with fixed supports, ``omega / omega_s = eta / pi``.
Figures 4, 5 and 9 treat the buoy mass ratio z_1 as an independent
parameter; with Table 1 and R_w = 5 a real buoy cannot go below
z_1 = 1.5 (the added mass of the volume that gives R_w = 5 alone is that
much), so the smaller values are the paper's parameter study, not buoys.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cable_buoy_ros.physics import (AnalysisSettings, SystemParameters, analyze_batch,
                                    closed_form_equilibrium, in_plane_eigenvalues,
                                    modal_parameters, out_of_plane_eigenvalues,
                                    solve_equilibrium, sweep_currents, system_from_mapping)

__all__ = ["FIGURES", "table1_strain", "save_figure"]

FIGURE3_SPEEDS = (0.5, 1.0, 2.0)
FIGURE4_MASS_RATIOS = (0.0, 0.1, 1.0, 10.0, 100.0, math.inf)
FIGURE9_MASS_RATIOS = (0.1, 1.0, 10.0, 20.0, 50.0, 100.0)
LINE_STYLES = ("--", "-", ":")


def table1_strain() -> float:
    """eps = P^L / EA of Table 1 at the nominal V = 1 m/s."""
    system = SystemParameters()
    return float(modal_parameters(system, solve_equilibrium(system, 1.0)).strain)


def _mass_ratio_label(mass_ratio: float) -> str:
    if mass_ratio == 0.0:
        return r"$z_1 \to 0$"
    if math.isinf(mass_ratio):
        return r"$z_1 \to \infty$"
    return f"$z_1 = {mass_ratio:g}$"


def figure3(pyplot):
    """Equilibrium tension and angle along the cable at V = 0.5, 1, 2 m/s, R_w = 5."""
    system = SystemParameters()
    figure, (tension_axes, angle_axes) = pyplot.subplots(1, 2, figsize=(10, 4.2))
    for speed, style in zip(FIGURE3_SPEEDS, LINE_STYLES):
        numerical = solve_equilibrium(system, speed)
        dense = np.linspace(0.0, system.cable.length, 201)
        closed = closed_form_equilibrium(system, speed, dense)
        tension_axes.plot(dense, closed.tension, "k" + style, label=f"V = {speed:g} m/s")
        angle_axes.plot(dense, np.degrees(closed.angle), "k" + style, label=f"V = {speed:g} m/s")
        tension_axes.plot(numerical.arc_length[::4], numerical.tension[::4], "k*", ms=5)
        angle_axes.plot(numerical.arc_length[::4], np.degrees(numerical.angle[::4]), "k*", ms=5)
    tension_axes.set(xlabel="arc length S [m]", ylabel="equilibrium tension P [N]",
                     title="(a) tension")
    angle_axes.set(xlabel="arc length S [m]", ylabel=r"inclination $\theta$ [deg]",
                   title="(b) inclination angle")
    tension_axes.legend(title="closed form; * numerical", fontsize=8)
    figure.suptitle(f"Figure 3: equilibrium, Table 1, R_w = {system.weight_ratio:.3g}")
    return figure


def figure4(pyplot, mode_count: int = 8):
    """In-plane spectra against lambda/pi for six buoy mass ratios."""
    strain = table1_strain()
    lambda_over_pi = np.linspace(0.0, 10.0, 401)
    figure, axes = pyplot.subplots(2, 3, figsize=(12, 7.5), sharex=True, sharey=True)
    for axis, mass_ratio, panel in zip(axes.flat, FIGURE4_MASS_RATIOS, "abcdef"):
        roots = in_plane_eigenvalues((lambda_over_pi * math.pi)**2, mass_ratio, strain,
                                     count=mode_count)
        axis.plot(lambda_over_pi, roots / math.pi, "k-", lw=1)
        if 0.0 < mass_ratio < math.inf:
            axial = 1.0 / math.sqrt(strain * mass_ratio) / math.pi
            if axial < mode_count:
                axis.annotate(r"$\omega_1$", (0.0, axial), xytext=(0.25, axial + 0.15),
                              fontsize=9, color="0.3")
        axis.set(title=f"({panel}) {_mass_ratio_label(mass_ratio)}", ylim=(0, mode_count),
                 xlim=(0, 10))
        axis.grid(alpha=0.3)
    for axis in axes[1]:
        axis.set_xlabel(r"$\lambda / \pi$")
    for axis in axes[:, 0]:
        axis.set_ylabel(r"$\omega / \omega_s$")
    figure.suptitle(rf"Figure 4: in-plane natural frequencies, $\varepsilon$ = {strain:.3g}"
                    "\n" r"($\omega_1$: the buoy's axial resonance $\sqrt{EA/(L M')}$, "
                    r"at $\eta/\pi = 1/(\pi\sqrt{\varepsilon z_1})$ for $\lambda = 0$)")
    return figure


def figure5(pyplot, mode_count: int = 6):
    """Out-of-plane spectrum against z_1 (lambda/pi = 6: it does not enter eq 32)."""
    mass_ratio = np.logspace(-2, 3, 401)
    roots = out_of_plane_eigenvalues(mass_ratio, count=mode_count)
    figure, axis = pyplot.subplots(figsize=(6.5, 4.5))
    axis.semilogx(mass_ratio, roots / math.pi, "k-", lw=1)
    for level in range(1, mode_count + 1):
        axis.axhline(level - 0.5, color="0.6", lw=0.5, ls=":")
        axis.axhline(level, color="0.6", lw=0.5, ls="--")
    axis.set(xlabel="$z_1$", ylabel=r"$\omega / \omega_s$", ylim=(0, mode_count),
             title=r"Figure 5: out-of-plane, d = 0.6 m, $\lambda/\pi$ = 6"
                   "\n(dotted: fixed-free limit, dashed: fixed-fixed limit)")
    return figure


def figure9(pyplot, mode_count: int = 6):
    """In-plane frequencies against current speed for six z_1, d = 0.6 m, R_w = 5."""
    system = SystemParameters()
    speeds = np.linspace(0.0, 4.0, 201)
    modal = sweep_currents(system, speeds, mode_count=1).modal
    figure, axes = pyplot.subplots(2, 3, figsize=(12, 7.5), sharex=True, sharey=True)
    for axis, mass_ratio, panel in zip(axes.flat, FIGURE9_MASS_RATIOS, "abcdef"):
        roots = in_plane_eigenvalues(modal.lambda_squared, mass_ratio, modal.strain,
                                     count=mode_count)
        axis.plot(speeds, roots / math.pi, "k-", lw=1)
        axis.set(title=f"({panel}) {_mass_ratio_label(mass_ratio)}", ylim=(0, mode_count),
                 xlim=(0, 4))
        axis.grid(alpha=0.3)
    for axis in axes[1]:
        axis.set_xlabel("current speed V [m/s]")
    for axis in axes[:, 0]:
        axis.set_ylabel(r"$\omega / \omega_s$")
    figure.suptitle("Figure 9: in-plane natural frequencies against flow speed, "
                    f"d = {system.buoy.diameter:g} m, R_w = {system.weight_ratio:.3g}")
    return figure


MOORDYN_REFERENCE = Path(__file__).resolve().parents[2] / "test" / "data" / "moordyn" / \
    "moordyn_reference.json"
"""MoorDyn free-decay frequencies kept as test data (in the source checkout)."""
MODEL_STYLES = {"taut": ":", "variable_tension": "--", "full": "-"}


def figure_moordyn(pyplot, reference=MOORDYN_REFERENCE, mode_count: int = 3):
    """The lowest frequencies of taut, variable_tension and full against current speed,
    with MoorDyn's free-decay frequencies (Table 1 cable, R_w = 5), per buoy mass."""
    import json

    try:
        cases = json.loads(Path(reference).read_text())["cases"]
    except (OSError, ValueError, KeyError) as error:
        raise OSError(f"cannot read the MoorDyn reference {reference}: {error}") from None
    masses = sorted({case["buoy_mass"] for case in cases})
    speeds = np.linspace(0.0, 2.2, 23)
    base = SystemParameters()
    figure, axes = pyplot.subplots(len(masses), 2, figsize=(11, 3.6 * len(masses)),
                                   sharex=True, squeeze=False)
    for row, mass in zip(axes, masses):
        volume = next(case["buoy_volume"] for case in cases if case["buoy_mass"] == mass)
        system = system_from_mapping({"buoy.mass": mass, "buoy.volume": volume}, base)
        for model, style in MODEL_STYLES.items():
            settings = AnalysisSettings(model=model, mode_count=mode_count)
            # the fast path where it pays (analyze_batch decides: 23 speeds do not)
            analyses = analyze_batch(system, speeds, np.zeros_like(speeds), settings)
            for axis, family in zip(row, ("in_plane_hz", "out_of_plane_hz")):
                hz = np.array([getattr(a, family) for a in analyses])
                for k in range(mode_count):
                    axis.plot(speeds, hz[:, k], "k" + style, lw=1,
                              label=model if k == 0 else None)
        for axis, family, title in zip(row, ("in_plane_hz", "out_of_plane_hz"),
                                       ("in-plane", "out-of-plane")):
            points = [(case["current_speed"], f) for case in cases if case["buoy_mass"] == mass
                      for f in case[family][:mode_count]]
            axis.plot(*zip(*points), "o", color="tab:red", ms=5, label="MoorDyn 2.7.2")
            axis.set(title=f"{title}, buoy {mass:g} kg", ylabel="frequency [Hz]")
            axis.grid(alpha=0.3)
            axis.legend(fontsize=8)
    for axis in axes[-1]:
        axis.set_xlabel("current speed V [m/s]")
    figure.suptitle("Lowest natural frequencies against current speed: the models and "
                    "MoorDyn free decays")
    return figure


FIGURES = {"3": figure3, "4": figure4, "5": figure5, "9": figure9, "moordyn": figure_moordyn}


def save_figure(number: str, path) -> Path:
    """Draw figure ``number`` and write it to ``path`` atomically (:func:`.save_image`)."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib import pyplot

    from cable_buoy_ros.tools.plotting import image_format, save_image

    image_format(path)                  # a bad suffix before the figure's computation
    figure = FIGURES[number](pyplot)
    figure.tight_layout()
    try:
        return save_image(figure, path, dpi=120)
    finally:
        pyplot.close(figure)
