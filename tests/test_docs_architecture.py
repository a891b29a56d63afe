"""docs/ARCHITECTURE.md stays true of the tree: every package of hil/, paramspec/, plant/
and protocol/ has its paragraph, every file, folder and file:function the page names exists (the two
walks are made of them), and its layering list is tests/architecture/layering.py's ranks.

Read from the files alone (ast for Python, a definition's pattern for C): nothing is
imported, so the check costs milliseconds and needs none of the extras.
"""

from __future__ import annotations

import ast
import re
from functools import cache
from pathlib import Path

import pytest

from tests.architecture.layering import RANKS

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "ARCHITECTURE.md"
PACKAGE_TOPS = ("hil", "paramspec", "plant", "protocol")
#: a path written from the checkout's root starts with one of these
ROOTED = ("paramspec/", "plant/", "protocol/", "hil/", "tools/", "tests/", "configs/", "docs/",
          "examples/")
#: the suffixes of the tree's own files that the page names (not run outputs: .json, .csv)
SUFFIXES = (".py", ".c", ".h", ".md", ".yaml", ".dbc")
PATH_RE = re.compile(r"^[\w.-]+(?:/[\w.-]+)*/?$")
REF_RE = re.compile(r"^([\w./-]+\.(?:py|c|h)):([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*)$")
LEAD_RE = re.compile(r"^\*\*`([^`]+)`\*\*")
_TOPS = "|".join(map(re.escape, ROOTED))
ROOTED_RE = re.compile(rf"(?<![\w/.-])((?:{_TOPS})[\w./-]*)")
WALKS = ("Walk 1: one torque command", "Walk 2: one campaign case")
MIN_REFS_PER_WALK = 20


# --------------------------------------------------------------------------- reading
def doc_text(text: str | None = None) -> str:
    """The page without its HTML comments (the markers around replaceable paragraphs)."""
    raw = DOC.read_text(encoding="utf-8") if text is None else text
    return re.sub(r"<!--.*?-->", "", raw, flags=re.S)


def sections(text: str) -> dict[str, str]:
    """``## `` heading -> its body (up to the next ``## ``)."""
    out: dict[str, str] = {}
    for part in re.split(r"^## ", text, flags=re.M)[1:]:
        head, _, body = part.partition("\n")
        out[head.strip()] = body
    return out


def section(text: str, prefix: str) -> str:
    found = [body for head, body in sections(text).items() if head.startswith(prefix)]
    assert len(found) == 1, f"docs/ARCHITECTURE.md has one section '## {prefix}...'"
    return found[0]


def paragraphs(text: str) -> list[str]:
    return [p.strip() for p in re.split(r"\n\s*\n", text) if p.strip()]


def package_paragraphs(text: str) -> dict[str, str]:
    """Lead path (``**`hil/loop/`**``) -> its paragraph, in '## The packages'."""
    out: dict[str, str] = {}
    for p in paragraphs(section(text, "The packages")):
        m = LEAD_RE.match(p)
        if m:
            assert m.group(1) not in out, f"two paragraphs lead with {m.group(1)}"
            out[m.group(1)] = p
    return out


def code_spans(text: str) -> list[str]:
    return re.findall(r"`([^`\n]+)`", text)


def packages_in_tree(root: Path = ROOT) -> list[str]:
    """Every package directory (one with an __init__.py) under hil/, plant/, protocol/."""
    return sorted(f"{init.parent.relative_to(root).as_posix()}/"
                  for top in PACKAGE_TOPS for init in (root / top).rglob("__init__.py")
                  if "__pycache__" not in init.parts)


def is_path(token: str) -> bool:
    return bool(PATH_RE.match(token)) and (token.endswith("/") or token.endswith(SUFFIXES))


def bad_paths(text: str, root: Path = ROOT) -> list[str]:
    """Paths the page names that do not exist. A path from the root (``hil/...``,
    ``docs/x.md``) counts anywhere, in backticks or not; inside a package's paragraph a
    bare ``name.py`` or ``c/`` in backticks is that package's; elsewhere a bare one is a
    mistake (it names no place)."""
    bad: list[str] = []
    outside = text
    for lead, par in package_paragraphs(text).items():
        outside = outside.replace(par, "")
        base = lead if lead.endswith("/") else ""
        for tok in code_spans(par):
            if not is_path(tok) or tok.startswith(ROOTED):
                continue
            if not base:
                bad.append(f"{tok} (in the paragraph of {lead}, not a folder)")
            elif not (root / base / tok).exists():
                bad.append(f"{tok} (in the paragraph of {lead}: {base}{tok})")
    for tok in code_spans(outside):
        if is_path(tok) and not tok.startswith(ROOTED):
            bad.append(f"{tok} (outside a package's paragraph: write it from the root)")
    for m in ROOTED_RE.finditer(text):
        tok = m.group(1).rstrip(".")
        if is_path(tok) and not (root / tok).exists():
            bad.append(tok)
    return sorted(set(bad))


# --------------------------------------------------------------------------- resolving
@cache
def _python_tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"))


def _names(node: ast.stmt) -> list[str]:
    if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
        return [node.name]
    if isinstance(node, ast.Assign):
        return [t.id for t in node.targets if isinstance(t, ast.Name)]
    if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
        return [node.target.id]
    return []


def python_defines(path: Path, qualname: str) -> bool:
    """Whether ``path`` defines ``qualname`` (``f``, ``Class``, ``Class.method``, ``NAME``)
    itself: an inherited method counts only where it is written."""
    body: list[ast.stmt] = _python_tree(path).body
    for part in qualname.split("."):
        node = next((n for n in body if part in _names(n)), None)
        if node is None:
            return False
        body = getattr(node, "body", [])
    return True


def c_defines(path: Path, name: str) -> bool:
    """Whether the C file ``path`` defines function ``name`` (a body, not a prototype)."""
    text = path.read_text(encoding="utf-8")
    return re.search(rf"\b{re.escape(name)}\s*\([^;{{}}]*\)\s*\{{", text) is not None


def resolves(ref: str, root: Path = ROOT) -> bool:
    m = REF_RE.match(ref)
    if m is None:
        return False
    path = root / m.group(1)
    if not path.is_file():
        return False
    if path.suffix == ".py":
        return python_defines(path, m.group(2))
    return "." not in m.group(2) and c_defines(path, m.group(2))


def refs(text: str) -> list[str]:
    return [t for t in code_spans(text) if REF_RE.match(t)]


# --------------------------------------------------------------------------- the tests
def test_every_package_of_the_tree_has_its_paragraph():
    leads = package_paragraphs(doc_text())
    missing = [p for p in packages_in_tree() if p not in leads]
    assert not missing, ("docs/ARCHITECTURE.md, '## The packages': no paragraph led by "
                         f"**`PATH`** for {', '.join(missing)}")


def test_every_file_and_folder_the_page_names_exists():
    assert bad_paths(doc_text()) == []


def test_every_file_function_the_page_names_exists():
    text = doc_text()
    named = refs(text)
    assert named, "the page names no file:function"
    gone = sorted({r for r in named if not resolves(r)})
    assert not gone, f"named in docs/ARCHITECTURE.md but not defined there: {gone}"


@pytest.mark.parametrize("walk", WALKS)
def test_each_walk_goes_through_named_functions(walk: str):
    """A walk is made of file:function steps: one that lost them would pass the check
    above by naming nothing."""
    body = section(doc_text(), walk)
    assert len(set(refs(body))) >= MIN_REFS_PER_WALK, (
        f"'{walk}' names {len(set(refs(body)))} file:function steps")


def test_the_layering_list_is_layering_py_ranks():
    body = section(doc_text(), "The layering rule")
    block = re.search(r"^```\n(.*?)^```", body, re.S | re.M)
    assert block is not None, "the layering rule's list is a code block"
    written = [sorted(x.strip() for x in line.split(",")) for line in
               block.group(1).splitlines() if line.strip()]
    ranks = sorted(set(RANKS.values()), reverse=True)
    expected = [sorted(p for p, r in RANKS.items() if r == rank) for rank in ranks]
    assert written == expected


# --------------------------------------------------------------------------- the checker
def test_the_checker_refuses_what_is_not_there(tmp_path: Path):
    """Each check on a small tree: it finds what exists and refuses what does not."""
    pkg = tmp_path / "hil" / "room"
    (pkg / "c").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "mod.py").write_text(
        "X: int = 1\nY = 2\n\nclass A:\n    def m(self):\n        pass\n\n"
        "class B(A):\n    pass\n\ndef f():\n    pass\n")
    (pkg / "c" / "k.c").write_text("int g(int a);\n\nint g(int a)\n{\n    return a;\n}\n"
                                   "void h(void);\n")
    (tmp_path / "plant").mkdir()
    (tmp_path / "protocol").mkdir()
    (tmp_path / "tools").mkdir()
    ok = ["hil/room/mod.py:f", "hil/room/mod.py:A.m", "hil/room/mod.py:X",
          "hil/room/mod.py:Y", "hil/room/c/k.c:g"]
    bad = ["hil/room/mod.py:B.m",  # inherited: named where it is written
           "hil/room/mod.py:A.n", "hil/room/mod.py:nope", "hil/room/gone.py:f",
           "hil/room/c/k.c:h",  # a prototype, no body
           "hil/room/c/k.c:A.g", "hil/room/mod.py"]
    assert [r for r in ok if not resolves(r, tmp_path)] == []
    assert [r for r in bad if resolves(r, tmp_path)] == []
    assert packages_in_tree(tmp_path) == ["hil/room/"]

    page = ("# T\n\n## The packages\n\n**`hil/room/`** — `mod.py`, `c/`, `gone.py`, "
            "`hil/room/c/k.c`.\n\n**`tools/`** — `x.py`.\n\n## Walk\n\n`hil/room/c/`, "
            "`hil/nowhere/`, `mod.py`, `Plant.step`, `summary.json`, docs/gone.md.\n")
    assert bad_paths(doc_text(page), tmp_path) == [
        "docs/gone.md", "gone.py (in the paragraph of hil/room/: hil/room/gone.py)",
        "hil/nowhere/", "mod.py (outside a package's paragraph: write it from the root)",
        "x.py (in the paragraph of tools/: tools/x.py)"]
    assert list(package_paragraphs(doc_text(page))) == ["hil/room/", "tools/"]
    assert "BEGIN" not in doc_text("a <!-- BEGIN x\n y --> b")
