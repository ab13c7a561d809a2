"""The house rules of the code base: the library never imports the lab, no import circles, no
test hooks read from the environment."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIBRARY = ("mjthread", "evolve")
ENVIRONMENT = {"MUJOCO_GL", "EVOLVE_SHELF", "MJTHREAD_SCENE"}
"""The only environment variables the library reads: the GL backend, extra shelf folders and
another MuJoCo scene file, all for users (docs/)."""


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path, modules: set[str] = frozenset()) -> set[str]:
    """Every module imported anywhere in the file (function-level imports included); `from M
    import N` imports M.N where that is one of `modules`, else M."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found |= {f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in modules else node.module for a in node.names}
    return found


def library_graph() -> dict[str, set[str]]:
    files = {module_name(p): p for package in LIBRARY for p in (ROOT / package).rglob("*.py")}
    return {name: {m for m in imports(path, set(files)) if m in files and m != name} for name, path in files.items()}


def test_the_library_never_imports_the_lab():
    for package in LIBRARY:
        for path in (ROOT / package).rglob("*.py"):
            assert not {m for m in imports(path) if m.split(".")[0] in ("lab", "tests", "bench")}, path


def test_no_import_circles_in_the_library():
    graph = library_graph()
    state = {}

    def visit(name, trail):
        if state.get(name) == "done":
            return
        assert state.get(name) != "open", " -> ".join(trail + [name])
        state[name] = "open"
        for other in sorted(graph[name]):
            visit(other, trail + [name])
        state[name] = "done"

    for name in sorted(graph):
        visit(name, [])


def test_the_library_reads_no_other_environment_variables():
    for package in LIBRARY:
        for path in (ROOT / package).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value.isupper() \
                        and "_" in node.value and (node.value.startswith(("EVOLVE", "MJTHREAD", "MUJOCO"))):
                    assert node.value in ENVIRONMENT, f"{path}: {node.value}"
