"""Chain evaluators: how an arm turns q into poses, Jacobians, ψ and J^ψ.

* :class:`~k1207.evaluators.compiled.CompiledEvaluator`: the compiled kernels (any chain of 7
  revolute joints); the default.
* :class:`~k1207.evaluators.pinocchio.PinocchioEvaluator`: Pinocchio, the reference, and the
  fallback for any other 7-DOF model (a prismatic joint, joints not in one chain).

Adding an evaluator: a module here implementing :class:`~k1207.evaluators.base.Evaluator`, and
its name in :func:`make_evaluator`.
"""

from __future__ import annotations

import logging

import pinocchio as pin

from ..exceptions import ModelNotSupported
from ..sew import SEWAngle
from ..sew.base import ElbowTolerances
from .base import ArmState, Evaluator, FrameSet
from .pinocchio import PinocchioEvaluator

__all__ = ["EVALUATORS", "ArmState", "Evaluator", "FrameSet", "PinocchioEvaluator", "make_evaluator"]

EVALUATORS = ("auto", "compiled", "pinocchio")
logger = logging.getLogger("k1207")


def make_evaluator(
    model: pin.Model, frames: FrameSet, sew: SEWAngle, tolerances: ElbowTolerances, evaluator: str = "auto"
) -> Evaluator:
    """The evaluator named ``evaluator``: ``"auto"`` (compiled when the kernels take the model,
    else Pinocchio, logged at INFO with the reason), ``"compiled"`` (raises ModelNotSupported if
    they cannot) or ``"pinocchio"``."""
    if evaluator not in EVALUATORS:
        raise ValueError(f"evaluator must be one of {EVALUATORS}, got {evaluator!r}")
    if evaluator == "pinocchio":
        return PinocchioEvaluator(model, frames, sew, tolerances)
    from .compiled import CompiledEvaluator

    try:
        return CompiledEvaluator(model, frames, sew, tolerances)
    except ModelNotSupported as exc:
        if evaluator == "compiled":
            raise
        logger.info("evaluating %s through Pinocchio: %s", model.name or "the model", exc)
        return PinocchioEvaluator(model, frames, sew, tolerances)
