"""The repository stands on its own: its README, docs, data files, source, tests and benchmarks
point at nothing outside it (no design notes, no source text, no tracker) and every link
between documents resolves."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TEXTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "src" / "hrcopt" / "data").rglob("*.csv")),
         *sorted((ROOT / "src" / "hrcopt").rglob("*.py")), *sorted((ROOT / "bench").glob("*.py")),
         *sorted(p for p in (ROOT / "tests").rglob("*.py") if p.name != "test_standalone.py")]
OUTSIDE = re.compile(r"DESIGN\.md|\.\./shared|\bthe seed\b|\bseed's\b|\bseed/\d|\bthe issue\b|\bissue \d+|\bpaired\s+design\b",
                     re.IGNORECASE)


@pytest.mark.parametrize("path", TEXTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_mention_of_what_is_not_in_the_repository(path):
    found = [(k, m.group(0)) for k, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1)
             for m in OUTSIDE.finditer(line)]
    assert found == [], found


@pytest.mark.parametrize("path", [p for p in TEXTS if p.suffix == ".md"], ids=lambda p: str(p.relative_to(ROOT)))
def test_links_between_documents_resolve(path):
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", path.read_text(encoding="utf-8")):
        if "://" in target:
            continue
        assert (path.parent / target).exists(), f"{path.relative_to(ROOT)} links to {target}, which does not exist"


@pytest.mark.parametrize("path", [p for p in TEXTS if p.suffix == ".md"], ids=lambda p: str(p.relative_to(ROOT)))
def test_the_tests_a_document_cites_exist(path):
    cited = sorted(set(re.findall(r"\btests/[\w/]+\.py\b", path.read_text(encoding="utf-8"))))
    missing = [c for c in cited if not (ROOT / c).exists()]
    assert missing == [], f"{path.relative_to(ROOT)} cites {', '.join(missing)}, which do not exist"
