"""`hairbot kinematics fk` prints the pose the model computes, for the flange and the comb."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from common.jaco import model as jm
from tools import kinematics as kinematics_cli


def _run(argv: list[str], capsys) -> dict:
    parser = argparse.ArgumentParser(prog="hairbot")
    kinematics_cli.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    assert args.func(args) == 0
    return json.loads(capsys.readouterr().out)


def test_fk_flange_and_comb(capsys):
    q = ["4.80", "2.92", "1.00", "4.20", "1.44", "1.32"]
    flange = _run(["kinematics", "fk", "--joints", *q], capsys)
    comb = _run(["kinematics", "fk", "--joints", *q, "--tool", "comb"], capsys)
    pose = jm.forward_kinematics(np.array(q, dtype=float))
    assert flange["frame"] == "flange"
    np.testing.assert_allclose(flange["position_m"], pose[:3, 3], atol=1e-6)
    np.testing.assert_allclose(flange["rotation"], pose[:3, :3], atol=1e-6)
    # The comb's teeth tips: 0.10 m along the hand's axis and 0.03 m beside it.
    gap = np.array(comb["position_m"]) - np.array(flange["position_m"])
    assert np.linalg.norm(gap) == pytest.approx(np.hypot(0.10, 0.03), abs=1e-5)
    assert gap @ pose[:3, 2] == pytest.approx(0.10, abs=1e-5)


def test_fk_needs_six_joints(capsys):
    parser = argparse.ArgumentParser(prog="hairbot")
    kinematics_cli.register(parser.add_subparsers(dest="command"))
    with pytest.raises(SystemExit):
        parser.parse_args(["kinematics", "fk", "--joints", "1", "2", "3"])
