"""track: run configuration control over a whole sampled trajectory (Euler integration q ← q + dt q̇)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import joint_vector
from ..angles import wrap_angles
from ..ik.task import RIGID_TOL, rigid_transform
from . import law as _law
from .controller import INFO_FIELDS, ConfigurationController, check_gain_period
from .trajectories import so3_log

if TYPE_CHECKING:
    from ..arm import SEWArm

__all__ = ["TrackResult", "feedforward", "track"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TrackResult:
    """A tracked trajectory, one row per sample k (errors at q[k] against the sample k, before its step).

    ``q`` (N, 7) [rad]; ``qdot`` (N, 7) [rad/s] commanded at sample k (q[k+1] = q[k] + dt_k qdot[k]);
    ``psi`` (N,) = ψ(q[k]) and ``psi_d`` (N,) the samples [rad];
    ``pose_error`` (N,) = max(position [m], orientation [rad]); ``position_error``,
    ``orientation_error``, ``psi_error`` (N,) [m, rad, rad]; ``sigma_min`` (N,) = σ_min(J^A(q[k]));
    ``flags`` (N,) the step bits of :mod:`k1207.control.law`; the other per-step quantities of
    :class:`~k1207.control.Step` (``sigma_min_ee``, ``damping_psi``, ``damping_ee``, ``psi_gain``,
    ``scale_ee``, ``scale_psi``) as (N,) arrays.
    """

    t: Array
    q: Array
    qdot: Array
    psi: Array
    psi_d: Array
    pose_error: Array
    position_error: Array
    orientation_error: Array
    psi_error: Array
    sigma_min: Array
    flags: NDArray[np.int64]
    sigma_min_ee: Array
    damping_psi: Array
    damping_ee: Array
    psi_gain: Array
    scale_ee: Array
    scale_psi: Array

    @property
    def damping_active(self) -> NDArray[np.bool_]:
        """Per sample: the damping was on (σ_min(J^A) or σ_min(J^ee) below ε)."""
        return (self.flags & _law.DAMPED) != 0

    @property
    def limit_active(self) -> NDArray[np.bool_]:
        """Per sample: a joint position or velocity limit bounded q̇."""
        return (self.flags & (_law.VELOCITY_LIMIT | _law.POSITION_LIMIT)) != 0

    def summary(self) -> dict[str, Any]:
        """Maxima of the errors, minimum σ_min and how many samples had damping / limits active."""
        return {
            "samples": len(self.t),
            "max_pose_error": float(np.nanmax(self.pose_error)),
            "max_position_error_m": float(np.nanmax(self.position_error)),
            "max_orientation_error_rad": float(np.nanmax(self.orientation_error)),
            "max_psi_error_rad": float(np.nanmax(self.psi_error)),
            "min_sigma_min": float(np.nanmin(self.sigma_min)),
            "damped_samples": int(self.damping_active.sum()),
            "limited_samples": int(self.limit_active.sum()),
        }


def _samples(t: ArrayLike, T_d: ArrayLike, psi_d: ArrayLike) -> tuple[Array, Array, Array]:
    t = np.asarray(t, dtype=np.float64)
    if t.ndim != 1 or len(t) < 2 or not np.all(np.isfinite(t)):
        raise ValueError(f"t must be a finite 1-D array of at least 2 times in seconds, got shape {t.shape}")
    if np.any(np.diff(t) <= 0):
        raise ValueError("t must be strictly increasing")
    T = np.asarray(T_d, dtype=np.float64)
    if T.shape != (len(t), 4, 4):
        raise ValueError(f"T_d must have shape (N, 4, 4) = ({len(t)}, 4, 4) for N = len(t), got {T.shape}")
    T = _rigid_batch(T)
    psi = np.asarray(psi_d, dtype=np.float64)
    if psi.shape != t.shape or not np.all(np.isfinite(psi)):
        raise ValueError(f"psi_d must be {len(t)} finite elbow angles in radians (one per time), got {psi.shape}")
    return t, T, psi


def _rigid_batch(T: Array) -> Array:
    """Every T[k] checked as :func:`k1207.ik.rigid_transform` does, its rotation projected onto SO(3)."""
    R = T[:, :3, :3]
    finite = np.all(np.isfinite(T), axis=(1, 2))
    bottom = np.max(np.abs(T[:, 3] - (0.0, 0.0, 0.0, 1.0)), axis=1) <= RIGID_TOL
    ortho = np.max(np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)), axis=(1, 2)) <= RIGID_TOL  # NaN: False
    good = finite & bottom & ortho & (np.abs(np.linalg.det(np.where(finite[:, None, None], R, 0.0)) - 1.0) <= RIGID_TOL)
    if not np.all(good):
        k = int(np.flatnonzero(~good)[0])
        rigid_transform(T[k], f"T_d[{k}]")  # raises with the reason
    # the polar factor by one Newton–Schulz step R (3I − RᵀR)/2: for ‖RᵀR − I‖ ≤ RIGID_TOL = 1e-9 its
    # error is O(1e-18), below rounding, so this is rigid_transform's projection (an SVD) to rounding
    RtR = np.swapaxes(R, 1, 2) @ R
    out = np.zeros_like(T)
    out[:, :3, :3], out[:, :3, 3], out[:, 3, 3] = R @ (1.5 * np.eye(3) - 0.5 * RtR), T[:, :3, 3], 1.0
    return out


def feedforward(t: ArrayLike, T_d: ArrayLike, psi_d: ArrayLike) -> tuple[Array, Array]:
    """Feedforward from samples: twist_k = [log(R_{k+1} R_kᵀ); p_{k+1} − p_k] / (t_{k+1} − t_k) and
    ψ̇_k = wrap(ψ_{k+1} − ψ_k) / (t_{k+1} − t_k); the last sample repeats the one before.

    This is the constant twist that carries sample k to sample k+1 in one period (rows [ω; v], F_0),
    the rate an Euler step needs; (N, 6) and (N,).
    """
    return _feedforward(*_samples(t, T_d, psi_d))


def _feedforward(t: Array, T: Array, psi: Array) -> tuple[Array, Array]:
    dt = np.diff(t)
    omega = so3_log(T[1:, :3, :3] @ np.swapaxes(T[:-1, :3, :3], 1, 2)) / dt[:, None]
    v = np.diff(T[:, :3, 3], axis=0) / dt[:, None]
    dpsi = wrap_angles(np.diff(psi))
    twist = np.vstack((np.hstack((omega, v)), np.zeros((1, 6))))
    twist[-1] = twist[-2]
    psidot = np.append(dpsi / dt, dpsi[-1] / dt[-1])
    return twist, psidot


def track(
    arm: SEWArm,
    q0: ArrayLike,
    t: ArrayLike,
    T_d: ArrayLike,
    psi_d: ArrayLike,
    twist_d: ArrayLike | None = None,
    psidot_d: ArrayLike | None = None,
    controller: ConfigurationController | None = None,
    **options: Any,
) -> TrackResult:
    """Configuration control from q0 along the samples (t (N,), T_d (N, 4, 4), ψ_d (N,)).

    The feedforward is :func:`feedforward` of the samples unless ``twist_d`` (N, 6) = [ω; v] and
    ``psidot_d`` (N,) are given. ``controller`` (or ``options`` for a new
    :class:`ConfigurationController`: gain, epsilon, lambda_max, limits) sets the law. Each period
    q[k+1] = q[k] + (t[k+1] − t[k]) · q̇[k]; the last row's q̇ is computed with the last period.
    """
    q = np.array(joint_vector(q0, 7, name="q0"))
    t, T, psi = _samples(t, T_d, psi_d)
    if twist_d is None or psidot_d is None:
        if twist_d is not None or psidot_d is not None:
            raise ValueError("give both twist_d and psidot_d, or neither (then both come from the samples)")
        tw, pd = _feedforward(t, T, psi)
    else:
        tw = np.asarray(twist_d, dtype=np.float64)
        pd = np.asarray(psidot_d, dtype=np.float64)
        if tw.shape != (len(t), 6) or pd.shape != t.shape or not (np.all(np.isfinite(tw)) and np.all(np.isfinite(pd))):
            raise ValueError(f"twist_d must be finite ({len(t)}, 6) [ω; v] and psidot_d finite ({len(t)},)")
    if controller is None:
        controller = ConfigurationController(arm, **options)
    elif options:
        raise ValueError(f"options {sorted(options)} go to a new controller; do not combine them with controller=")
    if controller.arm is not arm:
        raise ValueError("controller was built for another arm")
    controller.reset()
    n = len(t)
    dts = np.append(np.diff(t), t[-1] - t[-2])
    check_gain_period(controller.gain, float(np.max(dts)))
    Q = np.empty((n, 7))
    out = np.empty((n, _law.OUT_SIZE))
    flags = np.empty(n, dtype=np.int64)
    psi_q = np.empty(n)
    tw, pd = np.ascontiguousarray(tw), np.ascontiguousarray(pd)
    prm, state = controller.parameters, controller._state
    if controller._chain is not None:  # the whole loop in one compiled call
        bad = _law.track1(controller._chain, controller._sew, q, T, psi, tw, pd, dts, prm, state, Q, out, psi_q, flags)
        if bad >= 0:
            joint_vector(Q[bad] + dts[bad - 1] * out[bad - 1, :7], 7, name=f"q at step {bad}")  # raises
    else:
        law1, kinematics = _law.law1, controller.kinematics
        for k in range(n):
            Q[k] = q
            Tq, psi_q[k], JA = kinematics(q)
            flags[k] = law1(q, Tq, psi_q[k], JA, T[k], psi[k], tw[k], pd[k], dts[k], prm, state, out[k])
            q = q + dts[k] * out[k, :7]
    return _result(t, Q, out, flags, psi_q, psi)


def _result(t: Array, Q: Array, out: Array, flags: NDArray[np.int64], psi: Array, psi_d: Array) -> TrackResult:
    info = out[:, 7:]
    fields = {name: info[:, index].copy() for name, index in INFO_FIELDS.items()}
    return TrackResult(
        t=t,
        q=Q,
        qdot=out[:, :7].copy(),
        psi=psi,
        psi_d=psi_d,
        pose_error=np.maximum(fields["position_error"], fields["orientation_error"]),
        flags=flags,
        **fields,
    )
