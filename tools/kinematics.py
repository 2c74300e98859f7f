"""`hairbot kinematics fk`: the JACO 2's forward kinematics from the command line, as JSON.

    hairbot kinematics fk --joints 4.80 2.92 1.00 4.20 1.44 1.32 [--tool comb]

Joint angles are the Kinova SDK's, in radians. Prints the pose of the end effector ("flange":
Kinova's DH frame 6) or of the default comb's teeth tips, in the base frame: position in metres
and the 3x3 rotation matrix whose columns are the frame's x, y, z axes.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from common.jaco import model as jm

TOOLS = ("flange", "comb")


def pose_report(q: np.ndarray, tool_name: str) -> dict:
    """The JSON-ready pose of `tool_name` ("flange" or "comb") at joint angles q (6,) rad."""
    if tool_name not in TOOLS:
        raise ValueError(f"unknown tool {tool_name!r}; choose one of {', '.join(TOOLS)}")
    tool = jm.comb_tool() if tool_name == "comb" else None
    pose = jm.forward_kinematics(np.asarray(q, dtype=np.float64), tool)
    return {
        "frame": tool_name,
        "joints_rad": [float(v) for v in q],
        "position_m": [round(float(v), 6) for v in pose[:3, 3]],
        "rotation": [[round(float(v), 6) for v in row] for row in pose[:3, :3]],
    }


def _fk(args: argparse.Namespace) -> int:
    print(json.dumps(pose_report(np.array(args.joints), args.tool)))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("kinematics", help="JACO 2 kinematics (SDK joint angles, radians)")
    commands = parser.add_subparsers(dest="kinematics_command", metavar="COMMAND", required=True)
    fk = commands.add_parser("fk", help="print the flange or comb pose in the base frame as JSON")
    fk.add_argument("--joints", nargs=jm.N_JOINTS, type=float, required=True, metavar="Q", help="six joint angles, rad")
    fk.add_argument("--tool", choices=TOOLS, default="flange", help="frame to report (default: flange)")
    fk.set_defaults(func=_fk)
