"""Pure physics core of cable_buoy_ros: no ROS, no I/O.

Equilibrium of a subsurface buoy holding a cable taut in a uniform current,
its in-plane and out-of-plane natural frequencies (the paper's taut model,
a variable-tension model and the full 3-D linearisation with drag stiffness
and damping) and a vortex-shedding screen.  Equation
numbers refer to "Linear vibration characteristics of cable–buoy systems".
"""

from .analysis import Analysis, Sweep, analyze, analyze_batch, check_current, sweep_currents
from .equilibrium import (MAX_CURRENT_SPEED, ClosedFormComparison, Equilibrium,
                          closed_form_equilibrium, compare_closed_form, solve_equilibrium)
from .full import (FULL_MODE_COUNT, FullModes, full_modes, linearised_matrices, match_modes,
                   modal_assurance, track_modes)
from .modes import (InPlaneRoots, ModalParameters, in_plane_brackets, in_plane_characteristic,
                    in_plane_eigenvalues, in_plane_mode_shape, modal_parameters,
                    out_of_plane_characteristic, out_of_plane_eigenvalues, out_of_plane_mode_shape)
from .parameters import (MAX_MASS_RATIO, MAX_STRAIN, MODELS, PARAMETER_SPECS,
                         TABLE1_BUOY_VOLUME, AnalysisSettings, BuoyParameters, CableParameters,
                         InfeasibleSystemError, ParameterError, ParameterSpec, SystemParameters,
                         settings_from_mapping, system_from_mapping, to_mapping)
from .speed_table import PIECE_AFTER, SpeedTable, TableOnDemand
from .variable_tension import default_basis_size, variable_tension_eigenvalues
from .viv import (CLASSIFICATIONS, DIRECTIONS, ModeFrequencies, SheddingAssessment,
                  SheddingSource, required_frequency, screen_vortex_shedding, screen_windows,
                  shedding_excitations)

__all__ = [
    "Analysis", "Sweep", "analyze", "analyze_batch", "check_current", "sweep_currents",
    "MAX_CURRENT_SPEED", "ClosedFormComparison", "Equilibrium", "closed_form_equilibrium",
    "compare_closed_form", "solve_equilibrium",
    "FULL_MODE_COUNT", "FullModes", "full_modes", "linearised_matrices", "match_modes",
    "modal_assurance", "track_modes",
    "InPlaneRoots", "ModalParameters", "in_plane_brackets", "in_plane_characteristic",
    "in_plane_eigenvalues", "in_plane_mode_shape", "modal_parameters",
    "out_of_plane_characteristic", "out_of_plane_eigenvalues", "out_of_plane_mode_shape",
    "MAX_MASS_RATIO", "MAX_STRAIN", "MODELS", "PARAMETER_SPECS", "TABLE1_BUOY_VOLUME",
    "AnalysisSettings",
    "BuoyParameters", "CableParameters", "InfeasibleSystemError", "ParameterError",
    "ParameterSpec", "SystemParameters", "settings_from_mapping", "system_from_mapping", "to_mapping",
    "PIECE_AFTER", "SpeedTable", "TableOnDemand", "default_basis_size",
    "variable_tension_eigenvalues",
    "CLASSIFICATIONS", "DIRECTIONS", "ModeFrequencies", "SheddingAssessment", "SheddingSource",
    "required_frequency", "screen_vortex_shedding", "screen_windows", "shedding_excitations",
]
