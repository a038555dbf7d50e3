"""K1207: the Robotics Research K-1207 as an :class:`~k1207.arm.SEWArm` built from Table 1."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .arm import Array, SEWArm
from .sew import SEWAngle
from .sew.base import ElbowTolerances
from .urdf import urdf_text

__all__ = ["BACKENDS", "K1207", "LINK_FRAMES"]

LINK_FRAMES = tuple(f"link_{i}" for i in range(8))
BACKENDS = {"fast": "compiled", "pinocchio": "pinocchio"}  # backend name → evaluator (k1207.evaluators)


class K1207(SEWArm):
    """The K-1207 (or its zero-offset arm) with S = O_1, E = O_4, W = O_7 and end effector F_7.

    ``point`` and ``frame`` arguments are link indices 0 … 7: ``link_i`` is the D-H frame F_i.
    ``backend="fast"`` (default) evaluates with the compiled kernels (k1207.kernels);
    ``"pinocchio"`` with Pinocchio, the reference. ``sew`` chooses the SEW angle (k1207.sew);
    both conventions are compiled.
    """

    def __init__(
        self,
        zero_offset: bool = False,
        vertical: ArrayLike = (0.0, 0.0, 1.0),
        tolerances: ElbowTolerances = ElbowTolerances(),
        backend: str = "fast",
        sew: str | SEWAngle = "conventional",
    ) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {tuple(BACKENDS)}, got {backend!r}")
        if not (isinstance(zero_offset, (bool, np.bool_)) or (isinstance(zero_offset, int) and zero_offset in (0, 1))):
            raise ValueError(f"zero_offset must be True or False, got {zero_offset!r}")
        self.zero_offset = bool(zero_offset)
        self.urdf = urdf_text(self.zero_offset)
        super().__init__(
            pin.buildModelFromXML(self.urdf),
            shoulder="link_1",
            elbow="link_4",
            wrist="link_7",
            end_effector="link_7",
            vertical=vertical,
            link_frames=LINK_FRAMES,
            tolerances=tolerances,
            sew=sew,
            evaluator=BACKENDS[backend],
        )

    def jacobian(self, q: ArrayLike, point: int | str | None = 7, frame: int | str | None = 0) -> Array:
        """^rJ_a with a = ``point``, r = ``frame`` ∈ 0 … 7; rows [ω; v] (eq. 7; Pinocchio uses [v; ω]).

        ^0J_0 and ^3J_3 give the velocity of an end-effector-fixed frame instantaneously at O_0 or
        O_3, not of link 0 or 3. Shape (6, 7) or (N, 6, 7).
        """
        return super().jacobian(q, point, frame)

    def __repr__(self) -> str:
        sew = "" if self.sew.name == "conventional" else f", sew={self.sew!r}"
        return (
            f"K1207(zero_offset={self.zero_offset}, vertical={tuple(self.vertical.tolist())}, "
            f"backend={self.backend!r}{sew})"
        )
