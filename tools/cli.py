"""The `hairbot` command: one entry point, sub-commands registered by the modules that own them.

Each module in COMMAND_MODULES exposes `register(subparsers)`, which adds its sub-commands with
`parser.set_defaults(func=handler)`; a handler takes the parsed args and returns an exit code.
Modules are imported lazily (only the one whose command runs pays for torch, rerun, ...).
"""

from __future__ import annotations

import argparse
import importlib
import sys

# (command name, module that registers it, one-line help). Kept here so `hairbot --help` is fast.
COMMAND_MODULES: list[tuple[str, str, str]] = [
    ("up", "tools.launcher", "start every service on this machine with a live status table"),
    ("run", "tools.launcher", "run one service in the foreground"),
    ("status", "tools.launcher", "list live services from their liveliness tokens"),
    ("record", "common.recording", "record bus messages to an MCAP file"),
    ("replay", "common.recording", "republish an MCAP recording with its original timing"),
    ("bench", "benchmarks.cli", "benchmarks that print a table (or --json)"),
    ("sim", "tools.sim", "the simulated head, hair and Kinect"),
    ("plan", "tools.plan", "plan a combing path on one image (offline)"),
    ("placement", "studies.placement", "where to put the arm relative to the chair for the most reachable hair"),
    ("eval-paths", "studies.path_study", "score the path planners on the paper-style simulated set"),
    ("kinematics", "tools.kinematics", "JACO 2 forward kinematics"),
    ("stroke", "tools.stroke_client", "plan a stroke from a start pixel; with --accept run it and wait"),
    ("session", "tools.session_client", "comb stroke after stroke where the hair is least neat, each stroke accepted"),
    ("certs", "tools.certs", "make the bus's certificate authority and one certificate per role (TLS, access control)"),
    ("head-reference", "tools.head_reference", "save the frame the head estimate counts from (running system)"),
    ("segment", "training.cli", "segment the hair in one image (offline)"),
    ("train-segmenter", "training.cli", "train the hair segmentation network"),
    ("train-outline", "training.cli", "train the outline refiner of a trained segmenter"),
    ("eval-segmenter", "training.evaluation", "score the segmenter per style, colour and view"),
    ("eval-photos", "training.photo_evaluation", "score the segmenter on labelled real photographs"),
    ("teach", "training.teach", "teach the segmenter a person from a few corrected frames"),
]


def build_parser(argv: list[str]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hairbot", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    wanted = argv[0] if argv else None
    owner = next((module for name, module, _ in COMMAND_MODULES if name == wanted), None)
    if owner is not None:
        importlib.import_module(owner).register(subparsers)
    else:  # no or unknown command: list them all without importing anything heavy
        for name, _, help_text in COMMAND_MODULES:
            subparsers.add_parser(name, help=help_text)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        parser = build_parser(argv)
    except ModuleNotFoundError as exc:  # e.g. a role's image, which holds only its process
        print(f"hairbot {argv[0]}: this install lacks the Python module {exc.name!r}. The offline commands "
              "(bench, studies, training) need a checkout with `pip install -e '.[bench]'`; each process "
              "needs its dependency group (docs/architecture.md)", file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
