"""No module of the project takes another module's private name (`from x import _name`): a name
another module needs is public, so the module that holds it can see who relies on it. Tests may
reach a module's private helpers (they test that module); the project's packages may not."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("harness", "algorithms", "reports")

KNOWN: set[tuple[str, str, str]] = set()
"""(importer, module, name) still allowed; each must still occur, so the list only shrinks."""


def private_imports(source: str) -> list[tuple[str, str]]:
    """(module, name) of every `from module import _name` in the source, lazy imports included
    (a relative import's module as written)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.module:
            found += [
                (node.module, a.name)
                for a in node.names
                if a.name.startswith("_") and not a.name.startswith("__")
            ]
    return found


def test_the_finder_sees_private_names_and_only_them():
    src = "from a.b import _x, y, __version__\ndef f():\n    from c import _z as z\n"
    assert private_imports(src) == [("a.b", "_x"), ("c", "_z")]


def test_no_module_imports_another_modules_private_name():
    seen, wrong = set(), []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            importer = ".".join(path.relative_to(ROOT).with_suffix("").parts)
            for module, name in private_imports(path.read_text()):
                if (importer, module, name) in KNOWN:
                    seen.add((importer, module, name))
                else:
                    wrong.append(f"{importer}: from {module} import {name}")
    assert not wrong, "make these names public:\n" + "\n".join(wrong)
    assert seen == KNOWN, f"no longer imported, drop from KNOWN: {sorted(KNOWN - seen)}"
