"""The documentation site (issue 23, item 1): README.md is the front page, docs/*.md the pages mkdocs.yml builds.

Without MkDocs installed the links and the nav are still checked here; with it (`pip install '.[docs]'`,
as .ci/run does) the strict build runs too: a broken link, a missing anchor, a page left out of the
nav or an API entry whose object is gone fails it.
"""
from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DOCS = REPO / "docs"
PAGES = sorted(DOCS.glob("*.md"))
LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)")


def slug(heading: str) -> str:
    """The anchor Python-Markdown's toc extension (MkDocs' default) gives a heading."""
    text = re.sub(r"[`*_]", "", heading).strip().lower()
    text = re.sub(r"[^\w\s-]", "", text)
    return re.sub(r"[-\s]+", "-", text).strip("-")


def anchors(page: Path) -> set[str]:
    found, fenced = set(), False
    for line in page.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            fenced = not fenced
        elif not fenced and re.match(r"#{1,6} ", line):
            found.add(slug(line.lstrip("#")))
    return found


def relative_links(page: Path):
    fenced = False
    for number, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1):
        if line.startswith("```"):
            fenced = not fenced
            continue
        if fenced:
            continue
        for target in LINK.findall(re.sub(r"`[^`]*`", "", line)):
            if not re.match(r"[a-z]+:", target):
                yield number, target


@pytest.mark.parametrize("page", [REPO / "README.md", *PAGES], ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_reaches_a_file_and_its_anchor(page):
    broken = []
    for number, target in relative_links(page):
        path, _, anchor = target.partition("#")
        goal = (page.parent / path).resolve() if path else page
        if not goal.exists():
            broken.append(f"line {number}: {target} (no such file)")
        elif anchor and goal.suffix == ".md" and anchor not in anchors(goal):
            broken.append(f"line {number}: {target} (no heading #{anchor} in {goal.name})")
    assert broken == []


def test_every_page_is_in_the_nav_and_every_nav_entry_is_a_page():
    nav = re.findall(r"^\s+- [^:]+: (\S+\.md)\s*$", (REPO / "mkdocs.yml").read_text(encoding="utf-8"), re.M)
    assert sorted(nav) == sorted(page.name for page in PAGES)
    assert len(nav) == len(set(nav))


def test_the_front_page_links_every_page_and_stays_a_front_page():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    linked = {target.partition("#")[0] for _, target in relative_links(REPO / "README.md")}
    assert {f"docs/{page.name}" for page in PAGES if page.name != "index.md"} <= linked
    assert len(readme.splitlines()) <= 300               # the reference lives in docs/


def _installed_as_files() -> bool:
    """mkdocstrings reads the installed package's files; an editable install maps mmgen.runtime to
    another folder, which it cannot follow (`pip install '.[docs]'` without -e is what .ci/run does)."""
    import mmgen
    import mmgen.runtime

    return Path(mmgen.runtime.__file__).parent.parent == Path(mmgen.__file__).parent


@pytest.mark.skipif(importlib.util.find_spec("mkdocs") is None, reason="MkDocs not installed: pip install '.[docs]'")
def test_the_site_builds_strictly(tmp_path):
    if not _installed_as_files():
        pytest.skip("an editable install: the API reference needs `pip install '.[docs]'` (not -e)")
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                          cwd=REPO, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    api = (tmp_path / "site" / "api" / "index.html").read_text(encoding="utf-8")
    for name in ("mmgen.api.solver", "mmgen.layout.parameter_layout", "mmgen.runtime.campaign.read_runs"):
        assert f'id="{name}"' in api, name                 # the reference is generated from the docstrings
