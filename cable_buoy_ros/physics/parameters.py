"""Model inputs of the cable–buoy system, in SI units, validated on construction.

Every input has one dotted name (``cable.length``, ``buoy.mass``, ...), the
same name the ``mooring_monitor`` node uses for its ROS parameter and the
``cable-buoy`` CLI reads from a ROS params file.  :data:`PARAMETER_SPECS` is
the single table of names, defaults (Table 1 of the paper), units, ranges and
descriptions; the node builds its parameter descriptors from it.

The defaults are Table 1 with a 0.6 m buoy of 50 kg whose displaced volume
makes the net buoyancy five times the cable's weight in water (``R_w = 5``,
eq 21).  A sphere of 0.6 m cannot do that (its buoyancy alone is 1137 N while
``5 m_e g L`` is 1140 N), so the buoy is a 0.6 m drag body with extra buoyant
volume, as a syntactic-foam buoy in a frame is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from functools import cached_property
from typing import Any, Mapping

__all__ = [
    "ParameterError",
    "InfeasibleSystemError",
    "ParameterSpec",
    "PARAMETER_SPECS",
    "CableParameters",
    "BuoyParameters",
    "SystemParameters",
    "AnalysisSettings",
    "MODELS",
    "MAX_MASS_RATIO",
    "MAX_STRAIN",
    "TABLE1_BUOY_VOLUME",
    "system_from_mapping",
    "settings_from_mapping",
    "to_mapping",
]


class ParameterError(ValueError):
    """An input value is missing, of the wrong type, non-finite or out of range."""


class InfeasibleSystemError(ValueError):
    """The parameters are valid one by one but admit no taut equilibrium."""


MODELS = ("full", "variable_tension", "taut")


@dataclass(frozen=True)
class ParameterSpec:
    """Name, default, unit, allowed range and meaning of one input.

    ``kind`` is ``"float"``, ``"int"``, ``"bool"``, ``"choice"``, ``"name"`` (an
    identifier without white space; empty means "derived", see its description) or
    ``"path"`` (a file system path, any text; empty means "none").
    Ranges are inclusive unless ``exclusive_minimum`` is set (strictly positive
    quantities).
    """

    name: str
    default: Any
    unit: str
    description: str
    minimum: float = -math.inf
    maximum: float = math.inf
    exclusive_minimum: bool = False
    kind: str = "float"
    choices: tuple[str, ...] = ()

    def range_text(self) -> str:
        if self.kind == "choice":
            return "one of " + ", ".join(self.choices)
        if self.kind == "bool":
            return "true or false"
        if self.kind == "name":
            return "no white space; empty: derived from the namespace"
        if self.kind == "path":
            return "a directory; empty: none"
        low = ">" if self.exclusive_minimum else ">="
        unit = f" {self.unit}" if self.unit and self.unit != "1" else ""
        return f"{low} {self.minimum:g} and <= {self.maximum:g}{unit}"

    def validate(self, value: Any) -> Any:
        """Return ``value`` converted to the spec's type, or raise ParameterError.

        Integers are accepted where floats are meant; booleans never are.
        """
        if self.kind == "choice":
            if not isinstance(value, str) or value not in self.choices:
                raise ParameterError(
                    f"{self.name} = {_shown(value)} is not allowed: must be {self.range_text()}")
            return value
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise ParameterError(f"{self.name} = {_shown(value)} has type "
                                     f"{type(value).__name__}: must be a bool")
            return value
        if self.kind == "name":
            if not isinstance(value, str) or any(c.isspace() for c in value):
                raise ParameterError(
                    f"{self.name} = {_shown(value)} must be a name without white space")
            return value
        if self.kind == "path":
            if not isinstance(value, str) or "\0" in value:
                raise ParameterError(f"{self.name} = {_shown(value)} must be a path (a string)")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(
                f"{self.name} = {_shown(value)} has type {type(value).__name__}: must be a number")
        if self.kind == "int":
            if isinstance(value, float):
                if not value.is_integer():
                    raise ParameterError(f"{self.name} = {_shown(value)} must be an integer")
                value = int(value)
        else:
            try:
                value = float(value)
            except OverflowError:      # an int beyond any float: out of every range
                raise ParameterError(f"{self.name} = {_shown(value)} is out of range: "
                                     f"must be {self.range_text()}") from None
        if isinstance(value, float) and not math.isfinite(value):
            raise ParameterError(f"{self.name} = {_shown(value)} is not finite")
        too_low = value <= self.minimum if self.exclusive_minimum else value < self.minimum
        if too_low or value > self.maximum:
            raise ParameterError(
                f"{self.name} = {_shown(value)} is out of range: must be {self.range_text()}")
        return value


def _shown(value: Any, limit: int = 60) -> str:
    """``repr(value)`` for an error message, cut to ``limit`` characters; an integer too
    long for that by its size alone (one of thousands of digits has no repr: Python
    refuses the conversion)."""
    if isinstance(value, int) and value.bit_length() > 4 * limit:
        return f"an integer of about {round(value.bit_length() * math.log10(2))} digits"
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


MAX_MASS_RATIO = 1.0e5
"""Largest buoy-to-cable virtual mass ratio z_1 = M' / (m' L) of a system the monitor takes.

Eq (30)'s lowest in-plane roots, near ``1 / sqrt(z_1)``, come from terms of size ``z_1
eta^2`` that cancel: in double precision they lose accuracy as z_1 grows.  Against the
roots to 60 digits (mpmath), lambda/pi from 0.3 to 10: relative errors up to 1.5e-11 at
z_1 = 1e3, 6e-10 at 1e4, 6e-8 at 1e5, 1e-5 at 1e6, and none of the digits from 1e9
(``test_in_plane_roots_against_60_digits_up_to_the_largest_mass_ratio``).  Table 1 has
z_1 = 3.4; a 100 t buoy displacing twice its mass on 50 m of 6 mm fibre line, 7.1e4 (and
1 MN of net buoyancy on a line that breaks at tens of kN).  Combinations of in-range
parameters reach beyond (a heavy buoy on a short, light line)."""


MAX_STRAIN = 0.3
"""Largest elastic strain P / EA of the cable anywhere along it.  The models take a
linearly elastic cable; 30 % is about the breaking strain of nylon rope, the stretchiest
mooring line (polyester breaks at 10-15 %, steel wire and chain at a few per cent), so no
real line is past it.  In-range parameters reached strains of 0.6 to 1e15 (EA of 1e-12 to
2000 N under Table 1's buoy), where the full model gave negative and 1e8 damping ratios
and the others frequencies 10-28 times its own.  Table 1: 3.7e-4."""


# Table 1 buoy: 50 kg, volume chosen so that (rho_f V_B - M) g = 5 m_e g L.
_TABLE1_CABLE_AREA = math.pi / 4.0 * 0.0155**2
TABLE1_BUOY_VOLUME = (50.0 + 5.0 * (4104.52 - 1025.0) * _TABLE1_CABLE_AREA * 40.0) / 1025.0

PARAMETER_SPECS: dict[str, ParameterSpec] = {
    spec.name: spec
    for spec in (
        # up to 1 km: the shedding screen solves every mode below the cable's excitation,
        # whose number grows with L (README, "Worst-case update times at the range limits")
        # from 10 cm: shorter is no mooring, and L -> 0 overflows the modal scales
        ParameterSpec("cable.length", 40.0, "m", "Unstretched cable length L, anchor to buoy",
                      0.1, 1.0e3),
        # from 1 mm: the screen's modes grow like 1/D (README, "Worst-case update times")
        ParameterSpec("cable.diameter", 0.0155, "m", "Cable diameter D (drag and shedding)",
                      0.001, 10.0),
        # from 1 kg/m^3 (a cable of air): the full model's axial inertia is the material's
        # alone, and a vanishing one leaves its mass matrix singular
        ParameterSpec("cable.density", 4104.52, "kg/m^3", "Cable material density rho_c",
                      1.0, 3.0e4),
        ParameterSpec("cable.axial_stiffness", 3.1e6, "N", "Cable axial stiffness EA",
                      0.0, 1.0e12, exclusive_minimum=True),
        ParameterSpec("cable.added_mass_coefficient", 1.0, "1",
                      "Cable normal added-mass coefficient C_ac", 0.0, 10.0),
        ParameterSpec("cable.normal_drag_coefficient", 1.05, "1",
                      "Cable normal drag coefficient C_D", 0.0, 10.0),
        ParameterSpec("buoy.mass", 50.0, "kg", "Buoy dry mass M", 0.0, 1.0e7),
        # from 1 mm, as the cable: the buoy's shedding frequency grows like 1/d
        ParameterSpec("buoy.diameter", 0.6, "m", "Buoy diameter d; drag area pi d^2 / 4",
                      0.001, 100.0),
        ParameterSpec("buoy.volume", TABLE1_BUOY_VOLUME, "m^3",
                      "Buoy displaced volume V_B; 0 means the sphere of buoy.diameter",
                      0.0, 1.0e5),
        ParameterSpec("buoy.drag_coefficient", 0.4, "1", "Buoy drag coefficient C_DB",
                      0.0, 10.0),
        ParameterSpec("buoy.added_mass_coefficient", 0.5, "1",
                      "Buoy added-mass coefficient C_aB", 0.0, 10.0),
        ParameterSpec("water.density", 1025.0, "kg/m^3", "Water density rho_f",
                      0.0, 2000.0, exclusive_minimum=True),
        # from 0.1 m/s^2: a vanishing g overflows the weight ratio's scales
        ParameterSpec("gravity", 9.81, "m/s^2", "Acceleration of gravity g", 0.1, 100.0),
        ParameterSpec("modes.count", 6, "1",
                      "Number of lowest in-plane and out-of-plane frequencies published",
                      1, 1000, kind="int"),
        ParameterSpec("modes.model", "full", "",
                      "Frequency model: 'full' (3-D linearisation about the equilibrium with "
                      "drag stiffness and drag damping, within 0.3 % of MoorDyn), "
                      "'variable_tension' (P(S), K(S) of the numerical equilibrium) or 'taut' "
                      "(the paper's: P and K at their buoy values)",
                      kind="choice", choices=MODELS),
        ParameterSpec("viv.strouhal_cable", 0.2, "1", "Strouhal number of the cable",
                      0.0, 1.0, exclusive_minimum=True),
        ParameterSpec("viv.strouhal_buoy", 0.2, "1", "Strouhal number of the buoy",
                      0.0, 1.0, exclusive_minimum=True),
        ParameterSpec("viv.band", 0.2, "1",
                      "Relative half-width of the lock-in band around an excitation frequency",
                      0.0, 1.0, exclusive_minimum=True),
    )
}


def _check_fields(instance: Any, prefix: str) -> None:
    for field in fields(instance):
        spec = PARAMETER_SPECS[f"{prefix}{field.name}"]
        object.__setattr__(instance, field.name, spec.validate(getattr(instance, field.name)))


def _default(name: str) -> Any:
    return PARAMETER_SPECS[name].default


@dataclass(frozen=True)
class CableParameters:
    """Cable properties (Table 1 defaults)."""

    length: float = _default("cable.length")
    diameter: float = _default("cable.diameter")
    density: float = _default("cable.density")
    axial_stiffness: float = _default("cable.axial_stiffness")
    added_mass_coefficient: float = _default("cable.added_mass_coefficient")
    normal_drag_coefficient: float = _default("cable.normal_drag_coefficient")

    def __post_init__(self) -> None:
        _check_fields(self, "cable.")


@dataclass(frozen=True)
class BuoyParameters:
    """Buoy properties; ``volume = 0`` means the sphere of ``diameter``."""

    mass: float = _default("buoy.mass")
    diameter: float = _default("buoy.diameter")
    volume: float = _default("buoy.volume")
    drag_coefficient: float = _default("buoy.drag_coefficient")
    added_mass_coefficient: float = _default("buoy.added_mass_coefficient")

    def __post_init__(self) -> None:
        _check_fields(self, "buoy.")


@dataclass(frozen=True)
class SystemParameters:
    """The whole cable–buoy–water system and its derived quantities (section 2)."""

    cable: CableParameters = CableParameters()
    buoy: BuoyParameters = BuoyParameters()
    water_density: float = _default("water.density")
    gravity: float = _default("gravity")

    def __post_init__(self) -> None:
        for name, attr in (("water.density", "water_density"), ("gravity", "gravity")):
            object.__setattr__(self, attr, PARAMETER_SPECS[name].validate(getattr(self, attr)))

    @property
    def cable_area(self) -> float:
        """Cross-sectional area A = pi D^2 / 4 [m^2]."""
        return math.pi / 4.0 * self.cable.diameter**2

    @property
    def cable_mass_per_length(self) -> float:
        """m = rho_c A [kg/m]."""
        return self.cable.density * self.cable_area

    @property
    def cable_virtual_mass_per_length(self) -> float:
        """m' = (rho_c + C_ac rho_f) A, mass with normal added mass [kg/m]."""
        return (self.cable.density + self.cable.added_mass_coefficient * self.water_density) \
            * self.cable_area

    @property
    def cable_wet_weight_per_length(self) -> float:
        """m_e g = (rho_c - rho_f) A g, weight in water [N/m]."""
        return (self.cable.density - self.water_density) * self.cable_area * self.gravity

    @property
    def buoy_displaced_volume(self) -> float:
        """V_B [m^3]: the given volume, or the sphere of the buoy diameter."""
        return self.buoy.volume or math.pi / 6.0 * self.buoy.diameter**3

    @property
    def buoy_frontal_area(self) -> float:
        """A_B = pi d^2 / 4 [m^2]."""
        return math.pi / 4.0 * self.buoy.diameter**2

    @property
    def buoyancy(self) -> float:
        """B = rho_f g V_B [N]."""
        return self.water_density * self.gravity * self.buoy_displaced_volume

    @property
    def buoy_weight(self) -> float:
        """W = M g [N]."""
        return self.buoy.mass * self.gravity

    @property
    def net_buoyancy(self) -> float:
        """B - W [N]."""
        return self.buoyancy - self.buoy_weight

    # The ratios are read for every analysis and status: computed once per system (the
    # instance is frozen, so they cannot go stale).
    @cached_property
    def cable_weight_fraction(self) -> float:
        """m_e g L / (B - W): the share of the net buoyancy the cable's wet weight takes.

        1 / R_w (eq 21), finite for every buoy that floats: 0.2 for Table 1, 0 for a
        neutrally buoyant cable, negative for a buoyant one (Dyneema, polypropylene),
        whose tension grows towards the anchor; inf when B - W <= 0.
        """
        cable_weight = self.cable_wet_weight_per_length * self.cable.length
        return cable_weight / self.net_buoyancy if self.net_buoyancy > 0 else math.inf

    @cached_property
    def weight_ratio(self) -> float:
        """R_w = (B - W) / (m_e g L), eq (21): inf for a neutrally buoyant cable, negative
        for a buoyant one (see :attr:`cable_weight_fraction`, which stays finite)."""
        cable_weight = self.cable_wet_weight_per_length * self.cable.length
        return self.net_buoyancy / cable_weight if cable_weight != 0 else math.inf

    @property
    def buoy_virtual_mass(self) -> float:
        """M' = M + C_aB rho_f V_B [kg]."""
        return self.buoy.mass + self.buoy.added_mass_coefficient * self.water_density \
            * self.buoy_displaced_volume

    @cached_property
    def mass_ratio(self) -> float:
        """z_1 = M' / (m' L), buoy to cable virtual mass (after eq 30)."""
        return self.buoy_virtual_mass / (self.cable_virtual_mass_per_length * self.cable.length)

    def buoy_drag(self, speed):
        """Drag on the buoy in the flow direction, H = rho_f C_DB A_B V|V| / 2 [N] (eqs 12-13)."""
        return 0.5 * self.water_density * self.buoy.drag_coefficient * self.buoy_frontal_area \
            * speed * abs(speed)

    def cable_drag_per_length(self, speed):
        """rho_f C_D D V|V| / 2 [N/m]: normal drag per length on a cable normal to the flow."""
        return 0.5 * self.water_density * self.cable.normal_drag_coefficient \
            * self.cable.diameter * speed * abs(speed)

    def check_feasible(self) -> None:
        """Raise InfeasibleSystemError unless the buoy floats (B - W > 0) and its net
        buoyancy exceeds the cable's weight in water (always, for a buoyant cable);
        ParameterError if the mass ratio z_1 exceeds :data:`MAX_MASS_RATIO`."""
        if self.mass_ratio > MAX_MASS_RATIO:
            raise ParameterError(
                f"buoy to cable virtual mass ratio z_1 = M'/(m' L) = {self.mass_ratio:.4g} "
                f"exceeds {MAX_MASS_RATIO:g}: the lowest in-plane roots lose their accuracy "
                "(buoy.mass, buoy.volume, cable.density, cable.diameter, cable.length)")
        cable_weight = self.cable_wet_weight_per_length * self.cable.length
        if self.net_buoyancy <= 0:
            raise InfeasibleSystemError(
                f"net buoyancy B - W = {self.net_buoyancy:.6g} N is not positive: the buoy "
                "does not float, so the cable cannot stay taut")
        if self.net_buoyancy <= cable_weight:
            raise InfeasibleSystemError(
                f"net buoyancy B - W = {self.net_buoyancy:.6g} N does not exceed the cable's "
                f"weight in water m_e g L = {cable_weight:.6g} N: the cable cannot stay taut "
                f"(R_w = {self.weight_ratio:.4g} <= 1)")
        # in slack water the cable stands upright: its tension is largest at the buoy, or
        # at the anchor for a buoyant cable (which adds its buoyancy on the way down)
        check_strain(self, self.net_buoyancy + max(0.0, -cable_weight), "in slack water")


def check_strain(system: "SystemParameters", tension: float, where: str) -> None:
    """Raise InfeasibleSystemError if ``tension`` [N] strains the cable by more than
    :data:`MAX_STRAIN`; ``where`` says when, for the message."""
    strain = float(tension) / system.cable.axial_stiffness
    if not strain <= MAX_STRAIN:
        raise InfeasibleSystemError(
            f"{where} the cable's strain P/EA reaches {strain:.3g}, more than {MAX_STRAIN:g} "
            "(about the breaking strain of nylon rope): the models' linearly elastic cable "
            "does not apply (cable.axial_stiffness, or the buoy's net buoyancy)")


@dataclass(frozen=True)
class AnalysisSettings:
    """What to compute besides the equilibrium: mode count, model and shedding screen."""

    mode_count: int = _default("modes.count")
    model: str = _default("modes.model")
    strouhal_cable: float = _default("viv.strouhal_cable")
    strouhal_buoy: float = _default("viv.strouhal_buoy")
    band: float = _default("viv.band")

    def __post_init__(self) -> None:
        for name, attr in _SETTINGS_NAMES.items():
            object.__setattr__(self, attr, PARAMETER_SPECS[name].validate(getattr(self, attr)))


_SETTINGS_NAMES = {
    "modes.count": "mode_count",
    "modes.model": "model",
    "viv.strouhal_cable": "strouhal_cable",
    "viv.strouhal_buoy": "strouhal_buoy",
    "viv.band": "band",
}
_SYSTEM_NAMES = {
    name: name.split(".", 1)[1] if name.startswith(("cable.", "buoy.")) else name.replace(".", "_")
    for name in PARAMETER_SPECS if name not in _SETTINGS_NAMES
}


def _check_known(mapping: Mapping[str, Any], known) -> None:
    unknown = sorted(set(mapping) - set(known))
    if unknown:
        raise ParameterError(f"unknown parameter(s): {', '.join(map(str, unknown))}")


def system_from_mapping(mapping: Mapping[str, Any],
                        base: SystemParameters | None = None) -> SystemParameters:
    """Build SystemParameters from dotted names, starting from ``base`` (default Table 1).

    Unknown names raise ParameterError; names of AnalysisSettings are ignored
    here so one params mapping can feed both constructors.
    """
    _check_known(mapping, PARAMETER_SPECS)
    base = base or SystemParameters()
    cable = {k.split(".", 1)[1]: v for k, v in mapping.items() if k.startswith("cable.")}
    buoy = {k.split(".", 1)[1]: v for k, v in mapping.items() if k.startswith("buoy.")}
    top = {_SYSTEM_NAMES[k]: v for k, v in mapping.items() if k in ("water.density", "gravity")}
    return replace(base, cable=replace(base.cable, **cable), buoy=replace(base.buoy, **buoy),
                   **top)


def settings_from_mapping(mapping: Mapping[str, Any],
                          base: AnalysisSettings | None = None) -> AnalysisSettings:
    """Build AnalysisSettings from dotted names (``modes.*``, ``viv.*``), see system_from_mapping."""
    _check_known(mapping, PARAMETER_SPECS)
    base = base or AnalysisSettings()
    return replace(base, **{attr: mapping[name] for name, attr in _SETTINGS_NAMES.items()
                            if name in mapping})


def to_mapping(system: SystemParameters, settings: AnalysisSettings | None = None) -> dict:
    """Dotted-name mapping of a parameter set (and settings), the inverse of *_from_mapping."""
    values: dict[str, Any] = {}
    for name, attr in _SYSTEM_NAMES.items():
        owner = system.cable if name.startswith("cable.") else \
            system.buoy if name.startswith("buoy.") else system
        values[name] = getattr(owner, attr)
    if settings is not None:
        values.update({name: getattr(settings, attr) for name, attr in _SETTINGS_NAMES.items()})
    return values
