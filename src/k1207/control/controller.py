"""ConfigurationController: one resolved-rate step of configuration control on J^A, for a live loop.

The law (prioritised damped least squares, limits) is :mod:`k1207.control.law`. It needs the
arm's kinematics at q — 0T_ee, ψ and J^A = [^0J_ee; J^ψ] (rows [ω; v; ψ̇], ω and v of O_ee in
F_0): for an arm of the compiled core (``arm.compiled``) one compiled call evaluates them with
``k1207.kernels.task_jacobian`` and runs the law; any other arm is evaluated through the public
:class:`~k1207.arm.SEWArm` API and the law is one compiled call.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import joint_vector
from ..exceptions import ElbowAngleUndefined
from ..ik import rigid_transform
from . import law as _law

if TYPE_CHECKING:
    from ..arm import SEWArm

__all__ = ["ConfigurationController", "Step", "check_gain_period"]

Array = NDArray[np.float64]

DEFAULT_GAIN = 800.0  # 1/s: K dt = 0.8 at 1 kHz (stable for K dt < 2)
DEFAULT_EPSILON = 0.01  # σ_min below which damping starts (J^A mixes rad/rad and m/rad; docs/control.md)
DEFAULT_LAMBDA_MAX = 0.01  # λ at σ_min = 0


class Step:
    """What one :meth:`ConfigurationController.step` did at q (read-only views of one output vector).

    ``qdot`` [rad/s] (7,); ``flags`` the bits of :mod:`k1207.control.law` (DAMPED, VELOCITY_LIMIT,
    POSITION_LIMIT, EE_SCALED, PSI_SCALED, PSI_UNDEFINED); ``sigma_min`` = σ_min(J^A(q)) (NaN if ψ
    is undefined), ``sigma_min_ee`` = σ_min(^0J_ee(q)); ``damping_psi``, ``damping_ee`` = λ_ψ², λ_ee²;
    ``psi_gain`` = ‖J^ψ(I − J_ee^# J_ee)‖ (→ 0 at a fold of ψ); ``scale_ee``, ``scale_psi`` the task
    scalings ∈ [0, 1]; errors at q before the step: ``position_error`` [m], ``orientation_error``
    [rad], ``psi_error`` [rad].
    """

    __slots__ = ("_out", "flags")

    def __init__(self, out: Array, flags: int) -> None:
        self._out = out
        self.flags = flags

    def __repr__(self) -> str:
        fields = ", ".join(f"{name}={getattr(self, name):.3g}" for name in INFO_FIELDS)
        return f"Step(qdot={self.qdot.tolist()}, flags={self.flags}, {fields})"

    @property
    def qdot(self) -> Array:
        return self._out[:7]

    @property
    def damped(self) -> bool:
        """The damping was active: σ_min(J^A) or σ_min(J^ee) below ε, or the ψ trust region."""
        return bool(self.flags & _law.DAMPED)

    @property
    def limited(self) -> bool:
        """A joint position or velocity limit bounded q̇."""
        return bool(self.flags & (_law.VELOCITY_LIMIT | _law.POSITION_LIMIT))

    sigma_min = property(lambda self: float(self._out[7 + _law.I_SIGMA]))
    sigma_min_ee = property(lambda self: float(self._out[7 + _law.I_SIGMA_EE]))
    damping_psi = property(lambda self: float(self._out[7 + _law.I_LAMBDA_PSI]))
    damping_ee = property(lambda self: float(self._out[7 + _law.I_LAMBDA_EE]))
    psi_gain = property(lambda self: float(self._out[7 + _law.I_GAIN]))
    scale_ee = property(lambda self: float(self._out[7 + _law.I_SEE]))
    scale_psi = property(lambda self: float(self._out[7 + _law.I_SPSI]))
    position_error = property(lambda self: float(self._out[7 + _law.I_POS]))
    orientation_error = property(lambda self: float(self._out[7 + _law.I_ROT]))
    psi_error = property(lambda self: float(self._out[7 + _law.I_PSI]))


def _positive(value: Any, name: str, unit: str) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a positive number ({unit}), got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a positive number ({unit}), got {value!r}") from exc
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a positive finite number ({unit}), got {value!r}")
    return v


def _gain_vector(gain: Any) -> Array:
    g = np.asarray(gain, dtype=np.float64) if not isinstance(gain, (bool, np.bool_)) else np.array(np.nan)
    if g.ndim == 0:
        g = np.full(7, float(g))
    if g.shape != (7,) or not np.all(np.isfinite(g)) or np.any(g < 0):
        raise ValueError(f"gain must be a non-negative number or 7 of them (1/s, rows [ω; v; ψ̇]), got {gain!r}")
    return np.ascontiguousarray(g)


def _limits(arm: SEWArm) -> tuple[Array, Array, Array]:
    """(q_min, q_max, v_max) of the model; a missing (≤ 0 or NaN) velocity limit becomes +inf."""
    model = arm.model
    lo = np.array(model.lowerPositionLimit, dtype=np.float64)
    hi = np.array(model.upperPositionLimit, dtype=np.float64)
    v = np.array(model.velocityLimit, dtype=np.float64)
    v = np.where(np.isfinite(v) & (v > 0), v, np.inf)
    lo = np.where(np.isnan(lo), -np.inf, lo)
    hi = np.where(np.isnan(hi), np.inf, hi)
    return lo, hi, v


class ConfigurationController:
    """Seraji's configuration control of an SEW arm: end-effector pose and elbow angle ψ as one 7-task.

    ``q̇ = J^A⁻¹ (ẋ_d + K e)`` while σ_min(J^A) and σ_min(J^ee) are ≥ ``epsilon``, computed in the
    task-priority form (end effector first, ψ in its null space) with damped least squares at both
    levels, λ² = λ_max²(1 − (σ/ε)²) below ε: near a fold of ψ the end-effector task is kept and ψ
    gives way (the limit of Seraji and Colbaugh's weighted damped least squares). Joint rates
    respect the model's velocity limits and its position limits (as rate bounds over ``dt``): the
    end-effector part is scaled uniformly, the ψ part first. See :mod:`k1207.control.law`.

    Args:
        arm: any :class:`~k1207.arm.SEWArm`; its ``model`` gives the limits.
        gain: K [1/s], a number or 7 values in the rows [ω; v; ψ̇]; the loop needs K dt < 2
            (K dt = 1: the error of one step is removed in the next).
        epsilon: σ_min threshold of the damping schedule (J^A mixes rad/rad and m/rad).
        lambda_max: damping λ at σ_min(J^A) = 0.
        limits: False ignores the joint limits (for comparisons).

    A controller keeps state between calls (the Jacobi warm starts and the trust region of the ψ
    damping): use one per control loop, not shared between threads, and :meth:`reset` it between
    unrelated trajectories.
    """

    def __init__(
        self,
        arm: SEWArm,
        gain: Any = DEFAULT_GAIN,
        epsilon: float = DEFAULT_EPSILON,
        lambda_max: float = DEFAULT_LAMBDA_MAX,
        limits: bool = True,
    ) -> None:
        self.arm = arm
        self.gain = _gain_vector(gain)
        self.epsilon = _positive(epsilon, "epsilon", "σ_min(J^A) threshold")
        self.lambda_max = _positive(lambda_max, "lambda_max", "damping at σ_min = 0")
        lo, hi, v = _limits(arm)
        if not limits:
            lo, hi, v = np.full(7, -np.inf), np.full(7, np.inf), np.full(7, np.inf)
        self.q_min, self.q_max, self.v_max = lo, hi, v
        self.parameters = _law.pack(self.gain, lo, hi, v, self.epsilon, self.lambda_max)
        self._state = _law.initial_state()  # Jacobi warm starts: right singular vectors of the last step
        self._gain_max = float(np.max(self.gain))
        compiled = getattr(arm, "compiled", None)
        self._chain = None if compiled is None else np.ascontiguousarray(compiled.chain, dtype=np.float64)
        self._sew = None if compiled is None else np.ascontiguousarray(compiled.sew, dtype=np.float64)
        self._step1 = _law.step1

    def __repr__(self) -> str:
        return (
            f"ConfigurationController({self.arm!r}, gain={self.gain.tolist()}, epsilon={self.epsilon}, "
            f"lambda_max={self.lambda_max})"
        )

    def reset(self) -> None:
        """Forget the warm start (call between unrelated trajectories; results do not depend on it)."""
        self._state = _law.initial_state()

    def kinematics(self, q: Array) -> tuple[Array, float, Array]:
        """(0T_ee, ψ, J^A) at q; ψ NaN and J^A's last row NaN where ψ is undefined."""
        arm = self.arm
        T = arm.fk(q)
        try:
            JA = arm.augmented_jacobian(q)
            psi = float(arm.elbow_angle(q))
        except ElbowAngleUndefined:
            JA = np.vstack((arm.jacobian(q), np.full(7, np.nan)))
            psi = math.nan
        return np.ascontiguousarray(T), psi, np.ascontiguousarray(JA)

    def step(
        self,
        q: ArrayLike,
        T_d: ArrayLike,
        psi_d: float,
        twist_d: ArrayLike | None = None,
        psidot_d: float = 0.0,
        dt: float = 1e-3,
    ) -> Step:
        """Joint rates at q towards (T_d, ψ_d) with feedforward twist_d = [ω_d; v_d] (F_0, at O_ee) and ψ̇_d.

        ``dt`` [s] is the period of the loop: the position limits bound q̇ by (q_max − q)/dt and
        (q_min − q)/dt. Integrate with q ← q + dt q̇ (or send q̇ to a velocity interface).
        """
        out = np.empty(_law.OUT_SIZE)
        if (
            self._chain is not None
            and q.__class__ is np.ndarray
            and T_d.__class__ is np.ndarray
            and (twist_d is None or twist_d.__class__ is np.ndarray)
            and psi_d.__class__ is float
            and psidot_d.__class__ is float
            and dt.__class__ is float
            and 0.0 < dt * self._gain_max < 2.0
        ):  # the hot path: the kernel checks q's and T_d's values; anything else goes the slow way
            try:
                flags = self._step1(
                    self._chain, self._sew, q, T_d, psi_d, _ZERO6 if twist_d is None else twist_d, psidot_d, dt,
                    self.parameters, self._state, out,
                )  # fmt: skip
            except TypeError:  # not float64 C-contiguous of the right rank
                flags = None
            if flags is not None and flags >= 0:
                return Step(out, flags)
        return self._step_checked(q, T_d, psi_d, twist_d, psidot_d, dt, out)

    def _step_checked(self, q: Any, T_d: Any, psi_d: Any, twist_d: Any, psidot_d: Any, dt: Any, out: Array) -> Step:
        """:meth:`step` with every argument validated (clear errors), then the same law."""
        q = np.ascontiguousarray(joint_vector(q, 7))
        Td = _target(T_d)
        tw = np.zeros(6) if twist_d is None else np.ascontiguousarray(twist_d, dtype=np.float64)
        if tw.shape != (6,) or not np.all(np.isfinite(tw)):
            raise ValueError(f"twist_d must be 6 finite numbers [ω_d (rad/s); v_d (m/s)], got {twist_d!r}")
        psi_d = _finite(psi_d, "psi_d", "rad")
        psidot_d = _finite(psidot_d, "psidot_d", "rad/s")
        dt = _positive(dt, "dt", "seconds")
        check_gain_period(self.gain, dt)
        if self._chain is not None:
            flags = self._step1(
                self._chain, self._sew, q, Td, psi_d, tw, psidot_d, dt, self.parameters, self._state, out
            )
        else:
            T, psi, JA = self.kinematics(q)
            flags = _law.law1(q, T, psi, JA, Td, psi_d, tw, psidot_d, dt, self.parameters, self._state, out)
        if flags < 0:  # cannot happen after the checks above; kept as a guard
            raise ValueError(f"the control law refused its input (code {flags})")
        return Step(out, int(flags))


_ZERO6 = np.zeros(6)


def check_gain_period(gain: Array, dt: float) -> None:
    """Raise unless K dt < 2 for every row (the discrete loop e ← (1 − K dt) e is stable only then)."""
    worst = float(np.max(gain)) * dt
    if not worst < 2.0:
        raise ValueError(
            f"gain × dt = {worst:g} >= 2 makes the loop unstable: lower the gain (1/s) or the period dt (s)"
        )


def _target(T_d: Any) -> Array:
    """T_d checked by :func:`k1207.ik.rigid_transform` (raises ValueError naming what is wrong)."""
    return rigid_transform(T_d, "T_d")


INFO_FIELDS = {
    "sigma_min": _law.I_SIGMA,
    "sigma_min_ee": _law.I_SIGMA_EE,
    "damping_psi": _law.I_LAMBDA_PSI,
    "damping_ee": _law.I_LAMBDA_EE,
    "psi_gain": _law.I_GAIN,
    "scale_ee": _law.I_SEE,
    "scale_psi": _law.I_SPSI,
    "position_error": _law.I_POS,
    "orientation_error": _law.I_ROT,
    "psi_error": _law.I_PSI,
}


def _finite(value: Any, name: str, unit: str) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a real number ({unit}), got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real number ({unit}), got {value!r}") from exc
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite ({unit}), got {value!r}")
    return v
