"""The documents hold what they say: README.md is short and has the two commands; every measured table in
README.md, models/README.md and docs/*.md is the rendering of ``measured.toml`` (and the check fails when one is
edited); every relative link, anchor, file path and ``unicycle_xval.<module>`` name in README.md and docs/*.md
points at something that exists; docs/architecture.md names every module of every layer."""

from __future__ import annotations

import ast
import re
import shutil
from pathlib import Path

import pytest

from unicycle_xval.report import measured

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "unicycle_xval"
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
#: The documents whose links and names are checked (models/README.md and docs/paper/ have their own owners).
CHECKED = [README, *DOCS]

#: The two commands a newcomer runs, byte for byte (``.ci/run`` runs the second).
COMMANDS = ("python -m pip install -e . && python scripts/compare.py",
            'python -m pip install -e ".[test]" && python -m pytest')

_BLOCK = re.compile(r"<!-- measured: ([\w-]+) -->\n(.*?)<!-- /measured -->", re.S)
_FENCE = re.compile(r"^( {0,3})(```|~~~).*?^\1\2[^\n]*$", re.S | re.M)


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def drift(text: str, data: dict) -> list[str]:
    """The names of the measured blocks in ``text`` that are not the rendering of ``data``."""
    rendered = measured.render(text, data)
    ours, theirs = _BLOCK.findall(text), _BLOCK.findall(rendered)
    assert [n for n, _ in ours] == [n for n, _ in theirs]
    return [name for (name, body), (_, want) in zip(ours, theirs) if body != want]


# --- the measured tables -----------------------------------------------------------------------------------------
def test_every_measured_table_is_the_rendering_of_measured_toml():
    data = measured.load()
    files = measured.documents(ROOT)
    assert {_rel(f) for f in files} >= {"README.md", "models/README.md", "docs/findings.md"}
    names = set()
    for f in files:
        text = f.read_text(encoding="utf-8")
        names.update(measured.blocks(text))
        assert drift(text, data) == [], (f"{_rel(f)}: these tables are not the rendering of measured.toml; run "
                                         "`unicycle-xval measure --tables`")
    assert names >= {"headline", "versions", "agreement", "mujoco", "pybullet", "pymunk", "drake"}
    assert measured.stale(files, data) == []


@pytest.mark.parametrize("doc", [README, ROOT / "models" / "README.md", *DOCS], ids=_rel)
def test_every_measured_marker_opens_a_block_the_renderer_sees(doc):
    """A marker the renderer's pattern misses (a typo, no line break after it) would leave its table unchecked."""
    text = doc.read_text(encoding="utf-8")
    assert len(re.findall(r"<!--\s*measured:\s*[\w-]+\s*-->", text)) == len(measured.blocks(text))
    assert text.count("<!-- /measured -->") == len(measured.blocks(text))


def _edit_one_number(table: str) -> str:
    """``table`` with the first digit of its first data cell changed."""
    lines = table.split("\n")
    cells = lines[2].split(" | ")
    i = next(k for k, ch in enumerate(cells[1]) if ch.isdigit())
    cells[1] = cells[1][:i] + str((int(cells[1][i]) + 1) % 10) + cells[1][i + 1:]
    lines[2] = " | ".join(cells)
    return "\n".join(lines)


def _copy_documents(root: Path) -> list[Path]:
    for f in measured.documents(ROOT):
        (root / _rel(f)).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(f, root / _rel(f))
    return measured.documents(root)


def test_the_check_fails_when_a_table_is_edited_and_measure_tables_repairs_it(tmp_path):
    from unicycle_xval.cli import measure

    data = measured.load()
    files = _copy_documents(tmp_path)
    assert [_rel(f) for f in measured.documents(ROOT)] == [f.relative_to(tmp_path).as_posix() for f in files]
    originals = {f: f.read_text(encoding="utf-8") for f in files}
    assert measured.stale(files, data) == []
    # one number changed in the agreement table (docs/findings.md) and in the headline table (README.md)
    for rel, name in (("docs/findings.md", "agreement"), ("README.md", "headline")):
        f = tmp_path / rel
        text = f.read_text(encoding="utf-8")
        block = next(m for m in _BLOCK.finditer(text) if m.group(1) == name)
        f.write_text(text[:block.start(2)] + _edit_one_number(block.group(2)) + text[block.end(2):],
                     encoding="utf-8")
        assert drift(f.read_text(encoding="utf-8"), data) == [name]
    assert measured.stale(files, data) == [tmp_path / "README.md", tmp_path / "docs" / "findings.md"]
    # `unicycle-xval measure --tables` rewrites the tables of every document, docs/*.md included
    assert measure.main(["--tables", "--root", str(tmp_path)]) == 0
    assert {f: f.read_text(encoding="utf-8") for f in files} == originals
    assert measured.stale(files, data) == []


def test_a_marker_of_an_unknown_table_is_refused():
    with pytest.raises(KeyError, match="unknown measured table"):
        measured.render("<!-- measured: no-such-table -->\n<!-- /measured -->\n", measured.load())


# --- the README --------------------------------------------------------------------------------------------------
def test_the_readme_is_at_most_200_lines():
    assert len(README.read_text(encoding="utf-8").splitlines()) <= 200


def test_the_readme_has_the_two_commands_byte_for_byte():
    text = README.read_text(encoding="utf-8")
    for command in COMMANDS:
        assert f"```bash\n{command}\n```" in text, command
    assert COMMANDS[1] in (ROOT / ".ci" / "run").read_text(encoding="utf-8")


def test_the_readme_links_every_docs_page():
    targets = {t.split("#")[0] for t in _links(README.read_text(encoding="utf-8"))}
    assert {f"docs/{d.name}" for d in DOCS} <= targets


# --- links, paths and names --------------------------------------------------------------------------------------
def _prose(text: str) -> str:
    """``text`` without its fenced code blocks."""
    return _FENCE.sub("", text)


def _links(text: str) -> list[str]:
    prose = re.sub(r"`[^`\n]*`", "", _prose(text))
    return re.findall(r"!?\[[^\]]*\]\(([^)\s]+)\)", prose)


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower().replace("`", ""))
    return text.replace(" ", "-")


def _anchors(doc: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for line in _prose(doc.read_text(encoding="utf-8")).splitlines():
        m = re.match(r"#{1,6} +(.*?) *#* *$", line)
        if m:
            slug = _slug(m.group(1))
            n = seen.get(slug, 0)
            seen[slug] = n + 1
            out.add(slug if n == 0 else f"{slug}-{n}")
    return out


@pytest.mark.parametrize("doc", CHECKED, ids=_rel)
def test_every_relative_link_points_at_a_file_that_exists(doc):
    bad = []
    for target in _links(doc.read_text(encoding="utf-8")):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        file = (doc.parent / path).resolve() if path else doc
        if not file.exists():
            bad.append(f"{target}: no such file")
        elif anchor and file.suffix == ".md" and anchor not in _anchors(file):
            bad.append(f"{target}: no heading #{anchor} in {file.relative_to(ROOT).as_posix()}")
    assert not bad, f"{_rel(doc)}: " + "; ".join(bad)


#: Paths the documents name that are not meant to exist (what a user would create).
HYPOTHETICAL = {"src/unicycle_xval/engines/euler.py"}
#: ``unicycle_xval.<x>`` names that are not modules: the plugin entry-point group, the installed models folder.
NOT_MODULES = {"unicycle_xval.simulators", "unicycle_xval.models",
               "unicycle_xval.engines.euler"}  # and the module a user adds in the README's "Adding a simulator"


def _spans(text: str) -> list[str]:
    return re.findall(r"`([^`\n]+)`", _prose(text))


@pytest.mark.parametrize("doc", CHECKED, ids=_rel)
def test_every_file_path_named_exists(doc):
    bad = []
    for span in _spans(doc.read_text(encoding="utf-8")):
        if not re.fullmatch(r"(src|tests|scripts|models|examples|docs)/[\w./*-]*", span) or span in HYPOTHETICAL:
            continue
        if not (list(ROOT.glob(span.rstrip("/"))) if "*" in span else (ROOT / span).exists()):
            bad.append(span)
    assert not bad, f"{_rel(doc)} names paths that do not exist: {bad}"


def _resolves(name: str) -> bool:
    """Whether ``unicycle_xval.a.b.c`` is a module of the tree, or a name defined in one."""
    parts = name.split(".")[1:]
    here = PACKAGE
    while parts and ((here / parts[0]).is_dir() or (here / f"{parts[0]}.py").is_file()):
        if (here / parts[0]).is_dir():
            here = here / parts.pop(0)
        else:
            here = here / f"{parts.pop(0)}.py"
            break
    if not parts:
        return True
    tree = ast.parse((here / "__init__.py" if here.is_dir() else here).read_text(encoding="utf-8"))
    defined = set()
    for node in ast.walk(tree):  # the module's names, and its classes' (``Plant.model_card``)
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            defined.add(node.name)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            defined.update((a.asname or a.name).split(".")[0] for a in node.names)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            defined.update(x.id for x in targets if isinstance(x, ast.Name))
    return len(parts) <= 2 and all(p in defined for p in parts)


@pytest.mark.parametrize("doc", CHECKED, ids=_rel)
def test_every_unicycle_xval_module_named_exists(doc):
    text = doc.read_text(encoding="utf-8")
    names = set(re.findall(r"\bunicycle_xval(?:\.\w+)+", text)) - NOT_MODULES
    assert names or doc.name not in {"README.md", "architecture.md"}
    bad = sorted(n for n in names if not _resolves(n))
    assert not bad, f"{_rel(doc)} names modules that do not exist: {bad}"


LAYERS = ("core", "engines", "judge", "analysis", "report", "studies", "integrations", "cli")


def test_the_architecture_page_names_every_module_of_every_layer():
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    diagram = _FENCE.search(text).group(0)
    assert [w for w in re.findall(r"^ *(\w+) ", diagram, re.M) if w in LAYERS] == list(reversed(LAYERS))
    modules = text[:text.index("\nOutside the package")]
    sections = re.split(r"^`(\w+)/` \(layer (\d)\)$", modules, flags=re.M)
    found = {sections[i]: (int(sections[i + 1]), sections[i + 2]) for i in range(1, len(sections), 3)}
    assert list(found) == list(LAYERS) and [n for n, _ in found.values()] == list(range(len(LAYERS)))
    missing, extra = [], []
    for layer, (_, body) in found.items():
        present = {p.name for p in (PACKAGE / layer).iterdir()
                   if (p.suffix in (".py", ".toml") and p.name != "__init__.py")
                   or (p.is_dir() and (p / "__init__.py").is_file())}
        named = {s.rstrip("/") for s in _spans(body) if re.fullmatch(r"[\w]+(\.py|\.toml|/)", s)}
        missing += [f"{layer}/{m}" for m in sorted(present - named)]
        anywhere = {p.name for p in (PACKAGE / layer).rglob("*")}  # a sub-package's modules, in its bullet
        extra += [f"{layer}/{m}" for m in sorted(named - present - anywhere)]
    assert not missing, f"docs/architecture.md does not describe: {missing}"
    assert not extra, f"docs/architecture.md describes modules that do not exist: {extra}"
    for path in re.findall(r"`((?:%s)/[\w/]+\.(?:py|toml))`" % "|".join(LAYERS), text):
        assert (PACKAGE / path).is_file(), path
