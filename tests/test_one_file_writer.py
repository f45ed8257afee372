"""One way to write a file (issue 22): no module of fcs/ or sim_bridge/ renames a file on its own; they
write through fcs.runtime.process.files (write_atomic, atomic_file, atomic_path, ...), which holds the
checks (no symlink followed, a regular file of this user, stated mode, temp file removed on failure).

An AST scan, so a call in a comment or a string does not count and every spelling does: os.replace,
os.rename, os.renames, shutil.move, and a one-argument `.replace(x)` / `.rename(x)` (pathlib's; str's
replace takes two arguments, pandas' rename keywords). Fast, no processes.
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
WRITER = "fcs/runtime/process/files.py"

# (file, enclosing function): renames that are not a file write. Keep it short; say why.
ALLOWED = {
    # A damaged campaign part is moved aside whole (quarantine), so the run is re-run: nothing is written.
    ("sim_bridge/tools/campaign/store.py", "compact"),
}


def _renames(tree: ast.AST):
    """(line, enclosing function, call text) of every rename-like call in `tree`."""
    def walk(node, func):
        for child in ast.iter_child_nodes(node):
            name = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else func
            if isinstance(child, ast.Call) and isinstance(child.func, ast.Attribute):
                attr, owner = child.func.attr, child.func.value
                module = owner.id if isinstance(owner, ast.Name) else None
                if (module == "os" and attr in {"replace", "rename", "renames"}) or (module == "shutil" and attr == "move"):
                    yield child.lineno, name, ast.unparse(child.func)
                elif attr in {"replace", "rename"} and len(child.args) == 1 and not child.keywords:
                    yield child.lineno, name, ast.unparse(child.func)
            yield from walk(child, name)
    yield from walk(tree, None)


def _scan() -> list[tuple[str, int, str | None, str]]:
    found = []
    for top in ("fcs", "sim_bridge"):
        for path in sorted((ROOT / top).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if rel == WRITER or "/_generated/" in rel:
                continue
            for line, func, text in _renames(ast.parse(path.read_text(encoding="utf-8"))):
                found.append((rel, line, func, text))
    return found


def test_no_module_but_the_writer_renames_a_file_on_its_own():
    offenders = [f"{rel}:{line} {text}(...) in {func}()" for rel, line, func, text in _scan()
                 if (rel, func) not in ALLOWED]
    assert not offenders, ("write through fcs.runtime.process.files (write_atomic, atomic_file, atomic_path) "
                           "instead of a rename of your own:\n  " + "\n  ".join(offenders))


def test_every_allowed_rename_still_exists():
    """An allow-list entry whose rename is gone is removed too (the list stays short and true)."""
    present = {(rel, func) for rel, _, func, _ in _scan()}
    assert ALLOWED <= present, sorted(ALLOWED - present)


def test_the_scan_sees_every_spelling():
    src = ("import os, shutil\n"
           "def f(p, tmp):\n"
           "    os.replace(tmp, p); os.rename(tmp, p); shutil.move(tmp, p); tmp.replace(p); tmp.rename(p)\n"
           "    'a'.replace('a', 'b'); df.rename(columns={})\n"
           "    # os.replace(tmp, p) in a comment\n")
    assert [text for _, _, text in _renames(ast.parse(src))] == [
        "os.replace", "os.rename", "shutil.move", "tmp.replace", "tmp.rename"]
