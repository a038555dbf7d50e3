"""``k1207 track``: the command runs, its numbers are the library's, bad options get clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from k1207 import K1207
from k1207.cli import main
from k1207.cli_track import TRACK_Q, parse_psi_profile
from k1207.control import Circle, sinusoid, track


def test_track_json_matches_the_library(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    png = tmp_path / "track.png"
    assert main(["track", "--duration", "0.5", "--json", "--plot", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    arm = K1207()
    q0 = np.array(TRACK_Q)
    t = np.arange(0.0, 0.5 + 5e-4, 1e-3)
    T_d, _ = Circle(arm.fk(q0), 0.05, 0.2, 0.5)(t)
    psi_d, _ = sinusoid(arm.elbow_angle(q0), 1.0472, 10.0)(t)
    ref = track(arm, q0, t, T_d, psi_d).summary()
    assert out["max_pose_error"] == pytest.approx(ref["max_pose_error"], rel=1e-9)
    assert out["samples"] == 501 and out["limited_samples"] == 0
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_track_html_animation(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    page = tmp_path / "track.html"
    assert main(["track", "--line", "0.02,0,0.01", "--psi", "hold", "--duration", "0.3", "--html", str(page)]) == 0
    assert "wrote" in capsys.readouterr().out
    text = page.read_text(encoding="utf-8")
    assert "<html" in text.lower() and "animation of 4 frames" in text  # 0.3 s at 10 fps, every 100th sample


def test_psi_profiles_parse() -> None:
    assert parse_psi_profile("hold", 0.3, 5.0)(np.array([2.0]))[0][0] == 0.3
    psi, _ = parse_psi_profile("ramp:10", 0.0, 5.0, degrees=True)(np.array([5.0]))
    assert psi[0] == pytest.approx(np.deg2rad(10.0))
    psi, _ = parse_psi_profile("sin:0.5,4", 0.1, 5.0)(np.array([1.0]))
    assert psi[0] == pytest.approx(0.1 + 0.5)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["track", "--psi", "wobble"], "--psi expects"),
        (["track", "--circle", "0.05"], "--circle expects 2"),
        (["track", "--duration", "-1"], "--duration"),
        (["track", "--rate", "100", "--gain", "300"], "unstable"),
    ],
)
def test_track_bad_options(argv: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) if message != "unstable" else _returns(2):
        main(argv)
    assert message in capsys.readouterr().err


class _returns:
    """Context manager: the call inside returns (main's exit status printed errors) instead of raising."""

    def __init__(self, status: int) -> None:
        self.status = status

    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> bool:
        return exc[0] is None
