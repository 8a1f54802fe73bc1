"""The user guide and the reference: README.md within its length, no dated or machine-bound
narrative in README.md and docs/, every relative link and every docs/ file the code names
present in the repository."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
GUIDES = [README, *DOCS, ROOT / "benchmarks" / "README.md"]
MAX_README_LINES = 400
LINK = re.compile(r"\[[^\]]*\]\(([^)#\s]+)(?:#[^)]*)?\)")
NARRATIVE = re.compile(r"\bthis (VM|machine|sandbox|box)\b|\b(idle|loaded|shared|slower|busy) VM\b"
                       r"|\b(today|yesterday)\b|\b20\d\d-\d\d-\d\d\b", re.I)


def test_the_readme_is_a_guide_of_bounded_length():
    lines = README.read_text().splitlines()
    assert len(lines) <= MAX_README_LINES, f"README.md has {len(lines)} lines (at most {MAX_README_LINES})"
    assert "not a certified safety function" in README.read_text().lower()


@pytest.mark.parametrize("path", GUIDES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_dates_or_machine_narrative(path):
    found = [f"{path.name}:{n}: {line.strip()}" for n, line in enumerate(path.read_text().splitlines(), 1)
             if NARRATIVE.search(line)]
    assert not found, "\n".join(found)


@pytest.mark.parametrize("path", [*GUIDES, ROOT / "CHANGELOG.md"], ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(path):
    missing = [target for target in LINK.findall(path.read_text())
               if "://" not in target and not (path.parent / target).exists()]
    assert not missing, f"{path.name}: links to missing files: {missing}"


def test_every_docs_file_the_code_names_exists():
    named = set()
    for folder in ("lwa4_posture_control", "test", "benchmarks", "config", "tools"):
        for source in (ROOT / folder).rglob("*"):
            if source.is_file() and source.suffix in (".py", ".yaml", "") and "__pycache__" not in source.parts:
                named.update(re.findall(r"docs/[a-z-]+\.md", source.read_text(errors="ignore")))
    assert named, "the code names no docs/ file"
    missing = sorted(name for name in named if not (ROOT / name).is_file())
    assert not missing, f"named in the code but absent: {missing}"
