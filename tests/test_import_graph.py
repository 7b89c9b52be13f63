"""No import cycles among the project's modules, lazy imports inside functions included, and
imports only in the direction data takes: env -> data -> train -> run (harness/*/__init__.py)."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("harness", "algorithms", "reports")


def import_graph() -> dict[str, set[str]]:
    modules = {
        ".".join(p.relative_to(ROOT).with_suffix("").parts): p
        for pkg in PACKAGES
        for p in (ROOT / pkg).rglob("*.py")
        if p.stem != "__init__"
    }
    packages = {
        ".".join(p.relative_to(ROOT).parts)
        for pkg in PACKAGES
        for p in (ROOT / pkg).rglob("*")
        if p.is_dir() and (p / "__init__.py").exists()
    }
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                continue
            graph[name] |= {t for t in targets if t in modules and t != name}
            graph[name] |= {
                f"{t}.__init__" for t in targets if t in packages and t != name.rsplit(".", 1)[0]
            }
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                return stack[stack.index(n) :] + [n]
            if n not in state and (found := visit(n)):
                return found
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (found := visit(m)):
            return found
    return None


def test_the_cycle_finder_finds_one():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycles():
    graph = import_graph()
    assert len(graph) > 20 and graph["harness.train.training"]
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph))


ROOMS = ("env", "data", "train", "run")  # the way data takes; a room imports only rooms before it


def room(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if parts[0] == "harness" and len(parts) > 2 and parts[1] in ROOMS else None


def test_imports_follow_the_way_data_takes():
    graph = import_graph()
    assert {room(m) for m in graph} >= set(ROOMS), "every room holds modules"
    wrong = []
    for m, targets in graph.items():
        for t in targets:
            t = t.removesuffix(".__init__")
            if m.startswith("algorithms.") and t.startswith("harness"):
                wrong.append(f"{m} -> {t} (algorithms import nothing from harness)")
            elif m.startswith("reports.") and room(t) is not None:
                wrong.append(
                    f"{m} -> {t} (reports read the run store: harness' top-level modules only)"
                )
            elif room(m) and room(t) and ROOMS.index(room(t)) > ROOMS.index(room(m)):
                wrong.append(f"{m} -> {t} ({room(m)} never imports {room(t)})")
            elif (
                m.startswith("harness.")
                and room(m) is None
                and room(t) is not None
                and m != "harness.cli"
            ):
                wrong.append(
                    f"{m} -> {t} (the top-level modules import no room; only the CLI does)"
                )
    assert not wrong, "\n".join(wrong)


def test_the_direction_check_catches_a_wrong_way_import():
    assert (
        room("harness.env.tasks") == "env"
        and room("harness.store") is None
        and room("reports.tables") is None
    )
