"""tethermodel: pitch dynamics of a dual-probe tethered system.

Implements the Engineering Note "Dynamics of a Dual-Probe Tethered System" and a
consistent model beside it; see docs/model.md.
"""

from . import lumped, models
from .asymptotics import APPROXIMATIONS, approximation, approximation_error, ratio_eq11
from .budget import DragBudget, drag_budget
from .claims import claims
from .feasibility import Feasibility, feasibility
from .linear import Modes, modes, modes_approx, resonance_eps_L
from .maps import bifurcation, history, parameter_map
from .mission import Mission
from .models import MODELS, NONLINEAR_MODELS
from .params import Params
from .selection import Requirements, design
from .simulate import IntegrationError, SimResult, dumbbell, simulate, strobe
from .steady import (
    lowest_probe_altitude,
    steady_pitch,
    steady_pitch_small,
    steady_ratio,
    steady_table,
)
from .studies import study
from .uncertainty import MonteCarlo, Sensitivities, monte_carlo, sensitivities

__all__ = ["APPROXIMATIONS", "DragBudget", "Feasibility", "IntegrationError", "MODELS", "Mission",
           "NONLINEAR_MODELS", "Modes", "MonteCarlo", "Params", "Requirements", "Sensitivities",
           "SimResult",
           "approximation", "approximation_error", "bifurcation", "claims", "design",
           "drag_budget", "dumbbell", "feasibility", "history", "lowest_probe_altitude", "lumped",
           "models", "modes", "modes_approx", "monte_carlo", "parameter_map", "ratio_eq11",
           "resonance_eps_L", "sensitivities", "simulate", "steady_pitch",
           "steady_pitch_small", "steady_ratio", "steady_table", "strobe", "study"]
