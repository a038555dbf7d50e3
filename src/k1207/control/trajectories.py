"""Desired paths for configuration control: end-effector lines and circles, elbow-angle profiles.

Every pose trajectory maps times t (N,) [s] to poses T (N, 4, 4) in F_0 and their exact
feedforward twists (N, 6) = [ω; v] (ω in F_0, v of O_ee in F_0: the rows of ^0J_ee). Orientation
is interpolated on SO(3) by the exponential map: R(s) = exp(s φ̃) R_0 with φ = log(R_1 R_0ᵀ), so
ω = ṡ φ (constant axis, the geodesic: the same path as quaternion slerp). Every ψ profile maps t
to (ψ, ψ̇) [rad, rad/s]. Outside [0, duration] paths hold their end points (zero velocity).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..ik import rigid_transform
from .law import log3_array

__all__ = [
    "PROFILES",
    "Circle",
    "Line",
    "PsiProfile",
    "hold",
    "ramp",
    "sinusoid",
    "so3_exp",
    "so3_log",
    "time_scaling",
]

Array = NDArray[np.float64]
PROFILES = ("linear", "quintic", "cosine")


def so3_exp(phi: ArrayLike) -> Array:
    """exp(φ̃) by Rodrigues' formula for rotation vectors φ (…, 3) → (…, 3, 3)."""
    phi = np.asarray(phi, dtype=np.float64)
    theta = np.linalg.norm(phi, axis=-1)[..., None, None]
    K = np.zeros(phi.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -phi[..., 2], phi[..., 1], -phi[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = phi[..., 2], -phi[..., 1], phi[..., 0]
    small = theta < 1e-6
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    return np.eye(3) + a * K + b * (K @ K)


def so3_log(R: ArrayLike) -> Array:
    """log(R) as rotation vectors (…, 3), ‖φ‖ ≤ π, for rotation matrices (…, 3, 3)."""
    R = np.asarray(R, dtype=np.float64)
    flat = np.ascontiguousarray(R.reshape(-1, 3, 3))
    out = np.empty((len(flat), 3))
    log3_array(flat, out)
    return out.reshape(R.shape[:-2] + (3,))


def _times(t: ArrayLike) -> Array:
    arr = np.asarray(t, dtype=np.float64)
    if arr.ndim > 1 or not np.all(np.isfinite(arr)):
        raise ValueError(f"t must be a finite time or 1-D array of times in seconds, got shape {arr.shape}")
    return arr.reshape(-1)


def _duration(value: Any, name: str = "duration") -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a positive number of seconds, got {value!r}")
    return v


def time_scaling(t: Array, duration: float, profile: str) -> tuple[Array, Array]:
    """(s, ṡ) at t for s from 0 at t = 0 to 1 at t = duration, held outside.

    ``linear``: s = τ; ``quintic`` (minimum jerk): s = 10τ³ − 15τ⁴ + 6τ⁵ (ṡ, s̈ zero at both
    ends); ``cosine``: s = (1 − cos πτ)/2 (ṡ zero at both ends); τ = t/duration.
    """
    if profile not in PROFILES:
        raise ValueError(f"profile must be one of {PROFILES}, got {profile!r}")
    tau = np.clip(t / duration, 0.0, 1.0)
    inside = (t > 0) & (t < duration)
    if profile == "linear":
        s, ds = tau, np.ones_like(tau)
    elif profile == "quintic":
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    else:
        s = 0.5 * (1.0 - np.cos(np.pi * tau))
        ds = 0.5 * np.pi * np.sin(np.pi * tau)
    return s, np.where(inside, ds / duration, 0.0)


def _geodesic(R0: Array, R1: Array, s: Array, ds: Array) -> tuple[Array, Array]:
    """R(s) = exp(s φ̃) R_0 with φ = log(R_1 R_0ᵀ), and ω = ṡ φ in F_0."""
    phi = so3_log(R1 @ R0.T)
    return so3_exp(s[:, None] * phi) @ R0, ds[:, None] * phi


def _poses(R: Array, p: Array) -> Array:
    T = np.zeros((len(p), 4, 4))
    T[:, :3, :3], T[:, :3, 3], T[:, 3, 3] = R, p, 1.0
    return T


@dataclass(frozen=True)
class Line:
    """Straight line from pose ``start`` to pose ``end`` in ``duration`` s; position and orientation
    (geodesic on SO(3)) share one time scaling ``profile`` (see :func:`time_scaling`)."""

    start: Array
    end: Array
    duration: float
    profile: str = "quintic"

    def __init__(self, start: ArrayLike, end: ArrayLike, duration: float, profile: str = "quintic") -> None:
        object.__setattr__(self, "start", rigid_transform(start, "start"))
        object.__setattr__(self, "end", rigid_transform(end, "end"))
        object.__setattr__(self, "duration", _duration(duration))
        if profile not in PROFILES:
            raise ValueError(f"profile must be one of {PROFILES}, got {profile!r}")
        object.__setattr__(self, "profile", profile)

    def __call__(self, t: ArrayLike) -> tuple[Array, Array]:
        """(T (N, 4, 4), twist (N, 6) = [ω; v]) at times t."""
        t = _times(t)
        s, ds = time_scaling(t, self.duration, self.profile)
        R, omega = _geodesic(self.start[:3, :3], self.end[:3, :3], s, ds)
        d = self.end[:3, 3] - self.start[:3, 3]
        p = self.start[:3, 3] + s[:, None] * d
        return _poses(R, p), np.hstack((omega, ds[:, None] * d))


@dataclass(frozen=True)
class Circle:
    """Circle of ``radius`` m through the position of ``start``, run at constant ``speed`` m/s.

    The circle lies in the plane through p_0 with unit normal ``normal`` (F_0); its centre is
    p_0 − radius · â, â = ``towards`` projected into the plane (default: the in-plane direction
    closest to the F_0 axis least aligned with the normal). Positive speed turns counter-clockwise
    about the normal. The orientation goes from R(start) to ``end_rotation`` (default: held) along
    the SO(3) geodesic with a ``cosine`` time scaling over ``duration`` s; the position keeps
    circling after ``duration`` (pass times within it).
    """

    start: Array
    radius: float
    speed: float
    duration: float
    normal: Array
    centre: Array
    axis_a: Array
    axis_b: Array
    end_rotation: Array

    def __init__(
        self,
        start: ArrayLike,
        radius: float,
        speed: float,
        duration: float,
        normal: ArrayLike = (0.0, 0.0, 1.0),
        towards: ArrayLike | None = None,
        end_rotation: ArrayLike | None = None,
    ) -> None:
        T0 = rigid_transform(start, "start")
        r = _duration(radius, "radius")  # positive and finite, metres
        v = float(speed)
        if not math.isfinite(v):
            raise ValueError(f"speed must be finite (m/s), got {speed!r}")
        n = np.asarray(normal, dtype=np.float64)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-12:
            raise ValueError(f"normal must be a nonzero finite 3-vector, got {normal!r}")
        n = n / np.linalg.norm(n)
        guess = np.eye(3)[int(np.argmin(np.abs(n)))] if towards is None else np.asarray(towards, dtype=np.float64)
        a = guess - (guess @ n) * n
        if guess.shape != (3,) or np.linalg.norm(a) < 1e-9:
            raise ValueError(f"towards must be a 3-vector not parallel to the normal {n.tolist()}, got {towards!r}")
        a = a / np.linalg.norm(a)
        if end_rotation is None:
            R1 = T0[:3, :3]
        else:
            M = np.eye(4)
            M[:3, :3] = np.asarray(end_rotation, dtype=np.float64)
            R1 = rigid_transform(M, "end_rotation")[:3, :3]
        for name, value in (
            ("start", T0), ("radius", r), ("speed", v), ("duration", _duration(duration)), ("normal", n),
            ("centre", T0[:3, 3] - r * a), ("axis_a", a), ("axis_b", np.cross(n, a)), ("end_rotation", R1),
        ):  # fmt: skip
            object.__setattr__(self, name, value)

    @property
    def period(self) -> float:
        """Time of one turn [s] (inf at speed 0)."""
        return 2 * math.pi * self.radius / abs(self.speed) if self.speed else math.inf

    def __call__(self, t: ArrayLike) -> tuple[Array, Array]:
        """(T (N, 4, 4), twist (N, 6) = [ω; v]) at times t."""
        t = _times(t)
        phi = self.speed * t / self.radius
        dphi = self.speed / self.radius
        c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
        p = self.centre + self.radius * (c * self.axis_a + s * self.axis_b)
        v = self.radius * dphi * (-s * self.axis_a + c * self.axis_b)
        sc, ds = time_scaling(t, self.duration, "cosine")
        R, omega = _geodesic(self.start[:3, :3], self.end_rotation, sc, ds)
        return _poses(R, p), np.hstack((omega, v))


@dataclass(frozen=True)
class PsiProfile:
    """An elbow-angle profile: ψ(t) and ψ̇(t) [rad, rad/s] (unwrapped; the controller wraps errors)."""

    kind: str
    parameters: tuple[float, ...]

    def __call__(self, t: ArrayLike) -> tuple[Array, Array]:
        t = _times(t)
        p = self.parameters
        if self.kind == "hold":
            return np.full(t.shape, p[0]), np.zeros(t.shape)
        if self.kind == "ramp":
            psi0, psi1, t0, t1 = p
            s, ds = time_scaling(t - t0, t1 - t0, "quintic")
            return psi0 + s * (psi1 - psi0), ds * (psi1 - psi0)
        centre, amplitude, period, phase = p
        w = 2 * math.pi / period
        return centre + amplitude * np.sin(w * t + phase), amplitude * w * np.cos(w * t + phase)


def _real(value: Any, name: str) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def hold(psi: float) -> PsiProfile:
    """ψ(t) = psi."""
    return PsiProfile("hold", (_real(psi, "psi"),))


def ramp(psi0: float, psi1: float, t0: float, t1: float) -> PsiProfile:
    """ψ from psi0 (until t0) to psi1 (from t1 on), minimum-jerk (quintic) in between."""
    t0, t1 = _real(t0, "t0"), _real(t1, "t1")
    if not t1 > t0:
        raise ValueError(f"ramp needs t1 > t0 (seconds), got t0 = {t0}, t1 = {t1}")
    return PsiProfile("ramp", (_real(psi0, "psi0"), _real(psi1, "psi1"), t0, t1))


def sinusoid(centre: float, amplitude: float, period: float, phase: float = 0.0) -> PsiProfile:
    """ψ(t) = centre + amplitude · sin(2π t / period + phase)."""
    return PsiProfile(
        "sinusoid",
        (_real(centre, "centre"), _real(amplitude, "amplitude"), _duration(period, "period"), _real(phase, "phase")),
    )
