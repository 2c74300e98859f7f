"""Every command the docs name still exists: each `hairbot COMMAND` of the README's table (and each
`hairbot bench` / `hairbot sim` sub-command) answers --help, and each `python -m MODULE` of the
project that a markdown file or a docstring names is a runnable module of this tree."""

from __future__ import annotations

import importlib.util
import re
import subprocess

import pytest

from tests.conftest import REPO, hairbot

OWN_PACKAGES = ("common", "services", "sim_world", "tools", "benchmarks", "studies", "training")


def tracked_text_files() -> list[str]:
    out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "--", "*.md", "*.py"],
                         cwd=REPO, capture_output=True, text=True, check=True)
    return [f for f in out.stdout.split() if not f.startswith("tests/")]


def readme_commands() -> list[list[str]]:
    """`hairbot NAME` of each row of the README's Commands table, with `bench`/`sim` sub-commands."""
    table = (REPO / "README.md").read_text().split("## Commands", 1)[1].split("\n## ", 1)[0]
    commands: list[list[str]] = []
    for row in re.findall(r"^\| `hairbot ([^`]+)`", table, flags=re.M):
        name, _, rest = row.partition(" ")
        commands.append([name])
        if name in ("bench", "sim"):
            commands += [[name, sub] for sub in rest.split(" ")[0].replace("\\", "").split("|")]
    for row in re.findall(r"(?<=` / )`([a-z-]+)`", table):  # "hairbot segment ... / train-segmenter / ..."
        commands.append([row])
    return commands


def documented_modules() -> list[str]:
    found: set[str] = set()
    for rel in tracked_text_files():
        text = (REPO / rel).read_text(errors="replace")
        found |= {m for m in re.findall(r"python -m ([A-Za-z_][\w.]*)", text) if m.split(".")[0] in OWN_PACKAGES}
    return sorted(found)


def test_the_readme_table_is_read():
    names = [c[0] for c in readme_commands()]
    assert {"up", "run", "stroke", "bench", "train-segmenter", "eval-segmenter"} <= set(names)
    assert ["bench", "strokes"] in readme_commands() and ["sim", "figures"] in readme_commands()


@pytest.mark.parametrize("command", readme_commands(), ids=" ".join)
def test_each_readme_command_answers_help(command):
    done = subprocess.run(hairbot(*command, "--help"), cwd=REPO, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "usage: hairbot" in done.stdout


@pytest.mark.parametrize("module", documented_modules())
def test_each_documented_python_m_module_runs_as_a_script(module):
    spec = importlib.util.find_spec(module)
    assert spec is not None and spec.origin, f"`python -m {module}` is named in the docs but there is no such module"
    source = open(spec.origin).read()
    assert '__name__ == "__main__"' in source, f"`python -m {module}` would import it and do nothing"


def test_each_service_readme_names_the_group_its_process_installs():
    from services import SERVICES
    from tools.dependency_groups import SERVICE_GROUPS

    for name in SERVICES:
        readme = (REPO / "services" / name / "README.md").read_text()
        assert f'pip install -e ".[{SERVICE_GROUPS[name]}]"' in readme, name
