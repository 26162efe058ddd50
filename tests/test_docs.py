"""The README and docs/ point at files the repository holds (a newcomer follows them first)."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
REPOSITORY_PATH = re.compile(r"`((?:clap_core|clap_cli|bench|examples|docs|tests)/[\w./-]*\w)`")
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


@pytest.mark.parametrize("doc", DOCS, ids=[d.name for d in DOCS])
def test_every_path_a_doc_names_exists(doc):
    text = doc.read_text()
    named = [(doc.parent / link) for link in LINK.findall(text) if not re.match(r"[a-z]+:", link)]
    named += [ROOT / path for path in REPOSITORY_PATH.findall(text)]
    assert [str(p.relative_to(ROOT)) for p in named if not p.exists()] == []


def test_the_readme_is_a_front_door_not_a_manual():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 300
