"""Every solution of a pose: whole self-motion loops, every configuration of (0T_ee, ψ), ψ ranges.

* :mod:`.loops` — :func:`self_motion_loops` and :class:`SelfMotionLoop` (global (q2, q6) search, loops traced whole);
* :mod:`.every` — :func:`ik_all`: every configuration of (T, ψ) inside the joint limits;
* :mod:`.intervals` — :func:`psi_intervals`: every ψ reachable at T inside the joint limits;
* :mod:`.maps` — :func:`count_map`, :func:`feasible_fraction_map`, :func:`psi_intervals_batch`: batch
  forms over many poses (both cores) for maps of solution counts and of the feasible ψ fraction;
* ``_search``, ``_trace`` — the compiled grid search and loop tracer.
"""

from __future__ import annotations

from ..ik import native as _native
from .every import complete_ik, ik_all, search_is_cheap, takes_arm
from .intervals import psi_intervals
from .loops import SelfMotionLoop, self_motion_loops
from .maps import count_map, feasible_fraction_map, psi_intervals_batch

if not _native.COMPLETE_SEARCH:  # arm.ik asks the every-solution search when its compiled starts fail
    _native.COMPLETE_SEARCH.append((complete_ik, takes_arm, search_is_cheap))

__all__ = [
    "SelfMotionLoop",
    "count_map",
    "feasible_fraction_map",
    "ik_all",
    "psi_intervals",
    "psi_intervals_batch",
    "self_motion_loops",
]
