"""Configuration control (Seraji): track an end-effector path and an elbow-angle profile with J^A.

- :mod:`~k1207.control.law`: the compiled law (task error, σ_min(J^A), weighted damped least
  squares after Seraji and Colbaugh 1990, joint limits).
- :mod:`~k1207.control.controller`: :class:`ConfigurationController` with ``step`` for a live loop.
- :mod:`~k1207.control.trajectories`: lines, circles (orientation on SO(3)), ψ profiles, with
  exact feedforward velocities.
- :mod:`~k1207.control.track`: :func:`track` over a whole sampled trajectory.

Twists and Jacobian rows are [ω; v] (F_0, velocity point O_ee), the paper's order.
"""

from __future__ import annotations

from .controller import ConfigurationController, Step
from .law import DAMPED, EE_SCALED, POSITION_LIMIT, PSI_SCALED, PSI_UNDEFINED, VELOCITY_LIMIT
from .track import TrackResult, feedforward, track
from .trajectories import Circle, Line, PsiProfile, hold, ramp, sinusoid

__all__ = [
    "DAMPED",
    "EE_SCALED",
    "POSITION_LIMIT",
    "PSI_SCALED",
    "PSI_UNDEFINED",
    "VELOCITY_LIMIT",
    "Circle",
    "ConfigurationController",
    "Line",
    "PsiProfile",
    "Step",
    "TrackResult",
    "feedforward",
    "hold",
    "ramp",
    "sinusoid",
    "track",
]
