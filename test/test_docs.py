"""The documentation: the generated parameter reference is current, the README stays a short
user's guide, no machine paths in the prose, and every relative link points at a file."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

def _prose() -> list[Path]:
    """The prose files kept free of machine paths (and whose links are checked)."""
    files = [REPO / "README.md", REPO / "experiments" / "README.md"]
    files += sorted((REPO / "docs").rglob("*.md"))
    files += sorted((REPO / "results").rglob("README.md"))
    return [f for f in files if f.is_file()]


_LINK = re.compile(r"\]\(([^)\s]+)\)")


def _broken_links(md: Path) -> list[str]:
    broken = []
    for target in _LINK.findall(md.read_text()):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
            continue  # a URL (https:, mailto:) or an anchor in the same file
        path = target.split("#", 1)[0]
        if not (md.parent / path).exists():
            broken.append(target)
    return broken


def test_parameters_md_is_generated_from_the_tables(tmp_path):
    out = tmp_path / "parameters.md"
    subprocess.run([sys.executable, str(REPO / "scripts" / "gen_parameters.py"), "--out", str(out)],
                   check=True, capture_output=True, text=True, timeout=120)
    committed = (REPO / "docs" / "parameters.md").read_text()
    assert out.read_text() == committed, \
        "docs/parameters.md differs from the nodes' parameter tables: run `python scripts/gen_parameters.py` and commit it"


def test_readme_is_a_short_users_guide():
    lines = (REPO / "README.md").read_text().splitlines()
    assert len(lines) <= 300, f"README.md has {len(lines)} lines (at most 300): move the detail into docs/"


def test_no_machine_paths_in_the_prose():
    for md in _prose():
        text = md.read_text()
        for bad in ("/work/", "/root/"):
            assert bad not in text, f"{md.relative_to(REPO)} names a machine path ({bad}...)"


def test_every_relative_link_of_the_readme_exists():
    broken = _broken_links(REPO / "README.md")
    assert not broken, f"README.md links to files that do not exist: {broken}"


def test_every_relative_link_of_the_other_docs_exists():
    broken = {str(md.relative_to(REPO)): b for md in _prose() if md.name != "README.md" or md.parent != REPO
              for b in [_broken_links(md)] if b}
    assert not broken, f"links to files that do not exist: {broken}"


#: References a reader of the repository cannot follow: the design card's sections (not in the
#: tree) and the tracker's issue numbers; the tree points at its own files instead.
_UNFOLLOWABLE = re.compile(r"SPEC §|SPEC's|\(SPEC\)|issue #\d+|issues? \d+\b")


def test_no_references_a_reader_cannot_follow():
    tracked = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True).stdout.split()
    text_files = [REPO / f for f in tracked
                  if f.endswith((".py", ".md", ".yaml", ".yml", ".sh", ".xml", ".cfg", ".ini", ".txt", ".toml"))
                  and "/runs/" not in f]
    found = [f"{p.relative_to(REPO)}:{n}" for p in text_files if p.is_file()
             for n, line in enumerate(p.read_text(errors="replace").splitlines(), 1)
             if _UNFOLLOWABLE.search(line) and p.name != "test_docs.py"]
    assert not found, f"references to the design card's sections or to issue numbers: {found[:10]}"
