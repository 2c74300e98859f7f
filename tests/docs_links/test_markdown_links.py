"""Every relative link in the repository's markdown files points at a file or folder that exists.

Links are `[text](target)` and `![alt](target)` outside code (fenced blocks and `inline code`), and
reference definitions `[name]: target`. Web links (http, https, mailto) and pure #anchors are skipped;
a target's #anchor is stripped. The files checked are git's: tracked, or new and not ignored.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path
from urllib.parse import unquote

import pytest

REPO = Path(__file__).resolve().parents[2]
FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.MULTILINE | re.DOTALL)
INLINE_CODE = re.compile(r"(`+).+?\1", re.DOTALL)
INLINE_LINK = re.compile(r"\[[^\]]*\]\(\s*(<[^>]*>|[^)\s]+)(?:\s+[\"'(][^)]*)?\)")
REFERENCE = re.compile(r"^ {0,3}\[[^\]]+\]:[ \t]*(<[^>]*>|\S+)(?:[ \t]+(?:\"[^\"]*\"|'[^']*'|\([^)]*\)))?[ \t]*$", re.MULTILINE)
SKIPPED = re.compile(r"^(https?:|mailto:|#)", re.IGNORECASE)
# Known and not a docs fix: the generated schema tables write arrays as `array[uint8](N,N)` (common/wire.py),
# which markdown renders as a link to "N,N". Strict: once the generator escapes it, drop this entry.
KNOWN_BROKEN: dict[str, str] = {}  # file -> why its broken links are expected (none today)


def markdown_files() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z", "--", "*.md"],
                             cwd=REPO, capture_output=True, check=True).stdout.decode()
        paths = {REPO / p for p in out.split("\0") if p}
    except (OSError, subprocess.CalledProcessError):  # no git (an unpacked tarball): every .md outside hidden folders
        paths = {p for p in REPO.rglob("*.md") if not any(part.startswith(".") for part in p.relative_to(REPO).parts)}
    return sorted(p for p in paths if p.is_file())


def link_targets(text: str) -> list[str]:
    """The link targets of a markdown text, code left out."""
    text = INLINE_CODE.sub("", FENCE.sub("", text))
    found = [m.group(1) for m in INLINE_LINK.finditer(text)] + [m.group(1) for m in REFERENCE.finditer(text)]
    return [t[1:-1] if t.startswith("<") else t for t in found]


def broken_links(md: Path) -> list[str]:
    broken = []
    for target in link_targets(md.read_text(encoding="utf-8")):
        if SKIPPED.match(target):
            continue
        path = unquote(target.split("#", 1)[0])
        if path and not (md.parent / path).exists():
            broken.append(target)
    return broken


def test_link_targets_are_found_outside_code_only():
    text = (
        "See [a](a.md), ![b](img/b.png \"title\"), [c](<with space.md>), [d](https://x.org/y) and [e](#here).\n"
        "`[not](inline.md)`\n```\n[not](fenced.md)\n```\n[ref]: ref.md\n[0, 1]: 0 on flat texture, not a definition\n"
    )
    assert link_targets(text) == ["a.md", "img/b.png", "with space.md", "https://x.org/y", "#here", "ref.md"]


def test_a_missing_target_is_reported(tmp_path):
    (tmp_path / "here.md").write_text("x")
    md = tmp_path / "doc.md"
    md.write_text("[ok](here.md#part) [gone](missing.md#part) [web](http://example.org) [top](#top)\n")
    assert broken_links(md) == ["missing.md#part"]


def _cases():
    for md in markdown_files():
        rel = md.relative_to(REPO).as_posix()
        marks = [pytest.mark.xfail(strict=True, reason=KNOWN_BROKEN[rel])] if rel in KNOWN_BROKEN else []
        yield pytest.param(md, id=rel, marks=marks)


@pytest.mark.parametrize("md", _cases())
def test_relative_links_resolve(md: Path):
    assert not broken_links(md), f"{md.relative_to(REPO)}: broken relative links {broken_links(md)}"
