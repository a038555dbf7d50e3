"""MuJoCo closes the loop: the committed urdf/k1207.urdf simulated at 1 kHz with position servos,
configuration control running on MuJoCo's measured joint positions along the 10 cm circle while
ψ sweeps ±60°.

MuJoCo reads the URDF directly (its <mujoco><compiler …/> extension keeps the fixed links and
the visual geometry; the inertials are the URDF's). Position actuators are added through
mujoco.MjSpec after loading: velocity servos τ = kv (q̇_cmd − q̇), kv = 1000 N·m·s/rad per joint,
integrated with MuJoCo's implicitfast integrator (the servo damping is stiff for the light
distal links), with a reflected rotor inertia (armature) of 0.1 kg·m² per joint, which the URDF
does not model, and without the URDF's joint effort limits (100 N·m placeholders, which the
servos exceed while accelerating). Gravity and Coriolis forces are compensated by qfrc_applied =
qfrc_bias (as a torque-controlled arm's dynamic model would). Each period the controller reads qpos (measured),
computes q̇ and sends it as q̇_cmd; its position feedback K e closes the loop on the measured q.
The pose error is measured from MuJoCo's own body pose (xpos, xmat of link_7 relative to link_0).

    python viz/track_mujoco.py            # prints the maximum errors
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

from k1207 import K1207
from k1207.control import Circle, ConfigurationController, feedforward, sinusoid

REPO = Path(__file__).resolve().parents[1]
URDF = REPO / "urdf" / "k1207.urdf"
Q0 = np.array([0.52, -0.81, 0.97, 0.89, -1.13, 1.32, 0.63])  # as tests/test_control.py's Q_CIRCLE
KV = 1000.0  # N·m·s/rad
ARMATURE = 0.1  # kg·m²
UNLIMITED = True  # lift the URDF's placeholder effort limits


def load_model(urdf: Path = URDF) -> tuple[Any, Any, list[str]]:
    """MjModel and MjData of the URDF with one velocity actuator per revolute joint."""
    import mujoco

    spec = mujoco.MjSpec.from_string(urdf.read_text(encoding="utf-8"))
    spec.option.timestep = 1e-3
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    joints = [j.name for j in spec.joints]
    for joint in spec.joints:
        joint.armature = ARMATURE  # reflected rotor inertia: the URDF has none
        joint.actfrclimited = 0 if UNLIMITED else joint.actfrclimited
    for name in joints:
        actuator = spec.add_actuator()
        actuator.name = f"servo_{name}"
        actuator.target = name
        actuator.trntype = mujoco.mjtTrn.mjTRN_JOINT
        actuator.set_to_velocity(kv=KV)
    model = spec.compile()
    return model, mujoco.MjData(model), joints


def pose_of(model: Any, data: Any, body: str, root: str = "link_0") -> np.ndarray:
    """^root T_body from MuJoCo's xpos/xmat."""
    out = []
    for name in (root, body):
        T = np.eye(4)
        T[:3, :3] = data.xmat[model.body(name).id].reshape(3, 3)
        T[:3, 3] = data.xpos[model.body(name).id]
        out.append(T)
    return np.linalg.inv(out[0]) @ out[1]


def run(duration: float = 10.0, dt: float = 1e-3) -> dict[str, Any]:
    """Simulate; return the time, measured q, MuJoCo's end-effector poses, the desired path and ψ."""
    import mujoco

    arm = K1207()
    model, data, joints = load_model()
    if joints != [f"joint_{i}" for i in range(1, 8)]:
        raise RuntimeError(f"unexpected joints in {URDF.name}: {joints}")
    qadr = [int(model.joint(j).qposadr[0]) for j in joints]
    t = np.arange(0.0, duration + dt / 2, dt)
    T_d, _ = Circle(arm.fk(Q0), radius=0.05, speed=0.2, duration=duration)(t)
    psi_d, _ = sinusoid(arm.elbow_angle(Q0), np.deg2rad(60.0), duration)(t)
    twist, psidot = feedforward(t, T_d, psi_d)
    controller = ConfigurationController(arm)
    data.qpos[qadr] = Q0
    mujoco.mj_forward(model, data)
    steps = round(dt / model.opt.timestep)
    Q, T_mj = np.empty((len(t), 7)), np.empty((len(t), 4, 4))
    flags, qdot = np.empty(len(t), dtype=np.int64), np.empty((len(t), 7))
    for k in range(len(t)):
        mujoco.mj_kinematics(model, data)  # xpos, xmat of the current qpos (mj_step leaves them one step behind)
        q = data.qpos[qadr].copy()  # measured
        Q[k], T_mj[k] = q, pose_of(model, data, "link_7")
        step = controller.step(q, T_d[k], psi_d[k], twist[k], psidot[k], dt)
        data.ctrl[:] = step.qdot
        flags[k], qdot[k] = step.flags, step.qdot
        for _ in range(steps):
            data.qfrc_applied[:] = data.qfrc_bias  # gravity (and Coriolis) compensation
            mujoco.mj_step(model, data)
    return {"t": t, "q": Q, "T_mujoco": T_mj, "T_d": T_d, "psi_d": psi_d, "flags": flags, "qdot": qdot}


def errors(run_output: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Position error [m] of MuJoCo's end effector and ψ error [rad] at the measured q, per sample."""
    arm = K1207()
    pos = np.linalg.norm(run_output["T_mujoco"][:, :3, 3] - run_output["T_d"][:, :3, 3], axis=1)
    psi = arm.elbow_angle(run_output["q"])
    dpsi = np.abs(np.angle(np.exp(1j * (run_output["psi_d"] - psi))))
    return pos, dpsi


if __name__ == "__main__":
    out = run(float(sys.argv[1]) if len(sys.argv) > 1 else 10.0)
    pos, dpsi = errors(out)
    print(
        f"MuJoCo at 1 kHz, {len(out['t'])} steps: max position error {pos.max():.2e} m, "
        f"max psi error {dpsi.max():.2e} rad"
    )
