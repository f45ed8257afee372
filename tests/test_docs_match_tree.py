"""Every path and module the documentation names exists in the tree (issue 22: docs that match the tree).

Scanned: the docstrings (every string statement) and comments of fcs/, sim_bridge/ and tests/, and the
whole text of README.md, docs/*.md, the dialect XML, pyproject.toml and the Makefile. Checked there:
  * repository-relative paths (`fcs/app/node.py`, `tests/support/`, `docs/timing.md`; a glob must match
    something, `{a,b}` is expanded, `file.py::name` must define `name`);
  * dotted names of the project (`fcs.icd.codec`, `fcs.icd.codec.LinkEncoder`, `Class.method`): the
    longest prefix that is a module must exist, the rest must be defined in it (read statically: nothing
    is imported); `fcs.guidance.law` may instead be a key path of a scenario's [fcs] table;
  * relative links of the Markdown files (`[text](timing.md)`, relative to the page);
  * the modules a package's own __init__ docstring names (bare `name.py`, and the `  name   what` list).
A failure names every missing reference with the file and line where it is named. Fast, no processes.
"""
from __future__ import annotations

import ast
import functools
import re
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# Things that are legitimately not in the tree. Each entry is a regular expression matched against the
# whole reference; keep the list short and say why.
ALLOWED = [
    # Generated at first use, never committed (fcs.icd.dialect_loader).
    r"fcs/icd/_generated/?.*",
    r"fcs\.icd\._hsv_dialect",
    # numba's on-disk cache of the compiled kernels (cache=True), beside the sources.
    r"(fcs|sim_bridge)/.*__pycache__/?.*",
    # Files of a run folder, not of the tree (fcs.ready: the fcs is up).
    r"fcs\.ready",
]

DOC_FILES = ["README.md", "pyproject.toml", "Makefile", "fcs/icd/dialect/hsv.xml"]
SOURCE_ROOTS = ["fcs", "sim_bridge", "tests"]
TOP = r"(?:fcs|sim_bridge|tests|docs)"
# A path: not part of a longer path (an absolute path, a run folder's `run/fcs/...`, an entity path
# `/fcs/status`), segments of word characters, dots, dashes, globs and {a,b} groups.
PATH_RE = re.compile(rf"(?<![\w./~$-]){TOP}/(?:[\w.*{{}},-]+/?)*(?:::\w+)?")
# A dotted name of the project (`fcs.icd.codec`), not `run.fcs.rrd`, not a TOML table header `[fcs.dsc]`.
DOTTED_RE = re.compile(r"(?<![\w./\[-])(?:fcs|sim_bridge)(?:\.[A-Za-z_]\w*)+")
FILE_SUFFIXES = {"rrd", "tlog", "npz", "json", "log", "toml", "csv", "parquet", "png", "py", "md", "xml",
                 "txt", "pid", "key", "lock", "sock", "out", "err", "jsonl", "html", "yaml"}
MD_LINK_RE = re.compile(r"\]\(([^)\s]+)\)")
BARE_MODULE_RE = re.compile(r"(?<![\w./-])(\w+)\.py\b")
BARE_TEST_RE = re.compile(r"(?<![\w./-])test_\w+\.py\b")   # a test file named without its folder
LIST_LINE_RE = re.compile(r"^ {2}([A-Za-z_][\w/.]*)\s{2,}\S")


@functools.lru_cache(maxsize=None)
def _test_file_names() -> frozenset[str]:
    return frozenset(p.name for p in (ROOT / "tests").rglob("test_*.py"))


def _allowed(ref: str) -> bool:
    return any(re.fullmatch(pattern, ref) for pattern in ALLOWED)


def _brace_expand(text: str) -> list[str]:
    m = re.search(r"\{([^{}]*)\}", text)
    if m is None:
        return [text]
    return [out for alt in m.group(1).split(",")
            for out in _brace_expand(text[:m.start()] + alt + text[m.end():])]


@functools.lru_cache(maxsize=None)
def _names_defined(path: Path) -> dict[str, ast.AST | None]:
    """Top-level names of a module -> their node (a ClassDef's node, so Class.member can be checked)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: dict[str, ast.AST | None] = {}
    for node in tree.body:
        _collect(node, names)
    for node in tree.body:   # PEP 562 lazy names: those the module lists in __all__
        if isinstance(node, ast.FunctionDef) and node.name == "__getattr__":
            for name in _all_names(tree):
                names.setdefault(name, None)
    return names


def _collect(node: ast.AST, names: dict[str, ast.AST | None]) -> None:
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        names[node.name] = node
    elif isinstance(node, ast.Assign):
        for target in node.targets:
            for sub in ast.walk(target):
                if isinstance(sub, ast.Name):
                    names[sub.id] = None
    elif isinstance(node, (ast.AnnAssign, ast.AugAssign)) and isinstance(node.target, ast.Name):
        names[node.target.id] = None
    elif isinstance(node, (ast.Import, ast.ImportFrom)):
        for alias in node.names:
            names[(alias.asname or alias.name).split(".")[0]] = None
    elif isinstance(node, (ast.If, ast.Try)):
        for sub in ast.iter_child_nodes(node):
            _collect(sub, names)


def _all_names(tree: ast.Module) -> list[str]:
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "__all__"
                                                for t in node.targets):
            return [e.value for e in ast.walk(node.value) if isinstance(e, ast.Constant)]
    return []


def _class_members(node: ast.ClassDef) -> set[str]:
    members: dict[str, ast.AST | None] = {}
    for sub in node.body:
        _collect(sub, members)
        if isinstance(sub, ast.AnnAssign) and isinstance(sub.target, ast.Name):
            members[sub.target.id] = None
    for sub in ast.walk(node):   # attributes a method assigns (self.x = ...)
        if isinstance(sub, ast.Attribute) and isinstance(sub.ctx, ast.Store) \
                and isinstance(sub.value, ast.Name) and sub.value.id == "self":
            members[sub.attr] = None
    return set(members)


def _module_file(parts: list[str]) -> Path | None:
    base = ROOT.joinpath(*parts)
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    return None


@functools.lru_cache(maxsize=None)
def _law_class(name: str) -> ast.ClassDef | None:
    """The class `name` defined somewhere in fcs/law (the configuration's dataclasses)."""
    for path in sorted((ROOT / "fcs" / "law").rglob("*.py")):
        node = _names_defined(path).get(name)
        if isinstance(node, ast.ClassDef):
            return node
    return None


def _is_scenario_key(parts: list[str]) -> bool:
    """`fcs.guidance.law`, `fcs.datasheet.h_ft`: a key path of a scenario's [fcs] table, which mirrors
    fcs.law.config.FcsConfig field by field (the scenario loader checks every key)."""
    node = _law_class("FcsConfig")
    for part in parts[1:]:
        field = next((f for f in node.body if isinstance(f, ast.AnnAssign)
                      and isinstance(f.target, ast.Name) and f.target.id == part), None) if node else None
        if field is None:
            return False
        annotation = field.annotation
        node = _law_class(annotation.id) if isinstance(annotation, ast.Name) else None
    return True


def dotted_problem(name: str) -> str | None:
    """Why a dotted name of the project does not resolve, or None."""
    parts = name.split(".")
    if parts[-1] in FILE_SUFFIXES:
        return None   # a file name: fcs.rrd, sim_bridge.log
    for i in range(len(parts), 0, -1):
        module = _module_file(parts[:i])
        if module is not None:
            break
    else:
        return "no such module"
    rest = parts[i:]
    if not rest:
        return None
    if parts[0] == "fcs" and i == 1 and _is_scenario_key(parts):
        return None
    names = _names_defined(module)
    if rest[0] not in names:
        return f"{'.'.join(parts[:i])} defines no {rest[0]!r}"
    node = names[rest[0]]
    if len(rest) > 1 and isinstance(node, ast.ClassDef) and rest[1] not in _class_members(node):
        return f"class {rest[0]} has no member {rest[1]!r}"
    return None


def path_problem(ref: str, base: Path = ROOT) -> str | None:
    """Why a path (relative to base) names nothing in the tree, or None."""
    ref, _, member = ref.partition("::")
    for one in _brace_expand(ref):
        if any(c in one for c in "*?["):
            if not any(base.glob(one)):
                return "the glob matches nothing"
            continue
        target = base / one
        if not target.exists():
            return "no such file or folder"
        if member and target.suffix == ".py" and member not in _names_defined(target):
            return f"{one} defines no {member!r}"
    return None


def _doc_lines_of_python(path: Path):
    """(line number, text) of every comment and string statement (docstrings) of a Python file, from its
    tokens alone (a string statement: strings only, from the start of a statement to its end)."""
    statement_start, strings = True, []
    with path.open(encoding="utf-8") as f:
        for tok in tokenize.generate_tokens(f.readline):
            if tok.type == tokenize.COMMENT:
                yield tok.start[0], tok.string
                continue
            if tok.type in (tokenize.NL, tokenize.INDENT, tokenize.DEDENT):
                continue
            if tok.type == tokenize.STRING and (statement_start or strings):
                strings.append(tok)
            else:
                if tok.type in (tokenize.NEWLINE, tokenize.ENDMARKER):
                    for string in strings:
                        for offset, line in enumerate(string.string.splitlines()):
                            yield string.start[0] + offset, line
                strings = []
            statement_start = tok.type == tokenize.NEWLINE or (tok.type == tokenize.OP and tok.string == ";")
    # (INDENT/DEDENT and NL leave statement_start as it was: a docstring follows `def f():` + INDENT.)


def _documents():
    """(file, [(line number, text)]) of everything scanned."""
    for rel in SOURCE_ROOTS:
        for path in sorted((ROOT / rel).rglob("*.py")):
            if "__pycache__" not in path.parts and "_generated" not in path.parts:
                yield path, list(_doc_lines_of_python(path))
    for path in [ROOT / p for p in DOC_FILES] + sorted((ROOT / "docs").glob("*.md")):
        yield path, list(enumerate(path.read_text(encoding="utf-8").splitlines(), start=1))


TREE_NAME_RE = re.compile(r"[\w.-]+(?:/|\.(?:py|toml|md|xml))")
TREE_FILE_RE = re.compile(r"(?<![\w./-])[\w-]+\.(?:py|toml|xml)\b")


def _tree_refs(lines) -> list[tuple[int, str]]:
    """(line, path) of every entry of a Markdown code block drawn as a folder tree (README's `How it is
    built`): `name/` or `name.py ...` indented two spaces a level, then its description; bare `x.py` in a
    description (and its continuation lines) is a file of the entry it describes."""
    refs: list[tuple[int, str]] = []
    in_block, first, tree, stack = False, False, False, []   # stack: (indent, folder) of the open entries
    for lineno, text in lines:
        if text.startswith("```"):
            in_block, first, tree, stack = not in_block, True, False, []
            continue
        if not in_block or not text.strip():
            continue
        if first:   # a tree block starts with a top folder
            first, tree = False, re.match(r"(fcs|sim_bridge|tests)/\s", text) is not None
        if not tree:
            continue
        indent = len(text) - len(text.lstrip())
        names, _, description = text.strip().partition("  ")
        if indent % 2 == 0 and indent <= (stack[-1][0] + 2 if stack else 0):
            while stack and stack[-1][0] >= indent:
                stack.pop()
            parent = stack[-1][1] if stack else ""
            for name in TREE_NAME_RE.findall(names):
                refs.append((lineno, parent + name))
                if name.endswith("/"):
                    stack.append((indent, parent + name))
            if not stack or stack[-1][0] != indent:
                stack.append((indent, parent))   # a file entry: its description's files are its folder's
        else:
            description = text
        folder = stack[-1][1] if stack else ""
        refs += [(lineno, folder + m.group(0)) for m in TREE_FILE_RE.finditer(description)]
    return refs


def _problems_in(path: Path, lines) -> list[str]:
    rel = path.relative_to(ROOT)
    is_markdown = path.suffix == ".md"
    package_docstring = path.name == "__init__.py"
    found = []
    for lineno, text in lines:
        refs = []
        for m in PATH_RE.finditer(text):
            ref = m.group(0).rstrip(".,")
            refs.append((ref, path_problem(ref)))
        for m in DOTTED_RE.finditer(text):
            refs.append((m.group(0), dotted_problem(m.group(0))))
        for m in BARE_TEST_RE.finditer(text):
            if m.group(0) not in _test_file_names():
                refs.append((m.group(0), "no such file under tests/"))
        if is_markdown:
            for m in MD_LINK_RE.finditer(text):
                target = m.group(1).split("#")[0]
                if target and not re.match(r"[a-z]+:", target):
                    refs.append((target, path_problem(target, path.parent)))
        if package_docstring:
            listed = LIST_LINE_RE.match(text)
            names = [m.group(1) + ".py" for m in BARE_MODULE_RE.finditer(text)]
            if listed:
                names.append(listed.group(1))
            for name in names:
                stem = name[:-3] if name.endswith(".py") else name
                if not ((path.parent / name).exists() or (path.parent / f"{stem}.py").exists()
                        or (path.parent / stem / "__init__.py").exists()):
                    refs.append((name, f"not in {path.parent.relative_to(ROOT)}/"))
        found += dict.fromkeys(f"{rel}:{lineno}: {ref}: {why}" for ref, why in refs if why and not _allowed(ref))
    if is_markdown:
        found += [f"{rel}:{lineno}: {ref}: {why} (folder tree)" for lineno, ref in _tree_refs(lines)
                  if (why := path_problem(ref)) and not _allowed(ref)]
    return found


def test_every_path_and_module_named_in_the_documentation_exists():
    problems = [p for path, lines in _documents() for p in _problems_in(path, lines)]
    assert not problems, f"{len(problems)} references to nothing in the tree:\n" + "\n".join(problems)


@pytest.mark.parametrize("text, expected", [
    ("see fcs/icd/codec.py and fcs.icd.codec.LinkEncoder", []),
    ("see fcs/link/codec.py", ["fcs/link/codec.py"]),
    ("moved: fcs.link.codec", ["fcs.link.codec"]),
    ("fcs.icd.codec.NoSuchClass", ["fcs.icd.codec.NoSuchClass"]),
    ("fcs.icd.codec.LinkEncoder.no_such_method", ["fcs.icd.codec.LinkEncoder.no_such_method"]),
    ("tests/fcs/icd/{test_codec,test_nothing}.py", ["tests/fcs/icd/{test_codec,test_nothing}.py"]),
    ("fcs/link/* moved", ["fcs/link/*"]),
    ("the run folder's fcs.rrd, run/fcs/x and /fcs/status are not paths of the tree", []),
    ("scenario keys: fcs.guidance.law, fcs.datasheet.h_ft, [fcs.dsc]", []),
    ("not a scenario key: fcs.guidance.nope", ["fcs.guidance.nope"]),
    ("test_codec.py is a test file, test_nothing_here.py is not", ["test_nothing_here.py"]),
    ("[a page](docs/timing.md#timing), [no page](docs/nowhere.md), [web](https://example.org/x.md)",
     ["docs/nowhere.md"]),
])
def test_the_scan_flags_exactly_the_references_that_name_nothing(text, expected):
    flagged = [p.split(": ")[1] for p in _problems_in(ROOT / "README.md", [(1, text)])]
    assert flagged == expected


def _package_modules(folder: Path) -> set[str]:
    return {p.stem for p in folder.glob("[!_]*.py")} | {p.parent.name for p in folder.glob("[!_]*/__init__.py")}


def test_a_package_docstring_that_lists_its_modules_lists_every_one():
    incomplete = []
    for rel in ("fcs", "sim_bridge"):
        for init in sorted((ROOT / rel).rglob("__init__.py")):
            listed = {m.group(1).split("/")[0] for line in (ast.get_docstring(ast.parse(init.read_text())) or "")
                      .splitlines() if (m := LIST_LINE_RE.match(line))}
            missing = _package_modules(init.parent) - listed
            if listed and missing:
                incomplete.append(f"{init.relative_to(ROOT)}: not listed: {', '.join(sorted(missing))}")
    assert not incomplete, "\n".join(incomplete)


def test_the_dialect_states_the_range_of_the_message_ids_it_defines():
    xml = (ROOT / "fcs" / "icd" / "dialect" / "hsv.xml").read_text(encoding="utf-8")
    ids = sorted(int(i) for i in re.findall(r'<message id="(\d+)"', xml))
    assert ids == list(range(ids[0], ids[-1] + 1)), ids
    stated = re.search(r"Message ids (\d+)-(\d+)", xml)
    assert stated is not None and (int(stated.group(1)), int(stated.group(2))) == (ids[0], ids[-1])
