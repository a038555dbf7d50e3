"""Redundancy resolution with the augmented Jacobian: IK for (0T7, ψ), self-motion, singularities.

Everything takes an :class:`~k1207.arm.SEWArm` and uses only its public API plus the joint limits
of ``arm.model``, so it serves the K-1207 and any other SEW arm. The package is a client of the
arm: no module here imports :mod:`k1207.arm` at run time (only for type hints).

Modules, one concept each:

* :mod:`.task` — the task error e = [log(R_t Rᵀ); p_t − p; wrap(ψ_t − ψ)], target checks, shared geometry;
* :mod:`.limits` — joint limits as IK uses them (wrapped or clamped joints, seeds);
* :mod:`.reach` — rigorous reach bounds (:func:`reach_bound`, :func:`reach_interval`);
* :mod:`.solve` — :func:`solve_ik` (the Python solver: the reference and the fallback) and :class:`IKResult`;
* :mod:`.compiled` — the compiled Newton/LM loop on J^A (numba, over k1207.kernels);
* :mod:`.native` — :func:`solve` / :func:`solve_batch` (what ``arm.ik`` calls): the compiled loop,
  seed table and fast failure for arms with ``arm.compiled``, else :func:`solve_ik`;
* :mod:`.continuation` — :func:`self_motion` and the arc-length walk the solver uses;
* :mod:`.singularity` — :func:`singularities` and :class:`SingularityReport`;
* :mod:`.sweep` — :func:`sweep_self_motion` and :class:`SelfMotionSweep`.
"""

from __future__ import annotations

from .continuation import branch_flips, scan, self_motion
from .limits import JointLimits
from .native import IKBatchResult, solve, solve_batch
from .reach import reach_bound, reach_interval
from .singularity import SingularityReport, singularities
from .solve import IKResult, solve_ik
from .sweep import SelfMotionSweep, sweep_self_motion
from .task import rigid_transform, task_error

__all__ = [
    "IKBatchResult",
    "IKResult",
    "SelfMotionSweep",
    "SingularityReport",
    "reach_bound",
    "reach_interval",
    "rigid_transform",
    "self_motion",
    "singularities",
    "solve",
    "solve_batch",
    "solve_ik",
    "sweep_self_motion",
    "task_error",
]

# Former private names of the single-module k1207.ik, kept for existing callers (tests).
_branch_flips = branch_flips
_Limits = JointLimits
_scan = scan
