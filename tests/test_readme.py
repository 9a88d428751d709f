"""The README stays a front door, and no link in it or in docs/ points nowhere."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
#: The README's size limit, in characters; the reference lives in docs/.
README_MAX_CHARS = 10_000

_FENCE = re.compile(r"^(```|~~~).*?^\1", re.M | re.S)
_CODE_SPAN = re.compile(r"`[^`\n]*`")
_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*#*\s*$", re.M)


def _prose(text: str) -> str:
    """``text`` without fenced code blocks and code spans, where brackets are not links."""
    return _CODE_SPAN.sub("", _FENCE.sub("", text))


def _links(path: Path) -> list[str]:
    return _LINK.findall(_prose(path.read_text(encoding="utf-8")))


def _anchors(path: Path) -> set[str]:
    """GitHub's heading anchors: lower case, punctuation dropped, spaces as '-', repeats numbered."""
    seen: dict[str, int] = {}
    out = set()
    for title in _HEADING.findall(_FENCE.sub("", path.read_text(encoding="utf-8"))):
        slug = re.sub(r"[^\w\- ]", "", title.replace("`", "").strip().lower()).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def _is_relative(target: str) -> bool:
    return not re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I)  # http:, https:, mailto:, ...


def test_readme_is_under_the_limit():
    size = len(README.read_text(encoding="utf-8"))
    assert size < README_MAX_CHARS, f"README.md has {size} characters; move reference material to docs/"


def test_docs_exist():
    assert DOCS, "docs/ has no Markdown files"


@pytest.mark.parametrize("page", [README, *DOCS], ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_point_at_existing_files(page):
    broken = []
    for target in filter(_is_relative, _links(page)):
        file_part, _, anchor = target.partition("#")
        dest = (page.parent / file_part).resolve() if file_part else page
        if not dest.exists():
            broken.append(f"{target}: no file {dest.relative_to(ROOT) if dest.is_relative_to(ROOT) else dest}")
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            broken.append(f"{target}: no heading #{anchor} in {dest.relative_to(ROOT)}")
    assert not broken, f"{page.relative_to(ROOT)}: broken links:\n" + "\n".join(broken)


def test_the_link_finder_finds_links(tmp_path):
    page = tmp_path / "p.md"
    page.write_text("See [a](a.md#x) and ![f](figures/f.png).\n\n```\n[not](code.md)\n```\n`[nor](span.md)`\n")
    assert _links(page) == ["a.md#x", "figures/f.png"]
    heading = tmp_path / "h.md"
    heading.write_text("# rbsteer `verify`\n## From random initial states\n## Tests\n## Tests\n")
    assert _anchors(heading) == {"rbsteer-verify", "from-random-initial-states", "tests", "tests-1"}


def test_readme_and_commands_name_every_builtin_design():
    from design.library import ALL

    for page in (README, ROOT / "docs" / "commands.md"):
        text = page.read_text(encoding="utf-8")
        missing = [n for n in ALL if f"`{n}`" not in text]
        assert not missing, f"{page.name} does not name the built-in designs {missing}"


def test_readme_command_table_lists_every_command():
    from rbsteer.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    text = README.read_text(encoding="utf-8")
    missing = [c for c in sub.choices if f"| `rbsteer {c}` |" not in text]
    assert not missing, f"README.md's command table misses {missing}"
