"""K1207: the Robotics Research K-1207 as an :class:`~k1207.arm.SEWArm` built from Table 1."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .arm import Array
from .dh import dh_table
from .elbow import ElbowTolerances
from .fast_arm import FastArmMixin
from .sew import SEWAngle
from .urdf import urdf_text

__all__ = ["K1207"]

LINK_FRAMES = tuple(f"link_{i}" for i in range(8))


BACKENDS = ("fast", "pinocchio")


class K1207(FastArmMixin):
    """The K-1207 (or its zero-offset arm) with S = O_1, E = O_4, W = O_7 and end effector F_7.

    ``point`` and ``frame`` arguments are link indices 0 … 7: ``link_i`` is the D-H frame F_i.
    ``backend="fast"`` (default) evaluates with the compiled kernels of :mod:`k1207.fast`;
    ``"pinocchio"`` with Pinocchio, the reference. ``model``/``data`` are Pinocchio's either way.
    ``sew="stereographic"`` swaps the paper's ψ for the stereographic SEW angle (:mod:`k1207.sew`);
    the kernels compute eq. 6 only, so such an arm evaluates with Pinocchio (``backend`` says so).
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
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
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
        )
        if backend == "fast" and self.sew.name == "conventional":  # the kernels compute eq. 6's ψ only
            self._use_fast(dh_table(self.zero_offset))

    def link_transforms(self, q: ArrayLike) -> Array:
        """^0T_0 … ^0T_7, (8, 4, 4) or (N, 8, 4, 4)."""
        return super().link_transforms(q)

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
