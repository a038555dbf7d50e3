"""The command line: urdf and fk."""

from __future__ import annotations

import json

import numpy as np
import pytest

from k1207 import K1207, urdf_text
from k1207.cli import main

from .helpers import PANDA_MISSING, missing_extra, panda_available


def test_urdf_to_stdout_and_file(capsys, tmp_path):
    assert main(["urdf"]) == 0
    assert capsys.readouterr().out == urdf_text()
    out = tmp_path / "z.urdf"
    assert main(["urdf", "--zero-offset", "-o", str(out)]) == 0
    assert out.read_text() == urdf_text(zero_offset=True)


def test_urdf_limits_option(capsys):
    assert main(["urdf", "--limit", "joint_2=-1.5,1.5", "--limit", "joint_4=-2.2,0"]) == 0
    assert capsys.readouterr().out == urdf_text(limits={"joint_2": (-1.5, 1.5), "joint_4": (-2.2, 0.0)})
    for bad, said in (
        (["joint_2=1.5"], "expected JOINT=LO,HI"),
        (["joint_9=0,1"], "unknown joint 'joint_9'"),
        (["joint_2=1,-1"], "joint_2: expected finite lower <= upper"),
        (["joint_2=0,1", "joint_2=0,2"], "joint_2 is given twice"),
    ):
        with pytest.raises(SystemExit) as exc:
            main(["urdf", *(arg for spec in bad for arg in ("--limit", spec))])
        assert exc.value.code == 2 and said in capsys.readouterr().err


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


def test_no_arguments_prints_usage_and_exits_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main([])
    assert exc.value.code == 2
    assert "usage: k1207" in capsys.readouterr().err


def test_top_level_help_names_every_subcommand_and_an_example(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for sub in ("urdf", "fk", "ik", "self-motion", "view", "screenshot", "validate"):
        assert sub in out
    assert "``" not in out  # no reStructuredText markup from a docstring
    assert "k1207 fk --q" in out and "k1207 <command> --help" in out


@pytest.mark.parametrize("sub", ["urdf", "fk", "ik", "self-motion", "view", "screenshot", "validate"])
def test_every_subcommand_help_has_a_description(sub, capsys):
    with pytest.raises(SystemExit):
        main([sub, "--help"])
    out = capsys.readouterr().out
    _usage, _, rest = out.partition("\n\n")
    assert not rest.startswith("options:"), f"k1207 {sub} --help has no description"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["fk", "--panda", "--zero-offset"], "--zero-offset"),
        (["fk", "--urdf", "x.urdf", "--zero-offset"], "--zero-offset"),
        (["fk", "--shoulder", "link_3"], "--shoulder"),
        (["fk", "--lock", "joint_7"], "--lock"),
        (["fk", "--package-dir", "/tmp"], "--package-dir"),
    ],
)
def test_arm_options_that_would_be_ignored_are_refused(argv, message, capsys):
    """An option the chosen arm does not use is an error, not silently dropped."""
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_the_examples_of_the_top_level_help_parse():
    from k1207.cli import EPILOG, build_parser

    examples = [ln.split("  ")[1] for ln in EPILOG.splitlines() if ln.startswith("  k1207 ")]
    assert len(examples) >= 4
    for example in examples:
        args = build_parser().parse_args(example.split()[1:])
        assert callable(args.func)


def test_panda_frame_options_override_the_defaults():
    from k1207.cli import arm_from_args, build_parser

    if not panda_available():
        missing_extra(PANDA_MISSING)
    arm = arm_from_args(build_parser().parse_args(["fk", "--panda", "--wrist", "panda_link6"]))
    assert (arm.shoulder, arm.elbow, arm.wrist) == ("panda_link1", "panda_link4", "panda_link6")


def test_fk_summary_takes_one_configuration_as_any_array_like():
    from k1207.report import fk_summary

    arm = K1207()
    q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
    assert fk_summary(arm, q)["psi"] == pytest.approx(arm.elbow_angle(q), abs=1e-15)
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        fk_summary(arm, np.zeros((2, 7)))
