"""meshcat viewer of figs. 3–4: the arm, S, E, W, plane SEW, the vertical plane, w, e, d, p, ℓ̂, V̂ and ψ.

:class:`SEWScene` draws any :class:`~k1207.arm.SEWArm`. Every overlay is a fixed unit geometry
placed by one homogeneous transform (translation · rotation · scale), so :meth:`SEWScene.show`
only sends transforms and :meth:`SEWScene.animate` can key-frame the same transforms in a
meshcat animation. :class:`RecordingWindow` stands in for meshcat's server: it keeps the scene
and every command sent, and writes the standalone page (``--html``) with no server running.
"""

from __future__ import annotations

import html as _html
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .arm import SEWArm
from .exceptions import ElbowAngleUndefined
from .sew import check_defined

__all__ = [
    "ARC_COLOUR",
    "ARC_HEAD_PATH",
    "BACKGROUND_COLOUR",
    "GRID_PATH",
    "LABEL_PATH",
    "LETTER_PATHS",
    "PLANE_OPACITY",
    "POINT_COLOUR",
    "SEW_PLANE_COLOUR",
    "VECTOR_COLOURS",
    "VERTICAL_PLANE_COLOUR",
    "caption_html",
    "overlay_pose",
    "RecordingWindow",
    "SEWScene",
    "ScenePose",
]

Array = NDArray[np.float64]

# -- the fixed colours (docs/viewer.md explains them) -----------------------------------------------
SEW_PLANE_COLOUR = 0x1F77B4  # blue: plane SEW, the patch through S, E, W
VERTICAL_PLANE_COLOUR = 0x2CA02C  # green: the vertical plane through SW containing V̂
PLANE_OPACITY = 0.45  # both planes; flat (unlit) so their pixels are exactly colour over background
POINT_COLOUR = 0xD62728  # red: S, E, W, drawn on top of the arm (they sit inside its housings)
VECTOR_COLOURS = {
    "w": 0x111111,  # black: w = W − S
    "e": 0x8C564B,  # brown: e = E − S
    "d": 0xBCBD22,  # olive: d = ŵ ŵᵀ e, along SW
    "p": 0x0B3C8C,  # dark blue (lies in plane SEW): p = e − d
    "ell_hat": 0x0F5C0F,  # dark green (lies in the vertical plane): ℓ̂
    "V_hat": 0x17BECF,  # cyan: V̂
}
ARC_COLOUR = 0xFF00FF  # magenta: the arc from ℓ̂ to p̂ about ŵ, angle ψ
BACKGROUND_COLOUR = (1.0, 1.0, 1.0)  # white, so plane pixels are predictable

ROOT = "k1207"  # every node lives under /meshcat/k1207
ARM_ROOT = f"{ROOT}/arm"
OVERLAY_ROOT = f"{ROOT}/sew"
ARC_SEGMENTS = 48
_SHAFT_RADIUS = 0.006  # m
_HEAD_LENGTH, _HEAD_RADIUS = 0.045, 0.016  # m
_POINT_RADIUS = 0.022  # m
_ARC_RADIUS = 0.006  # m
ARC_FRACTION = 0.55  # arc radius / patch height
_TINY = 1e-12  # m: shorter vectors are hidden rather than drawn with a singular transform

VECTORS = tuple(VECTOR_COLOURS)
POINTS = ("S", "E", "W")


def _path(*parts: str) -> str:
    return "/".join(parts)


PLANE_PATHS = {"sew": _path(OVERLAY_ROOT, "planes", "sew"), "vertical": _path(OVERLAY_ROOT, "planes", "vertical")}
POINT_PATHS = {n: _path(OVERLAY_ROOT, "points", n) for n in POINTS}
VECTOR_PATHS = {n: tuple(_path(OVERLAY_ROOT, "vectors", n, part) for part in ("shaft", "head")) for n in VECTORS}
ARC_PATHS = tuple(_path(OVERLAY_ROOT, "arc", f"{k:02d}") for k in range(ARC_SEGMENTS))
LABEL_PATH = _path(OVERLAY_ROOT, "label")  # "ψ = …°" next to the arc, facing the camera
_LABEL_HEIGHT = 0.04  # m: height of the label's text box
LETTER_PATHS = {n: _path(OVERLAY_ROOT, "letters", n) for n in POINTS}  # "S", "E", "W" beside the points
_LETTER_HEIGHT = 0.05  # m
ARC_HEAD_PATH = _path(OVERLAY_ROOT, "arc", "head")  # arrowhead at the p̂ end of the arc: the sign of ψ
GRID_PATH = _path(ROOT, "grid")  # the floor grid at z = 0 of F_0 (moves with the scene, not the camera)
GRID_COLOUR = 0xB0B0B0
GRID_SIZE, GRID_STEP = 2.0, 0.1  # m: a 2 m × 2 m square about the origin of F_0, lines every 10 cm


def _frame_label_path(i: int) -> str:
    """The label of animation frame i (visible only during that frame)."""
    return _path(OVERLAY_ROOT, "labels", f"{i:04d}")


# The unit square [0, 1]² in the local x-y plane: a plane patch is this square under one transform.
UNIT_SQUARE = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]])


# -- transforms -----------------------------------------------------------------------------------


def _complete_basis(y: Array) -> tuple[Array, Array]:
    """Unit x, z with (x, y, z) a right-handed orthonormal basis, for a unit y."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    return x, np.cross(x, y)


def _along(start: Array, end: Array) -> Array:
    """Transform of meshcat's unit cylinder (height 1 along local y, centred) onto segment start→end."""
    v = end - start
    length = float(np.linalg.norm(v))
    y = v / length
    x, z = _complete_basis(y)
    T = np.eye(4)
    T[:3, :3] = np.column_stack((x, y * length, z))
    T[:3, 3] = (start + end) / 2
    return T


def _at(point: Array, y: Array | None = None, scale: float = 1.0) -> Array:
    """Translation to ``point``, with local y turned onto the unit ``y`` and a uniform ``scale``."""
    T = np.eye(4)
    if y is not None:
        x, z = _complete_basis(y)
        T[:3, :3] = np.column_stack((x, y, z))
    T[:3, :3] *= scale
    T[:3, 3] = point
    return T


def _patch(origin: Array, x_axis: Array, width: float, y_axis: Array, height: float) -> Array:
    """Transform of :data:`UNIT_SQUARE` onto the rectangle origin + [0, width] x̂ + [0, height] ŷ."""
    T = np.eye(4)
    T[:3, :3] = np.column_stack((x_axis * width, y_axis * height, np.cross(x_axis, y_axis)))
    T[:3, 3] = origin
    return T


def _billboard(at: Array, facing: ArrayLike, up: Array) -> Array:
    """Local z onto the unit ``facing``, local y as close to ``up`` as that allows, origin at ``at``."""
    z = np.asarray(facing, dtype=np.float64)
    z = z / np.linalg.norm(z)
    y = up - (up @ z) * z
    y = y / np.linalg.norm(y) if np.linalg.norm(y) > 1e-6 else _complete_basis(z)[0]
    T = np.eye(4)
    T[:3, :3] = np.column_stack((np.cross(y, z), y, z))
    T[:3, 3] = at
    return T


def _label_object(text: str, height: float = _LABEL_HEIGHT, backing: tuple[int, ...] = (255, 255, 255, 170)) -> Any:
    """A thin box showing ``text`` (black on ``backing``, translucent white) on its +z face, ``height`` high."""
    import io

    import meshcat.geometry as mg
    from PIL import Image, ImageDraw, ImageFont

    font: Any
    try:
        font = ImageFont.truetype("DejaVuSans.ttf", 64)
    except OSError:  # no DejaVu: Pillow's own font, which may lack ψ and °
        font = ImageFont.load_default(size=64)
        text = text.replace("ψ", "psi").replace("°", " deg")
    left, top, right, bottom = font.getbbox(text)
    pad = 8  # a translucent white backing keeps the text readable over the planes
    image = Image.new("RGBA", (int(right - left) + 2 * pad, int(bottom - top) + 2 * pad), backing)
    ImageDraw.Draw(image).text((pad - left, pad - top), text, font=font, fill=(0, 0, 0, 255))
    png = io.BytesIO()
    image.save(png, format="PNG")
    texture = mg.ImageTexture(image=mg.PngImage(png.getvalue()))
    # front side only (no mirrored text from behind), over everything else
    material = mg.MeshBasicMaterial(color=0xFFFFFF, map=texture, transparent=True, depthTest=False, side=0)
    width = height * image.width / image.height
    return mg.Mesh(mg.Box([width, height, 1e-5]), material)


def _grid_object() -> Any:
    """Grey lines every :data:`GRID_STEP` over a :data:`GRID_SIZE` square in the x-y plane (z = 0)."""
    import meshcat.geometry as mg

    ticks = np.arange(-GRID_SIZE / 2, GRID_SIZE / 2 + 1e-9, GRID_STEP)
    half = GRID_SIZE / 2
    ends = []
    for t in ticks:
        ends += [[t, -half, 0.0], [t, half, 0.0], [-half, t, 0.0], [half, t, 0.0]]
    points = mg.PointsGeometry(np.array(ends).T)
    return mg.LineSegments(points, mg.LineBasicMaterial(color=GRID_COLOUR))


def _decompose(T: Array) -> tuple[Array, Array, Array]:
    """Translation, unit rotation and per-axis scale of T = [R diag(s), t] (the only form used here)."""
    s = np.linalg.norm(T[:3, :3], axis=0)
    R = T[:3, :3] / np.where(s > 0, s, 1.0)
    return T[:3, 3].copy(), R, s


def _arrow(a: Array, b: Array) -> tuple[Array | None, Array | None]:
    """Shaft and head transforms of an arrow a→b; the head shrinks on short arrows."""
    v = b - a
    length = float(np.linalg.norm(v))
    if not np.isfinite(length) or length <= _TINY:
        return None, None
    u = v / length
    s = min(1.0, length / (2 * _HEAD_LENGTH))
    head = s * _HEAD_LENGTH
    return _along(a, b - head * u), _at(b - head * u / 2, u, s)


# -- what the scene shows at one configuration ----------------------------------------------------


@dataclass(frozen=True)
class ScenePose:
    """Where every overlay goes at one configuration.

    Attributes:
        nodes: meshcat path → (^0T of the node, visible). Hidden nodes carry the identity.
        points: S, E, W in F_0 (m), as drawn.
        psi: ψ in rad, NaN where undefined.
        reason: why ψ is undefined (the :class:`~k1207.ElbowAngleUndefined` message), "" when defined.
        case: ``ElbowAngleUndefined.case`` ("vertical" or "collinear"), "" when defined.
    """

    nodes: dict[str, tuple[Array, bool]]
    points: dict[str, Array]
    psi: float
    reason: str
    case: str = ""

    @property
    def label(self) -> str:
        """The text drawn in the scene: ψ next to the arc, or in short why it is undefined."""
        if self.case:
            return "ψ undefined: " + _SHORT_REASONS[self.case]
        return f"ψ = {np.degrees(self.psi):+.1f}°"

    @property
    def caption(self) -> str:
        if self.reason:
            return f"ψ undefined: {self.reason}"
        return f"ψ = {np.degrees(self.psi):+.3f}° ({self.psi:+.6f} rad)"


_SHORT_REASONS = {
    "vertical": "W on the vertical through S",
    "collinear": "S, E, W collinear",
    "stereographic": "SW on the singular half-line",
}


def overlay_pose(S: ArrayLike, geometry: Any, scale: float, facing: ArrayLike = (1.0, 0.0, 0.0)) -> ScenePose:
    """Transforms of every overlay for S (F_0, m) and one unbatched elbow geometry (conventional or stereographic).

    ``scale`` (m) sizes what has no length of its own: V̂ is drawn 0.25·scale long. Parts that
    need p̂ (SEW patch, p, arc) or ℓ̂ (vertical patch, ℓ̂, arc) are hidden where those are
    undefined; the label then moves above W. Its text faces ``facing`` (F_0, towards the camera),
    upright along V̂.
    """
    g = geometry
    S = np.asarray(S, dtype=np.float64)
    nodes: dict[str, tuple[Array, bool]] = {}

    def put(path: str, T: Array | None) -> None:
        ok = T is not None and bool(np.all(np.isfinite(T)))
        nodes[path] = (T if ok else np.eye(4), ok)  # type: ignore[assignment]

    p_ok, ell_ok = not bool(g.collinear), not bool(g.on_vertical)
    W, E, D = S + g.w, S + g.e, S + g.d
    w_norm = float(np.linalg.norm(g.w))
    points = {"S": S, "E": E, "W": W}
    facing_u = np.asarray(facing, dtype=np.float64) / np.linalg.norm(facing)
    up = g.vertical - (g.vertical @ facing_u) * facing_u
    up = up / np.linalg.norm(up) if np.linalg.norm(up) > 1e-6 else _complete_basis(facing_u)[0]
    side = np.cross(up, facing_u)  # to the right on the screen
    for name, X in points.items():
        put(POINT_PATHS[name], _at(X))
        # the letter up and to the left of its sphere, turned to the camera like the ψ label
        put(LETTER_PATHS[name], _billboard(X + 0.045 * up - 0.045 * side, facing_u, g.vertical))
    # both patches span the same stretch of line SW (S to W, widened to reach the foot S + d of E)
    # and are hinged on it: SEW towards p̂ (so E is on its far edge), the vertical one towards ℓ̂
    with np.errstate(invalid="ignore"):
        s_e = float(g.w_hat @ g.e)
    x0, x1 = min(0.0, s_e), max(w_norm, s_e)
    height = float(g.p_norm) if p_ok else 0.3 * w_norm
    origin = S + x0 * g.w_hat
    put(PLANE_PATHS["sew"], _patch(origin, g.w_hat, x1 - x0, g.p_hat, height) if p_ok else None)
    put(PLANE_PATHS["vertical"], _patch(origin, g.w_hat, x1 - x0, g.ell_hat, height) if ell_ok else None)
    segments = {
        "w": (S, W, True),
        "e": (S, E, True),
        "d": (S, D, True),
        "p": (D, E, p_ok),
        "ell_hat": (D, D + height * g.ell_hat, ell_ok),  # drawn as long as the patches are high
        "V_hat": (S, S + 0.25 * scale * g.vertical, True),
    }
    for name, (a, b, ok) in segments.items():
        shaft, head = _arrow(a, b) if ok else (None, None)
        put(VECTOR_PATHS[name][0], shaft)
        put(VECTOR_PATHS[name][1], head)
    # the arc: ℓ̂ turned about ŵ by t ∈ [0, ψ] ends on p̂ (eq. 2: ℓ̂ × p̂ = sin ψ ŵ), centred at S + d
    psi_ok = p_ok and ell_ok
    m = np.cross(g.w_hat, g.ell_hat)
    ts = np.linspace(0.0, float(g.psi) if psi_ok else 0.0, ARC_SEGMENTS + 1)
    arc = D + ARC_FRACTION * height * (np.cos(ts)[:, None] * g.ell_hat + np.sin(ts)[:, None] * m)
    # an arrowhead at the p̂ end: a cone on the chord from the body's end to the arc's end (shrunk
    # on a short arc), pointing the way ψ turns; the body of the arc stops at the cone's base
    radius = ARC_FRACTION * height
    turn = float(ts[-1])
    if psi_ok and abs(turn) * radius > _TINY:
        cut = np.sign(turn) * min(_HEAD_LENGTH / radius, abs(turn) / 2)
        ts = np.linspace(0.0, turn - cut, ARC_SEGMENTS + 1)
        tip = arc[-1]
        arc = D + radius * (np.cos(ts)[:, None] * g.ell_hat + np.sin(ts)[:, None] * m)
        chord = tip - arc[-1]
        size = float(np.linalg.norm(chord))
        put(ARC_HEAD_PATH, _at((tip + arc[-1]) / 2, chord / size, size / _HEAD_LENGTH))
    else:
        put(ARC_HEAD_PATH, None)
    for k, path in enumerate(ARC_PATHS):
        a, b = arc[k], arc[k + 1]
        put(path, _along(a, b) if psi_ok and np.linalg.norm(b - a) > _TINY else None)
    # the label: by the middle of the arc, or (ψ undefined) beside W
    label_at = D + 1.6 * (arc[ARC_SEGMENTS // 2] - D) if psi_ok else W + 0.12 * scale * g.vertical
    put(LABEL_PATH, _billboard(label_at, facing, g.vertical))
    reason, case = "", ""
    try:
        check_defined(g)  # either SEW angle (k1207.sew)
    except ElbowAngleUndefined as exc:
        reason, case = str(exc), exc.case
    return ScenePose(nodes, points, float(g.psi), reason, case)


# -- a window with no server ----------------------------------------------------------------------


class RecordingWindow:
    """Stands in for meshcat's ``ViewerWindow``: records every command and keeps the scene tree.

    ``meshcat.Visualizer(window=RecordingWindow())`` needs no server. :attr:`commands` holds the
    lowered commands (dicts) in order; :meth:`get_scene` returns the standalone page as meshcat's
    server builds it for ``Visualizer.static_html()`` (animations last, see there). With
    ``forward=`` a live window, every command is also passed on to it.
    """

    def __init__(self, forward: Any = None) -> None:
        self.forward = forward
        from .viewer_server import import_meshcat

        import_meshcat()
        from meshcat.servers.tree import SceneTree

        self.commands: list[dict[str, Any]] = []
        self.tree = SceneTree()

    @property
    def web_url(self) -> str | None:
        return getattr(self.forward, "web_url", None)

    def send(self, command: Any) -> None:
        import umsgpack

        if self.forward is not None:
            self.forward.send(command)
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        self.commands.append(data)
        packed = umsgpack.packb(data)
        path = [p for p in data["path"].split("/") if p]
        kind = data["type"]
        # the same bookkeeping as meshcat.servers.zmqserver.ZMQWebSocketBridge.handle_zmq
        if kind == "set_object":
            node = find_node(self.tree, path)
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            find_node(self.tree, path).transform = packed
        elif kind == "set_property":
            find_node(self.tree, path).properties.append(packed)
        elif kind == "set_animation":
            find_node(self.tree, path).animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
        else:
            raise ValueError(f"RecordingWindow cannot record a {kind!r} command (it has no browser)")

    def get_scene(self) -> str:
        """The standalone page: meshcat's viewer script and every recorded drawing command."""
        from meshcat.servers.tree import walk

        from .viewer_server import zmqserver

        server = zmqserver()

        # as meshcat's server does, except that animations come last (the server sends the root's
        # first): an animation set before the objects and properties it drives does not drive them
        # all (a static "visible" sent after it wins in Chromium), and last is the order they were sent
        blobs = []
        for node in walk(self.tree):
            blobs += [b for b in (node.object, *node.properties, node.transform) if b is not None]
        blobs += [node.animation for node in walk(self.tree) if node.animation is not None]
        commands = [server.create_command(b) for b in blobs]
        script = (Path(server.VIEWER_ROOT) / "main.min.js").read_text(encoding="utf-8")
        return _PAGE.format(mainminjs=script, commands="".join(commands))

    def open(self) -> RecordingWindow:
        if self.forward is not None:
            self.forward.open()
        return self

    def close(self) -> None:
        if self.forward is not None:
            self.forward.close()


# meshcat 0.3.2's get_scene page (zmqserver.py), unchanged
_PAGE = """
<!DOCTYPE html>
<html>
    <head> <meta charset=utf-8> <title>MeshCat</title> </head>
    <body>
        <div id="meshcat-pane">
        </div>
        <script>
            {mainminjs}
        </script>
        <script>
            var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
            {commands}
        </script>
         <style>
            body {{margin: 0; }}
            #meshcat-pane {{
                width: 100vw;
                height: 100vh;
                overflow: hidden;
            }}
        </style>
        <script id="embedded-json"></script>
    </body>
</html>
"""


def _hex(colour: int) -> str:
    return f"#{colour:06x}"


LEGEND = (
    (SEW_PLANE_COLOUR, "plane SEW (translucent)"),
    (VERTICAL_PLANE_COLOUR, "vertical plane through SW containing V̂ (translucent)"),
    (POINT_COLOUR, "points S, E, W (drawn through the arm)"),
    (VECTOR_COLOURS["w"], "w = W − S"),
    (VECTOR_COLOURS["e"], "e = E − S"),
    (VECTOR_COLOURS["d"], "d = ŵ ŵᵀ e"),
    (VECTOR_COLOURS["p"], "p = e − d"),
    (VECTOR_COLOURS["ell_hat"], "ℓ̂ (direction of ℓ = (w × V̂) × w)"),
    (VECTOR_COLOURS["V_hat"], "V̂ (vertical)"),
    (ARC_COLOUR, "arc ℓ̂ → p̂ about ŵ: ψ"),
)
# the stereographic angle (k1207.sew) draws its reference x̂ where the conventional ℓ̂ goes
_STEREOGRAPHIC_TEXT = {
    VERTICAL_PLANE_COLOUR: "reference plane through SW containing x̂ (translucent)",
    VECTOR_COLOURS["ell_hat"]: "x̂ (direction of x = ((ŵ − ê_t) × ê_r) × ŵ, stereographic)",
    VECTOR_COLOURS["V_hat"]: "−ê_t (away from the singular half-line)",
    ARC_COLOUR: "arc x̂ → p̂ about ŵ: ψ",
}
STEREOGRAPHIC_LEGEND = tuple((c, _STEREOGRAPHIC_TEXT.get(c, text)) for c, text in LEGEND)


def caption_html(title: str, caption: str, note: str = "", legend: tuple[tuple[int, str], ...] = LEGEND) -> str:
    """A fixed box with the title, ψ (or why it is undefined) and the colour legend."""
    rows = "".join(
        f'<div><span style="display:inline-block;width:12px;height:12px;margin-right:6px;'
        f'background:{_hex(c)}"></span>{_html.escape(text)}</div>'
        for c, text in legend
    )
    return (
        '<div id="k1207-caption" style="position:fixed;left:8px;bottom:8px;max-width:40em;padding:6px 10px;'
        'font:13px sans-serif;background:rgba(255,255,255,0.85);border:1px solid #999;z-index:10">'
        f'<div style="font-weight:bold">{_html.escape(title)}</div>'
        f'<div id="k1207-psi">{_html.escape(caption)}</div>'
        + (f"<div>{_html.escape(note)}</div>" if note else "")
        + f"{rows}</div>"
    )


# -- the scene -------------------------------------------------------------------------------------


class SEWScene:
    """The arm and the overlays of figs. 3–4 in a meshcat viewer; :meth:`show` moves everything.

    Args:
        arm: any :class:`~k1207.arm.SEWArm`.
        viewer: a ``meshcat.Visualizer``, a :class:`RecordingWindow` (no server), or None to start
            a meshcat server bound to 127.0.0.1 only (see :mod:`k1207.viewer_server`). A live
            viewer's commands are also recorded, so :meth:`static_html` never asks the server.
        visual_model: Pinocchio visual ``GeometryModel`` of the arm; by default built from
            ``arm.urdf`` (URDF text) when the arm has one.
        title: heading of the caption in :meth:`static_html`.
        grid: show the floor grid at z = 0 of F_0 (the base plane; meshcat's own grid is hidden).
    """

    def __init__(
        self,
        arm: SEWArm,
        viewer: Any = None,
        visual_model: Any = None,
        title: str | None = None,
        grid: bool = True,
    ) -> None:
        import pinocchio as pin

        from .viewer_server import import_meshcat

        meshcat = import_meshcat()
        from pinocchio.visualize import MeshcatVisualizer

        if not isinstance(arm, SEWArm):
            raise TypeError(f"SEWScene needs a SEWArm, got {type(arm).__name__}")
        if visual_model is None:
            urdf = getattr(arm, "urdf", None)
            if not isinstance(urdf, str):
                raise ValueError(
                    "SEWScene needs the arm's visual geometry: pass visual_model="
                    "pinocchio.buildGeomFromUrdfString(arm.model, urdf_text, pinocchio.VISUAL), "
                    "or use an arm with a .urdf attribute holding its URDF text"
                )
            package_dirs = list(getattr(arm, "package_dirs", ()))  # package:// mesh roots (SEWArm.from_urdf)
            try:
                visual_model = pin.buildGeomFromUrdfString(arm.model, urdf, pin.VISUAL, package_dirs=package_dirs)
            except ValueError as exc:  # typically a package:// mesh whose package root was not given
                raise ValueError(
                    f"{exc} (package roots tried: {package_dirs or 'none'}; give them with "
                    "SEWArm.from_urdf(package_dirs=...) or k1207 view --package-dir DIR)"
                ) from exc
        self.arm = arm
        self.title = title if title is not None else repr(arm)
        self.server = None
        if viewer is None:
            from .viewer_server import start_local_server

            self.server = start_local_server()
            viewer = meshcat.Visualizer(zmq_url=self.server.zmq_url)
        if isinstance(viewer, RecordingWindow):
            viewer = meshcat.Visualizer(window=viewer)
        elif not isinstance(viewer.window, RecordingWindow):
            path = viewer.path
            viewer = meshcat.Visualizer(window=RecordingWindow(forward=viewer.window))
            viewer.path = path
        self.viewer = viewer
        self._pin = pin
        self._viz = MeshcatVisualizer(arm.model, None, visual_model)
        self._viz.initViewer(viewer=viewer)
        self._viz.loadViewerModel(rootNodeName=ARM_ROOT)
        self._shoulder_id = arm.model.getFrameId(arm.shoulder)
        self._visible: dict[str, bool] = {}
        self._label = ""
        self._facing = np.array([1.0, 0.6, 0.35]) / np.linalg.norm([1.0, 0.6, 0.35])  # towards the camera
        self._q: Array | None = None
        self._scale: float | None = None
        self.pose: ScenePose | None = None
        self.note = ""  # shown under ψ in the caption (set by animate)
        self._load_overlays()
        # meshcat's own grid stays at the page origin, which look_at moves to the middle of the arm:
        # it is replaced by one at z = 0 of F_0, inside the scene
        viewer["/Grid"].set_property("visible", False)
        viewer[GRID_PATH].set_object(_grid_object())
        viewer[GRID_PATH].set_property("visible", bool(grid))

    @property
    def window(self) -> Any:
        return self.viewer.window

    def url(self) -> str | None:
        """The page of the live server, or None with a :class:`RecordingWindow`."""
        return getattr(self.viewer.window, "web_url", None)

    def close(self) -> None:
        """Stop the server this scene started (if any)."""
        if self.server is not None:
            self.server.close()
            self.server = None

    # -- objects, once -----------------------------------------------------------------------

    def _load_overlays(self) -> None:
        import meshcat.geometry as mg

        vis = self.viewer
        vis["/Background"].set_property("top_color", list(BACKGROUND_COLOUR))
        vis["/Background"].set_property("bottom_color", list(BACKGROUND_COLOUR))
        square = mg.TriangularMeshGeometry(UNIT_SQUARE, [[0, 1, 2], [0, 2, 3]])
        for name, colour in (("sew", SEW_PLANE_COLOUR), ("vertical", VERTICAL_PLANE_COLOUR)):
            material = mg.MeshBasicMaterial(
                color=colour, opacity=PLANE_OPACITY, transparent=True, side=2, depthWrite=False
            )
            vis[PLANE_PATHS[name]].set_object(square, material)
        # drawn after the opaque arm and without depth test, so S, E, W show through the housings
        point = mg.MeshPhongMaterial(color=POINT_COLOUR, transparent=True, opacity=1.0, depthTest=False)
        for path in POINT_PATHS.values():
            vis[path].set_object(mg.Sphere(_POINT_RADIUS), point)
        for name, colour in VECTOR_COLOURS.items():
            material = mg.MeshPhongMaterial(color=colour)
            vis[VECTOR_PATHS[name][0]].set_object(mg.Cylinder(1.0, _SHAFT_RADIUS), material)
            head = mg.Cylinder(_HEAD_LENGTH, radiusTop=0.0, radiusBottom=_HEAD_RADIUS)
            vis[VECTOR_PATHS[name][1]].set_object(head, material)
        arc = mg.MeshPhongMaterial(color=ARC_COLOUR)
        for path in ARC_PATHS:
            vis[path].set_object(mg.Cylinder(1.0, _ARC_RADIUS), arc)
        vis[ARC_HEAD_PATH].set_object(mg.Cylinder(_HEAD_LENGTH, radiusTop=0.0, radiusBottom=_HEAD_RADIUS), arc)
        for name, path in LETTER_PATHS.items():
            vis[path].set_object(_label_object(name, _LETTER_HEIGHT, backing=(255, 255, 255, 0)))

    # -- placements at q ---------------------------------------------------------------------

    def _arm_nodes(self, q: Array) -> dict[str, Array]:
        """^0T of every visual geometry node (mesh scale applied, as Pinocchio's display does)."""
        pin, viz = self._pin, self._viz
        pin.forwardKinematics(viz.model, viz.data, q)
        pin.updateFramePlacements(viz.model, viz.data)
        pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
        nodes = {}
        for i, obj in enumerate(viz.visual_model.geometryObjects):
            T = viz.visual_data.oMg[i].homogeneous @ np.diag([*obj.meshScale, 1.0])
            nodes[viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)] = T
        return nodes

    def pose_at(self, q: ArrayLike) -> tuple[dict[str, Array], ScenePose]:
        """Arm node transforms and the overlay pose at one configuration q (7,)."""
        from ._checks import joint_vector

        q = joint_vector(q, self.arm.model.nq)
        st = self.arm.state(q)
        arm_nodes = self._arm_nodes(q)
        S = self._viz.data.oMf[self._shoulder_id].translation.copy()
        if self._scale is None:
            self._scale = float(np.linalg.norm(st.elbow.w)) or 1.0
        return arm_nodes, overlay_pose(S, st.elbow, self._scale, self._facing)

    def show(self, q: ArrayLike) -> ScenePose:
        """Move the arm and every overlay to q; returns the pose (``.caption`` says ψ or why not)."""
        arm_nodes, pose = self.pose_at(q)
        vis = self.viewer
        for path, T in arm_nodes.items():
            vis[path].set_transform(T)
        if pose.label != self._label:
            vis[LABEL_PATH].set_object(_label_object(pose.label))
            self._label = pose.label
            self._visible.pop(LABEL_PATH, None)  # a new object drops the node's properties: resend
        for path, (T, visible) in pose.nodes.items():
            vis[path].set_transform(T)
            if self._visible.get(path) is not visible:
                vis[path].set_property("visible", visible)
                self._visible[path] = visible
        self.pose, self._q = pose, np.asarray(q, dtype=np.float64)
        return pose

    def animate(self, qs: ArrayLike, fps: float = 10.0, repetitions: int = 1, play: bool = True) -> list[ScenePose]:
        """A meshcat animation through the configurations qs (N, 7), one frame each at ``fps``.

        The arm and every overlay are key-framed (position, quaternion, scale, visibility), so the
        overlays follow in the live page and in :meth:`static_html`. The scene is left at qs[0].
        """
        from meshcat.animation import Animation

        from ._checks import joint_vector

        qs = np.atleast_2d(joint_vector(qs, self.arm.model.nq, batch=True))
        if not (np.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be a positive number, got {fps!r}")
        anim = Animation(default_framerate=fps)
        poses, last = [], len(qs) - 1
        for i, q in enumerate(qs):
            arm_nodes, pose = self.pose_at(q)
            frame = anim.at_frame(self.viewer, i)
            nodes = {**{p: (T, True) for p, T in arm_nodes.items()}, **pose.nodes}
            label_T, label_visible = nodes.pop(LABEL_PATH)
            nodes[LABEL_PATH] = (label_T, False)  # while playing, each frame shows its own label
            for path, (T, visible) in nodes.items():
                _key(frame[path], T, visible)
            # frame i's label: keyed at i only (shown), and hidden at 0, i + 1 and the last frame
            label = _frame_label_path(i)
            self.viewer[label].set_object(_label_object(pose.label))
            self.viewer[label].set_property("visible", False)
            _key(frame[label], label_T, label_visible)
            for j in {0, i + 1, last} - {i}:
                if j <= last:
                    anim.at_frame(self.viewer, j)[label].set_property("visible", "boolean", False)
            poses.append(pose)
        self.show(qs[0])  # the still scene (before and after playing) is the first frame
        self.viewer.set_animation(anim, play=play, repetitions=repetitions)
        psis = np.degrees([p.psi for p in poses])
        defined = psis[np.isfinite(psis)]
        span = f"ψ from {defined.min():+.1f}° to {defined.max():+.1f}°" if defined.size else "ψ undefined throughout"
        undefined = int(np.sum(~np.isfinite(psis)))
        self.note = f"animation of {len(poses)} frames at {fps:g} fps: {span}" + (
            f" (undefined in {undefined} frames)" if undefined else ""
        )
        return poses

    def look_at(self, target: ArrayLike, position: ArrayLike) -> None:
        """Put the camera at ``position`` looking at ``target`` (both in F_0, m).

        meshcat 0.3.2's orbit controls always look at (and orbit about) the page origin, so the
        scene (``/meshcat``) and the grid are shown shifted by −target; node transforms inside
        ``/meshcat`` stay ^0T.
        """
        target = np.asarray(target, dtype=np.float64)
        offset = np.asarray(position, dtype=np.float64) - target
        shift = np.eye(4)
        shift[:3, 3] = -target
        self.viewer.set_transform(shift)
        self.viewer["/Axes"].set_transform(shift)
        # the camera sits in /Cameras/default/rotated, which meshcat turns by +90° about x (y up)
        local = [float(offset[0]), float(offset[2]), float(-offset[1])]
        self.viewer["/Cameras/default/rotated/<object>"].set_property("position", local)
        if np.linalg.norm(offset) > 0:
            self._facing = offset / np.linalg.norm(offset)
            if self._q is not None:
                self.show(self._q)  # turn the label to the new camera

    def fit_camera(self, direction: ArrayLike | None = None, margin: float = 1.15) -> None:
        """Aim the camera at the arm, S, E, W and the labels as shown by :meth:`show`.

        ``direction`` (F_0) points from the scene to the camera; by default it is normal to the
        plane halfway between the two patches (both seen obliquely), tilted up by 30°. The whole
        bounding sphere (× ``margin``) fits the 75° view, and the arm sits right of the middle,
        clear of the caption box of :meth:`static_html` at the bottom left.
        """
        if self.pose is None or self._q is None:
            raise ValueError("fit_camera needs a configuration: call show(q) first")
        if direction is None:
            direction = self._default_direction()
        u = np.asarray(direction, dtype=np.float64)
        u /= np.linalg.norm(u)
        V = self.arm.vertical
        right = np.cross(-u, V)
        right = right / np.linalg.norm(right) if np.linalg.norm(right) > 1e-6 else _complete_basis(u)[0]
        arm_points = [T[:3, 3] for T in self._arm_nodes(self._q).values()]
        label_T, label_visible = self.pose.nodes[LABEL_PATH]
        # the ψ label is about 0.3 m wide (0.45 m when it says why ψ is undefined): its two ends count
        half = 0.25 if self.pose.case else 0.15
        label = [label_T[:3, 3] + k * half * right for k in (-1, 1)] if label_visible else []
        pts = np.array([*self.pose.points.values(), *arm_points, *label])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre, radius = (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2
        target = centre - 0.3 * radius * right  # the arm appears right of the page's middle
        fov = np.radians(75.0)  # meshcat's default camera: 75° vertical field of view
        self.look_at(target, target + u * margin * radius / np.sin(fov / 2))

    def _default_direction(self) -> Array:
        assert self._q is not None  # fit_camera checked
        g = self.arm.state(self._q).elbow
        V = self.arm.vertical
        if not bool(g.defined):
            return np.array([1.0, 0.6, 0.35])
        half = float(g.psi) / 2
        bisector = np.cos(half) * g.ell_hat + np.sin(half) * np.cross(g.w_hat, g.ell_hat)
        # from inside the wedge between the patches, so ℓ̂ and p̂ fall on opposite sides of SW
        u = bisector - (bisector @ V) * V
        u = u / np.linalg.norm(u) if np.linalg.norm(u) > 1e-6 else np.array([1.0, 0.0, 0.0])
        return np.cos(np.radians(30)) * u + np.sin(np.radians(30)) * V

    # -- the standalone page -------------------------------------------------------------------

    def static_html(self) -> str:
        """meshcat's standalone page of the current scene, with the caption (ψ, legend) added."""
        page = self.viewer.static_html()
        caption = self.pose.caption if self.pose is not None else "no configuration shown yet"
        legend = STEREOGRAPHIC_LEGEND if self.arm.sew.name == "stereographic" else LEGEND
        box = caption_html(self.title, caption, self.note, legend)
        at = page.rfind("</body>")
        return page[:at] + box + page[at:] if at >= 0 else page + box

    def write_html(self, path: str | Path) -> Path:
        """Write :meth:`static_html` to ``path`` (parent directories made); returns the path."""
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(self.static_html(), encoding="utf-8")
        return out


def _key(node: Any, T: Array, visible: bool) -> None:
    """Key-frame T = [R diag(s), t] and visibility on an animation frame node."""
    t, R, s = _decompose(T)
    node.set_property("position", "vector3", t.tolist())
    node.set_property("quaternion", "quaternion", _js_quaternion(R))
    node.set_property("scale", "vector3", s.tolist())
    node.set_property("visible", "boolean", visible)


def _js_quaternion(R: Array) -> list[float]:
    """three.js order [x, y, z, w] of a rotation matrix."""
    from meshcat import transformations as tf

    M = np.eye(4)
    M[:3, :3] = R
    w, x, y, z = tf.quaternion_from_matrix(M)
    return [float(x), float(y), float(z), float(w)]
