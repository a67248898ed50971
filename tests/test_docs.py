"""The documentation lives in the repository: every relative Markdown link in README.md and
docs/*.md resolves to a file, every docs page that the code, the cases or the tests name
exists, and no file refers to specification files outside the repository.  Plain file
reads, no simulation."""

import re
from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
MARKDOWN = [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]
NAMING = [ROOT / "README.md", *(p for d in ("taichi_sph", "cases", "tests") for p in sorted((ROOT / d).rglob("*"))
                                if p.is_file() and p.suffix in (".py", ".toml", ".md", ".csv", ".txt"))]

# docs pages written on other branches at the same time: until they are merged, links and
# mentions of them are left to test_pages_written_elsewhere_are_in_docs (a skip, not a
# failure).  Drop a name here once its page is in docs/.
PENDING: set = set()  # pages linked before they are merged (none now)

SKIP_DIRS = {".git", ".venv", "__pycache__", ".pytest_cache", "runs", "build", "dist", ".gl", ".whl"}
MAX_BYTES = 4_000_000  # larger files (none are tracked) are not data that names a document

LINK = re.compile(r"\[[^\]\n]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.M | re.S)
INLINE_CODE = re.compile(r"`[^`\n]*`")
DOCS_PAGE = re.compile(r"docs/([A-Za-z0-9_.-]+?\.md)\b")

# what no file may contain (bytes, so binary files are read too); written so that this file
# does not match itself
FORBIDDEN = {
    "a bare spec file name (FLUID or WALLS .md; the pages are docs/fluid.md and docs/walls.md)":
        re.compile(rb"\b(FLUID|WALLS)\.md"),
    "a path up into the internal spec folder (dot-dot, shared)": re.compile(rb"\.\./shared/"),
    "a path into the internal spec folder (shared, then physics or reference)":
        re.compile(rb"shared/(physics|reference)\b"),
}
# outside docs/ the model pages are named with their folder: a bare page name after a space,
# a bracket or a backtick (prose in a docstring, comment or message) is a dangling reference;
# a quoted name in code is not
BARE_PAGE = re.compile(rb"(?:^|(?<=[\s(`\[]))(fluid|walls)\.md\b", re.M)


def _links(path: Path) -> list[str]:
    """The link targets of a Markdown file, code blocks and code spans left out."""
    text = INLINE_CODE.sub("", FENCE.sub("", path.read_text(encoding="utf-8")))
    return LINK.findall(text)


def _relative(target: str) -> str | None:
    """The file part of a relative link (None for URLs, mail and in-page anchors)."""
    if re.match(r"^[A-Za-z][A-Za-z0-9+.-]*:", target) or target.startswith("#"):
        return None
    return target.split("#", 1)[0].split("?", 1)[0] or None


def _pending(path: Path) -> bool:
    return path.parent == DOCS and path.name in PENDING and not path.exists()


def _repository_files():
    """Every file of the working tree outside .git, virtual environments, caches and outputs."""
    stack = [ROOT]
    while stack:
        folder = stack.pop()
        for p in sorted(folder.iterdir()):
            if p.is_symlink():
                continue
            if p.is_dir():
                if p.name in SKIP_DIRS or p.name.endswith(".egg-info") or (p / "pyvenv.cfg").exists():
                    continue
                stack.append(p)
            elif p.is_file() and p.stat().st_size <= MAX_BYTES:
                yield p


def test_docs_folder_has_the_model_pages():
    for name in ("README.md", "fluid.md", "walls.md", "user_guide.md"):
        assert (DOCS / name).is_file(), f"docs/{name} is missing"


def test_relative_links_resolve():
    broken = []
    for md in MARKDOWN:
        for target in _links(md):
            rel = _relative(target)
            if rel is None:
                continue
            dest = (md.parent / rel).resolve()
            if not dest.exists() and not _pending(dest):
                broken.append(f"{md.relative_to(ROOT)}: ({target})")
    assert not broken, "links to missing files:\n" + "\n".join(broken)


def test_named_docs_pages_exist():
    missing = []
    for path in NAMING:
        text = path.read_text(encoding="utf-8", errors="replace")
        for name in sorted(set(DOCS_PAGE.findall(text))):
            page = DOCS / name
            if not page.is_file() and not _pending(page):
                missing.append(f"{path.relative_to(ROOT)}: docs/{name}")
    assert not missing, "docs pages named but not in docs/:\n" + "\n".join(missing)


def test_no_references_outside_the_repository():
    found = []
    for path in _repository_files():
        data = path.read_bytes()
        for what, pattern in FORBIDDEN.items():
            for m in pattern.finditer(data):
                line = data.count(b"\n", 0, m.start()) + 1
                found.append(f"{path.relative_to(ROOT)}:{line}: {what}")
        if path.parent != DOCS:
            for m in BARE_PAGE.finditer(data):
                line = data.count(b"\n", 0, m.start()) + 1
                found.append(f"{path.relative_to(ROOT)}:{line}: {m.group().decode()} without docs/ in front")
    assert not found, "\n".join(found)


def test_model_equation_numbers_are_in_the_docs():
    """The equation numbers the code and the tests cite are defined on the pages."""
    walls = (DOCS / "walls.md").read_text(encoding="utf-8")
    for k in range(49, 58):
        assert f"(2-{k})" in walls, f"docs/walls.md lacks equation (2-{k})"
    fluid = (DOCS / "fluid.md").read_text(encoding="utf-8")
    cited = set()
    for path in NAMING:
        cited |= set(re.findall(r"\(F-(\d+)\)", path.read_text(encoding="utf-8", errors="replace")))
    for n in sorted(cited, key=int):
        assert f"(F-{n})" in fluid, f"(F-{n}) is cited but docs/fluid.md does not define it"


def test_pages_written_elsewhere_are_in_docs():
    missing = sorted(name for name in PENDING if not (DOCS / name).is_file())
    if missing:
        pytest.skip(f"docs/{', docs/'.join(missing)} not merged yet (written on other branches)")
