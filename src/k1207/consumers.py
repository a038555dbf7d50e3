"""One URDF read by each consumer library: link poses and frame Jacobians from Pinocchio, yourdfpy,
MuJoCo and roboticstoolbox-python, in one convention so they can be compared (``k1207 validate``).

Every consumer evaluates a batch of joint vectors Q (N, n), ordered as :attr:`UrdfChain.joints`,
and returns poses of named links relative to the root link, (N, F, 4, 4), and Jacobians at the
origins of named links, rows [ω; v] (eq. 7), (N, F, 6, n): ``local=False`` represents them in the
root link frame (^0J_a), ``local=True`` in the link's own frame (^aJ_a). A library that does not
provide a quantity raises :class:`NotProvided`; one that is not installed raises
:class:`BackendUnavailable` with the install hint.
"""

from __future__ import annotations

import importlib.metadata
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .spatial import omega_v

__all__ = [
    "MujocoConsumer",
    "PinocchioConsumer",
    "RtbUrdfConsumer",
    "YourdfpyConsumer",
    "CONSUMERS",
    "INSTALL_HINT",
    "BackendUnavailable",
    "Consumer",
    "NotProvided",
    "UrdfChain",
    "import_backend",
    "open_consumer",
    "package_version",
]

Array = NDArray[np.float64]
INSTALL_HINT = "pip install 'k1207[validate]'"
MOVABLE = ("revolute", "continuous", "prismatic")


class BackendUnavailable(RuntimeError):
    """A consumer library is missing or cannot read the URDF; the message says why and how to fix it."""


class NotProvided(RuntimeError):
    """The library has no routine for this quantity (e.g. yourdfpy has no Jacobians)."""


def import_backend(module: str, package: str) -> Any:
    """Import an optional backend, or raise BackendUnavailable with the install hint."""
    try:
        return importlib.import_module(module)
    except Exception as exc:  # ImportError, or a broken install failing at import time
        raise BackendUnavailable(f"{package} cannot be imported ({exc}); {INSTALL_HINT}") from exc


def package_version(package: str) -> str:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


@dataclass(frozen=True)
class UrdfChain:
    """What the comparison needs from a URDF, read with the standard library (no consumer involved).

    ``joints`` are the movable joints in document order: the order of q everywhere here;
    ``child`` maps each movable joint to its child link, ``parent`` every child link to its parent
    link (fixed joints too); ``lower``/``upper`` are the sampling ranges.
    """

    path: Path
    root: str
    links: tuple[str, ...]
    joints: tuple[str, ...]
    child: dict[str, str]
    parent: dict[str, str]
    axes: dict[str, Array]
    lower: Array
    upper: Array

    @classmethod
    def read(cls, path: str | Path, locked: Sequence[str] = ()) -> UrdfChain:
        """Read ``path``; joints named in ``locked`` are treated as fixed at 0 (every consumer's default,
        and Pinocchio's neutral value, where :meth:`SEWArm.from_urdf` locks them)."""
        path = Path(path)
        try:
            robot = ET.parse(path).getroot()
        except (OSError, ET.ParseError) as exc:
            raise ValueError(f"cannot read URDF {str(path)!r}: {exc}") from exc
        if robot.tag != "robot":
            raise ValueError(f"{str(path)!r} is not a URDF: root element is <{robot.tag}>, expected <robot>")
        links = tuple(link.get("name", "") for link in robot.findall("link"))
        joints, child, parent, axes, lower, upper = [], {}, {}, {}, [], []
        for joint in robot.findall("joint"):
            name, kind = joint.get("name", ""), joint.get("type", "")
            link, up = joint.find("child"), joint.find("parent")
            if link is None or up is None:
                raise ValueError(f"joint {name!r} needs <parent link=…> and <child link=…>")
            parent[link.get("link", "")] = up.get("link", "")
            if kind == "fixed" or name in locked:
                continue
            if kind not in MOVABLE:
                raise ValueError(f"joint {name!r} has type {kind!r}; supported: fixed, {', '.join(MOVABLE)}")
            if joint.find("mimic") is not None:
                raise ValueError(f"joint {name!r} is a mimic joint; mimic joints are not supported (lock it)")
            joints.append(name)
            child[name] = link.get("link", "")
            axis = joint.find("axis")
            xyz = axis.get("xyz", "1 0 0") if axis is not None else "1 0 0"  # URDF default axis: x
            axes[name] = np.array([float(v) for v in xyz.split()])
            lim = joint.find("limit")
            lo, hi = (-np.pi, np.pi) if kind != "prismatic" else (-1.0, 1.0)
            if kind != "continuous" and lim is not None and "lower" in lim.attrib and "upper" in lim.attrib:
                lo, hi = float(lim.attrib["lower"]), float(lim.attrib["upper"])
            lower.append(lo)
            upper.append(hi)
        unknown = sorted(set(locked) - {j.get("name", "") for j in robot.findall("joint")})
        if unknown:
            raise ValueError(f"locked joint(s) {unknown} are not joints of {str(path)!r}")
        roots = [name for name in links if name not in parent]
        if len(roots) != 1:
            raise ValueError(f"URDF {str(path)!r} must have exactly one root link, found {roots}")
        if not joints:
            raise ValueError(f"URDF {str(path)!r} has no movable joint")
        return cls(path, roots[0], links, tuple(joints), child, parent, axes, np.array(lower), np.array(upper))

    def sample(self, n: int, rng: np.random.Generator) -> Array:
        """n joint vectors uniform within the limits (±π for continuous joints, ±1 m for unlimited prismatic)."""
        return rng.uniform(self.lower, self.upper, size=(n, len(self.joints)))

    def crooked_axes(self) -> list[str]:
        """Movable joints whose axis is not along ±x, ±y or ±z of the joint frame."""
        return [j for j, a in self.axes.items() if np.count_nonzero(a) != 1]

    def depth(self, link: str) -> int:
        """Number of joints between the root and ``link``."""
        n = 0
        while link in self.parent:
            link, n = self.parent[link], n + 1
        return n

    def deepest_leaf(self) -> str:
        """The leaf link farthest from the root (the first in document order on ties): the default end effector."""
        leaves = [name for name in self.links if name not in self.parent.values()]
        return max(leaves, key=self.depth)

    def check_frames(self, frames: Sequence[str]) -> None:
        unknown = [f for f in frames if f not in self.links]
        if unknown:
            raise ValueError(f"unknown link(s) {unknown}; the URDF has links {list(self.links)}")


class Consumer:
    """One library's reading of a :class:`UrdfChain`. Subclasses implement poses and jacobians."""

    name = ""
    package = ""
    note = ""  # what was changed to make the library read the URDF, if anything
    routines = ("", "", "")  # the library's routines for poses, root-frame and local Jacobians

    def __init__(self, chain: UrdfChain) -> None:
        self.chain = chain

    @property
    def version(self) -> str:
        return package_version(self.package)

    def poses(self, Q: Array, frames: Sequence[str]) -> Array:
        """^root T_f for every f in ``frames``, (N, F, 4, 4)."""
        raise NotImplementedError

    def jacobians(self, Q: Array, frames: Sequence[str], local: bool = False) -> Array:
        """Jacobians at the origins of ``frames``, rows [ω; v], in the root frame or (``local``) the link frame."""
        raise NotProvided(f"{self.name} provides no Jacobians")


class PinocchioConsumer(Consumer):
    name, package = "pinocchio", "pin"
    routines = ("framesForwardKinematics", "getFrameJacobian LOCAL_WORLD_ALIGNED", "getFrameJacobian LOCAL")

    def __init__(self, chain: UrdfChain) -> None:
        super().__init__(chain)
        pin = import_backend("pinocchio", "pin")
        self._pin = pin
        self.model = pin.buildModelFromUrdf(str(chain.path))
        self.data = self.model.createData()
        self._joints = []
        for name in chain.joints:
            joint = self.model.joints[self.model.getJointId(name)]
            self._joints.append((joint.idx_q, joint.nq, joint.idx_v))

    def _q(self, q: Array) -> Array:
        qp = self._pin.neutral(self.model)
        for value, (iq, nq, _) in zip(q, self._joints, strict=True):
            qp[iq : iq + nq] = (np.cos(value), np.sin(value)) if nq == 2 else value  # continuous: (cos, sin)
        return qp

    def _ids(self, frames: Sequence[str]) -> list[int]:
        return [self.model.getFrameId(f, self._pin.FrameType.BODY) for f in frames]

    def poses(self, Q: Array, frames: Sequence[str]) -> Array:
        ids = self._ids(frames)
        out = np.empty((len(Q), len(frames), 4, 4))
        for k, q in enumerate(Q):
            self._pin.framesForwardKinematics(self.model, self.data, self._q(q))
            out[k] = [self.data.oMf[i].homogeneous for i in ids]
        return out  # the root link is fixed to Pinocchio's universe at the identity

    def jacobians(self, Q: Array, frames: Sequence[str], local: bool = False) -> Array:
        pin, ids = self._pin, self._ids(frames)
        ref = pin.LOCAL if local else pin.LOCAL_WORLD_ALIGNED
        cols = [iv for _, _, iv in self._joints]
        out = np.empty((len(Q), len(frames), 6, len(cols)))
        for k, q in enumerate(Q):
            pin.computeJointJacobians(self.model, self.data, self._q(q))
            pin.updateFramePlacements(self.model, self.data)
            out[k] = [omega_v(pin.getFrameJacobian(self.model, self.data, i, ref))[:, cols] for i in ids]
        return out


class YourdfpyConsumer(Consumer):
    name, package = "yourdfpy", "yourdfpy"
    routines = ("update_cfg, get_transform", "", "")

    def __init__(self, chain: UrdfChain) -> None:
        super().__init__(chain)
        yourdfpy = import_backend("yourdfpy", "yourdfpy")
        self.urdf = yourdfpy.URDF.load(
            str(chain.path),
            build_scene_graph=True,
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )

    def poses(self, Q: Array, frames: Sequence[str]) -> Array:
        out = np.empty((len(Q), len(frames), 4, 4))
        for k, q in enumerate(Q):
            self.urdf.update_cfg(dict(zip(self.chain.joints, q, strict=True)))
            out[k] = [self.urdf.get_transform(frame_to=f, frame_from=self.chain.root) for f in frames]
        return out


def _mujoco_text(chain: UrdfChain, strip_geometry: bool) -> tuple[str, list[str]]:
    """The URDF as given MuJoCo: fixed links kept as bodies (fusestatic="false"), optionally without geometry."""
    robot = ET.parse(chain.path).getroot()
    notes = []
    ext = robot.find("mujoco")
    if ext is None:
        ext = ET.SubElement(robot, "mujoco")
    compiler = ext.find("compiler")
    if compiler is None:
        compiler = ET.SubElement(ext, "compiler")
    if compiler.get("fusestatic") != "false":
        compiler.set("fusestatic", "false")
        notes.append('fusestatic="false" added (keeps fixed links)')
    if "meshdir" not in compiler.attrib:
        compiler.set("meshdir", str(chain.path.resolve().parent))
    if strip_geometry:
        _strip_geometry(robot)
        notes.append(GEOMETRY_REMOVED)
    return ET.tostring(robot, encoding="unicode"), notes


GEOMETRY_REMOVED = "geometry removed (not needed for kinematics)"


def _strip_geometry(robot: ET.Element) -> None:
    """Remove every <visual> and <collision> (meshes a library cannot find do not matter for kinematics)."""
    for link in robot.findall("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)


def _first_line(exc: BaseException, limit: int = 80) -> str:
    line = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
    return line if len(line) <= limit else line[: limit - 1] + "…"


class MujocoConsumer(Consumer):
    """MuJoCo's URDF importer. Poses from xpos/xmat, Jacobians from mj_jacBody (world frame only)."""

    name, package = "mujoco", "mujoco"
    routines = ("mj_kinematics: xpos, xmat", "mj_jacBody", "")

    def __init__(self, chain: UrdfChain) -> None:
        super().__init__(chain)
        mujoco = import_backend("mujoco", "mujoco")
        self._mj = mujoco
        text, notes = _mujoco_text(chain, strip_geometry=False)
        try:
            self.model = mujoco.MjModel.from_xml_string(text)
        except ValueError as first:
            text, notes = _mujoco_text(chain, strip_geometry=True)
            try:
                self.model = mujoco.MjModel.from_xml_string(text)
            except ValueError as exc:
                raise BackendUnavailable(f"MuJoCo cannot load the URDF: {exc}".strip()) from exc
            notes.append(f"with geometry it failed: {_first_line(first)}")
        self.note = "; ".join(notes)
        self.data = mujoco.MjData(self.model)
        joints = [self.model.joint(name) for name in chain.joints]
        self._qadr = [int(j.qposadr[0]) for j in joints]
        self._dadr = [int(j.dofadr[0]) for j in joints]
        self._root = self._body(chain.root)

    def _body(self, link: str) -> int:
        try:
            return int(self.model.body(link).id)
        except KeyError as exc:
            raise BackendUnavailable(f"MuJoCo's model has no body {link!r} (merged away?)") from exc

    def _update(self, q: Array) -> None:
        self.data.qpos[self._qadr] = q
        self._mj.mj_kinematics(self.model, self.data)
        self._mj.mj_comPos(self.model, self.data)  # cdof, needed by mj_jac*

    def _root_inverse(self) -> Array:
        R = self.data.xmat[self._root].reshape(3, 3)
        inv = np.eye(4)
        inv[:3, :3], inv[:3, 3] = R.T, -R.T @ self.data.xpos[self._root]
        return inv

    def poses(self, Q: Array, frames: Sequence[str]) -> Array:
        ids = [self._body(f) for f in frames]
        out = np.zeros((len(Q), len(frames), 4, 4))
        out[..., 3, 3] = 1.0
        for k, q in enumerate(Q):
            self._update(q)
            out[k, :, :3, :3] = self.data.xmat[ids].reshape(-1, 3, 3)
            out[k, :, :3, 3] = self.data.xpos[ids]
            out[k] = self._root_inverse() @ out[k]
        return out

    def jacobians(self, Q: Array, frames: Sequence[str], local: bool = False) -> Array:
        if local:
            raise NotProvided("MuJoCo's mj_jac* give world-frame Jacobians only")
        ids = [self._body(f) for f in frames]
        jacp, jacr = np.zeros((3, self.model.nv)), np.zeros((3, self.model.nv))
        out = np.empty((len(Q), len(frames), 6, len(self._dadr)))
        for k, q in enumerate(Q):
            self._update(q)
            Rt = self.data.xmat[self._root].reshape(3, 3).T
            for f, body in enumerate(ids):
                self._mj.mj_jacBody(self.model, self.data, jacp, jacr, body)  # at the body frame origin
                out[k, f, :3], out[k, f, 3:] = Rt @ jacr[:, self._dadr], Rt @ jacp[:, self._dadr]
        return out


class RtbUrdfConsumer(Consumer):
    """roboticstoolbox-python's URDF reader (an ETS robot): fkine, jacob0, jacobe."""

    name, package = "roboticstoolbox (URDF)", "roboticstoolbox-python"
    routines = ("URDFRobot.fkine", "jacob0", "jacobe")

    def __init__(self, chain: UrdfChain) -> None:
        super().__init__(chain)
        import_backend("roboticstoolbox", "roboticstoolbox-python")
        urdf_robot = import_backend("roboticstoolbox.models.URDF.URDFRobot", "roboticstoolbox-python")
        try:
            self.robot = urdf_robot.URDFRobot(chain.path.resolve())
        except Exception as first:  # e.g. package:// meshes it cannot resolve: retry without geometry
            robot = ET.parse(chain.path).getroot()
            _strip_geometry(robot)
            with tempfile.TemporaryDirectory(prefix="k1207-") as directory:
                path = Path(directory) / chain.path.name
                path.write_text(ET.tostring(robot, encoding="unicode"), encoding="utf-8")
                try:
                    self.robot = urdf_robot.URDFRobot(path)
                except Exception as exc:
                    raise BackendUnavailable(f"roboticstoolbox cannot read the URDF: {_first_line(exc)}") from exc
            self.note = f"{GEOMETRY_REMOVED}; with geometry it failed: {_first_line(first)}"
        by_name = {link.name: link for link in self.robot.links}
        self._links = by_name
        self._perm = [by_name[chain.child[j]].jindex for j in chain.joints]  # our joint k → rtb's q index

    def _rtb_q(self, Q: Array) -> Array:
        out = np.zeros((len(Q), self.robot.n))
        out[:, self._perm] = Q
        return out

    def poses(self, Q: Array, frames: Sequence[str]) -> Array:
        Qr = self._rtb_q(Q)
        out = np.empty((len(Q), len(frames), 4, 4))
        for f, name in enumerate(frames):
            if name == self.chain.root:
                out[:, f] = np.eye(4)
                continue
            T = self.robot.fkine(Qr, end=name, start=self.chain.root)  # vectorised over the batch
            out[:, f] = np.array(T.A).reshape(len(Q), 4, 4)
        return out

    def _columns(self, end: str) -> list[int]:
        """rtb's Jacobian columns are the joints from the base to ``end``, in that order."""
        path, link = [], self._links[end]
        while link is not None:
            if link.isjoint:
                path.append(link.jindex)
            link = link.parent
        return path[::-1]

    def jacobians(self, Q: Array, frames: Sequence[str], local: bool = False) -> Array:
        Qr = self._rtb_q(Q)
        n = len(self.chain.joints)
        out = np.zeros((len(Q), len(frames), 6, n))
        ours = {rtb_index: k for k, rtb_index in enumerate(self._perm)}
        for f, name in enumerate(frames):
            cols = [ours[c] for c in self._columns(name)]
            if not cols:
                continue
            method = self.robot.jacobe if local else self.robot.jacob0
            for k, q in enumerate(Qr):
                out[k, f][:, cols] = omega_v(method(q, end=name))
        return out


CONSUMERS: dict[str, type[Consumer]] = {
    c.name: c for c in (PinocchioConsumer, YourdfpyConsumer, MujocoConsumer, RtbUrdfConsumer)
}


def open_consumer(name: str, chain: UrdfChain) -> Consumer:
    """Build consumer ``name`` (a key of :data:`CONSUMERS`); raises BackendUnavailable when it cannot."""
    return CONSUMERS[name](chain)

