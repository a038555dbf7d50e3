"""Third-party 7-DOF arms as :class:`~k1207.SEWArm`: the Franka Emika Panda from ``example-robot-data``.

Install with ``pip install 'k1207[panda]'``. The Panda URDF has two prismatic finger joints
(nq = 9); :func:`panda` locks them at their neutral value (closed), leaving the 7 arm joints.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from numpy.typing import ArrayLike

from .arm import SEWArm
from .sew import SEWAngle

__all__ = ["PANDA_FINGER_JOINTS", "panda", "panda_urdf_path"]

PANDA_FINGER_JOINTS = ("panda_finger_joint1", "panda_finger_joint2")
_PANDA_URDF = "robots/panda_description/urdf/panda.urdf"  # inside example-robot-data's share directory
_INSTALL_HINT = "the Franka Panda model needs example-robot-data: pip install 'k1207[panda]'"


def _share_dir() -> Path:
    """example-robot-data's install prefix ``share`` (the package root of its ``package://`` URIs)."""
    from importlib import metadata

    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError as exc:
        raise ModuleNotFoundError(_INSTALL_HINT) from exc
    share = Path(str(dist.locate_file("cmeel.prefix/share")))  # the PyPI wheel installs under cmeel.prefix
    if not (share / "example-robot-data" / _PANDA_URDF).is_file():
        raise FileNotFoundError(f"example-robot-data is installed but {_PANDA_URDF} is not under {share}")
    return share


def panda_urdf_path() -> Path:
    """Path of ``panda.urdf`` in the installed example-robot-data."""
    return _share_dir() / "example-robot-data" / _PANDA_URDF


def panda(
    *,
    end_effector: str = "panda_hand_tcp",
    vertical: ArrayLike = (0.0, 0.0, 1.0),
    sew: str | SEWAngle = "conventional",
    shoulder: str = "panda_link1",
    elbow: str = "panda_link4",
    wrist: str = "panda_link7",
    **kwargs: Any,
) -> SEWArm:
    """The Franka Panda with fingers locked; S = O(panda_link1), E = O(panda_link4), W = O(panda_link7).

    S lies where axes 1, 2, 3 meet; E on axis 4; W on axis 7, on the hand, so that S and W stay
    fixed during a self-motion (README, "Bring your own arm"). Link frames are panda_link0 … 7.
    """
    return SEWArm.from_urdf(
        panda_urdf_path(),
        shoulder=shoulder,
        elbow=elbow,
        wrist=wrist,
        end_effector=end_effector,
        vertical=vertical,
        sew=sew,
        locked_joints=PANDA_FINGER_JOINTS,
        package_dirs=(_share_dir(),),
        **kwargs,
    )
