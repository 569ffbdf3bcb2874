"""tethermodel: pitch dynamics of a dual-probe tethered system.

Implements the Engineering Note "Dynamics of a Dual-Probe Tethered System" and a
consistent model beside it; see docs/model.md.
"""

from .eom import MODELS
from .params import Params
from .simulate import IntegrationError, SimResult, dumbbell, simulate, strobe

__all__ = ["MODELS", "Params", "IntegrationError", "SimResult", "dumbbell", "simulate",
           "strobe"]
