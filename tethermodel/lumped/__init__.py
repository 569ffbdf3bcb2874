"""A lumped-mass tether in 3-D: mass, elasticity, slack, drag and rotating air (docs/lumped.md).

The Note's idealisations released (issue 17): each link is split into ``beads`` point masses
joined by elastic segments that carry no compression; the orbiter follows its Kepler orbit;
every body feels exact inverse-square gravity, and (optionally) drag from the same atmosphere
tables as the rigid models, in a wind that may include the air rotating with the Earth.

Inside, everything is dimensionless (docs/lumped.md Sec. 1): lengths in L1, time in
tau = sqrt(p^3 / mu), masses in m1, in the orbiter's rotating frame (x radial up, y
along-track, z along the orbit normal). :func:`simulate` converts to SI at the edge.

The package along its concerns: :mod:`.discretise` (building a chain, the orbit record),
:mod:`.physics` (the compiled forces and their tangent), :mod:`.solver` (the
block-tridiagonal solve), :mod:`.stepper` (the implicit step, the statics), :mod:`.results`
(SI outputs), :mod:`.run` (starts, :func:`simulate` and :func:`resume`), :mod:`.modes`,
:mod:`.figures`.
The study beside the rigid models is :func:`tethermodel.release.release`.

Integrator (docs/lumped.md Sec. 4): the trapezoidal rule for second-order systems
(Newmark's average acceleration), implicit, A-stable and time-symmetric, solved by Newton's
method with the block-tridiagonal tangent of the chain (3 x 3 blocks, one per body). The
segments' axial modes are 10^3-10^5 times faster than the orbit; an explicit method would be
held to their period, this one steps at a fixed fraction of the orbit.
"""

from __future__ import annotations

from ..mission import Mission
from .discretise import (
    BEADS,
    GRADING,
    MAX_BEADS,
    MAX_GRADING,
    OMEGA_EARTH,
    Chain,
    ChainRefused,
    build,
    chain,
)
from .figures import (
    ROLL_INCLINATIONS,
    RUN_FIGURES,
    SteadyFigures,
    forced_roll,
    larger_change,
    neighbours,
    roll_closed_form,
    run_figures,
    run_resolution,
    steady_figures,
)
from .modes import ChainModes, modes
from .results import Continuation, LumpedResult, jacobi
from .run import (
    DRAG_INERTIA_LIMIT,
    POINTS_PER_ORBIT,
    STEPS_PER_ORBIT,
    drag_inertia_ratio,
    integrate,
    resume,
    simulate,
    steady_state,
    steps_for_drag,
    straight,
)
from .stepper import NEWTON_TOL

__all__ = ["BEADS", "DRAG_INERTIA_LIMIT", "GRADING", "MAX_BEADS", "MAX_GRADING", "NEWTON_TOL",
           "OMEGA_EARTH", "POINTS_PER_ORBIT", "ROLL_INCLINATIONS", "RUN_FIGURES",
           "STEPS_PER_ORBIT", "Chain", "ChainModes", "ChainRefused", "Continuation",
           "LumpedResult", "SteadyFigures", "build", "chain", "drag_inertia_ratio",
           "forced_roll", "integrate", "jacobi", "larger_change", "modes", "neighbours",
           "resume", "roll_closed_form", "run_figures", "run_resolution", "simulate",
           "steady_figures", "steady_state", "steps_for_drag", "straight", "warm"]


def warm() -> None:
    """Compile (or load from the disk cache) the chain's kernels: the static equilibrium,
    the implicit step (a few steps of the default mission with drag; the kernels take
    drag's coefficients as arrays, so a run without drag uses the same ones) and the
    linearisation of :func:`modes`."""
    simulate(Mission(), 10 / STEPS_PER_ORBIT)
    modes(Mission())
