"""The ``--html`` page in a real browser: headless Chromium (WebGL on SwiftShader) must draw the planes.

The planes use an unlit material at opacity α over a white background, so each of their pixels
is exactly round(α·colour + (1 − α)·255) where nothing else overlaps. The test counts pixels
within ±3 levels of that colour (rounding and antialiasing), in the page and in a control page
where only the two planes are hidden. Runs wherever Chromium is found; skips locally without
it, fails in CI (env CI set) without it.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from PIL import Image

from k1207 import K1207
from k1207.cli import SAMPLE_Q
from k1207.screenshot import find_chromium, screenshot
from k1207.viewer import (
    ARC_COLOUR,
    BACKGROUND_COLOUR,
    PLANE_OPACITY,
    PLANE_PATHS,
    SEW_PLANE_COLOUR,
    VERTICAL_PLANE_COLOUR,
    RecordingWindow,
    SEWScene,
)

SIZE = (800, 600)
LEVELS = 3  # ±3 of 255: rounding of the blend and the odd antialiased edge


@pytest.fixture(scope="module")
def chromium() -> str:
    found = find_chromium()
    if found is None:
        message = "Chromium not found (Debian: apt-get install chromium; test.sh does this as root)"
        if os.environ.get("CI"):
            pytest.fail(f"CI is set but {message}")
        pytest.skip(message)
    return found


def rgb(colour: int) -> np.ndarray:
    return np.array([(colour >> 16) & 255, (colour >> 8) & 255, colour & 255], dtype=float)


def blended(colour: int) -> np.ndarray:
    return PLANE_OPACITY * rgb(colour) + (1 - PLANE_OPACITY) * 255 * np.array(BACKGROUND_COLOUR)


def count(pixels: np.ndarray, target: np.ndarray) -> int:
    return int(np.sum(np.all(np.abs(pixels - np.round(target)) <= LEVELS, axis=-1)))


def render(tmp_path, chromium: str, name: str, hide_planes: bool) -> np.ndarray:
    scene = SEWScene(K1207(), viewer=RecordingWindow(), grid=False)
    scene.show(np.array(SAMPLE_Q))
    scene.fit_camera()
    if hide_planes:
        for path in PLANE_PATHS.values():
            scene.viewer[path].set_property("visible", False)
    page = scene.write_html(tmp_path / f"{name}.html")
    png = screenshot(page, tmp_path / f"{name}.png", size=SIZE, chromium=chromium)
    with Image.open(png) as image:
        assert image.size == SIZE
        return np.asarray(image.convert("RGB"), dtype=float)


@pytest.fixture(scope="module")
def renders(tmp_path_factory, chromium) -> dict[str, np.ndarray]:
    tmp = tmp_path_factory.mktemp("browser")
    return {name: render(tmp, chromium, name, hide) for name, hide in (("scene", False), ("no_planes", True))}


def test_both_planes_are_drawn(renders):
    total = SIZE[0] * SIZE[1]
    for colour in (SEW_PLANE_COLOUR, VERTICAL_PLANE_COLOUR):
        target = blended(colour)
        shown, hidden = count(renders["scene"], target), count(renders["no_planes"], target)
        print(f"plane {colour:06x}: blend {np.round(target)} in {shown} px with planes, {hidden} px without")
        assert shown > 0.01 * total, "the plane's translucent colour covers less than 1% of the picture"
        assert hidden < 0.0005 * total, "that colour appears without the plane: the count would prove nothing"


def test_arm_and_arc_are_drawn(renders):
    px = renders["scene"]
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    orange = np.sum((r > 180) & (g > 80) & (g < 180) & (b < 90))  # the URDF's lit orange housings
    arc = rgb(ARC_COLOUR)
    magenta = np.sum((np.abs(r - arc[0]) < 80) & (g < 90) & (np.abs(b - arc[2]) < 80))  # lit magenta arc
    background = np.sum(np.all(px == 255, axis=-1))
    print(f"orange {orange} px, magenta {magenta} px, white {background} px of {px.shape[0] * px.shape[1]}")
    assert orange > 1000 and magenta > 100
    assert 0.2 < background / (SIZE[0] * SIZE[1]) < 0.95  # not blank, not a blank page either


def test_cli_screenshot_writes_the_scene(chromium, tmp_path, capsys, monkeypatch):
    """`k1207 screenshot` end to end: exit 0, says where it wrote, a PNG of --size showing the arm."""
    from k1207.cli import main

    monkeypatch.setenv("K1207_CHROMIUM", chromium)
    out = tmp_path / "shot.png"
    assert main(["screenshot", "--out", str(out), "--size", "640x480"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with Image.open(out) as image:
        assert image.size == (640, 480)
        px = np.asarray(image.convert("RGB"), dtype=float)
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    orange = np.sum((r > 180) & (g > 80) & (g < 180) & (b < 90))  # the arm's housings, as above
    background = np.sum(np.all(px == 255, axis=-1)) / (640 * 480)
    assert orange > 300 and 0.2 < background < 0.95, (orange, background)
