"""The command line: urdf and fk."""

from __future__ import annotations

import json

import numpy as np
import pytest

from k1207 import K1207, urdf_text
from k1207.cli import main


def test_urdf_to_stdout_and_file(capsys, tmp_path):
    assert main(["urdf"]) == 0
    assert capsys.readouterr().out == urdf_text()
    out = tmp_path / "z.urdf"
    assert main(["urdf", "--zero-offset", "-o", str(out)]) == 0
    assert out.read_text() == urdf_text(zero_offset=True)


def test_fk_json_matches_api(capsys):
    q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
    assert main(["fk", "--q", ",".join(map(str, q)), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    arm = K1207()
    np.testing.assert_allclose(data["T07"], arm.fk(q), atol=1e-15)
    np.testing.assert_allclose(data["J07"], arm.jacobian(q), atol=1e-15)
    assert data["psi"] == pytest.approx(arm.elbow_angle(q), abs=1e-15)


def test_fk_degrees(capsys):
    assert main(["fk", "--q", "0,10,20,30,40,50,60", "--deg", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(data["q"], np.deg2rad([0, 10, 20, 30, 40, 50, 60]))


def test_fk_table_is_readable(capsys):
    assert main(["fk"]) == 0
    out = capsys.readouterr().out
    assert "0T7" in out and "ψ =" in out and "[ω; v]" in out


def test_bad_q_on_the_command_line(capsys):
    with pytest.raises(SystemExit):
        main(["fk", "--q", "1,2,3"])
    assert "7 comma-separated numbers" in capsys.readouterr().err
