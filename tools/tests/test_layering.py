"""The tools packages import in one direction and their modules have no import cycles."""

import ast
import pathlib

#: The folder holding the tools packages.
TOOLS = pathlib.Path(__file__).resolve().parents[1]
#: Packages from the bottom up: a package may import only those before it.
LAYERS = ("liftfeat", "data", "render", "eval", "train")
#: Packages outside the stack, with the packages each may import.
ON_TOP = {"bench": {"liftfeat"}}


def _module_name(path: pathlib.Path) -> str:
    parts = list(path.relative_to(TOOLS.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, pathlib.Path]:
    """Module name -> file, for every package of the stack and on top of it."""
    out = {}
    for pkg in (*LAYERS, *ON_TOP):
        for path in (TOOLS / pkg).glob("*.py"):
            out[_module_name(path)] = path
    return out


def _imports(name: str, path: pathlib.Path, modules: dict) -> set[str]:
    """The tools modules that module `name` imports, anywhere in its body."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.add(sub if sub in modules else target)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return {t for t in found if t.startswith("tools.")}


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _package(module: str) -> str:
    return module.split(".")[1] if module.count(".") else ""


def test_packages_import_only_downwards():
    upward = []
    for src, targets in _graph().items():
        a = _package(src)
        allowed = ON_TOP.get(a) or set(LAYERS[:LAYERS.index(a)])
        upward += [f"{src} -> {t}" for t in targets if _package(t) not in allowed | {a, ""}]
    assert not upward, "imports against the layering " + " < ".join(LAYERS) + ":\n" + "\n".join(sorted(upward))


def test_evaluation_never_imports_training():
    graph = _graph()
    assert not [(s, t) for s, ts in graph.items() if _package(s) == "eval" for t in ts if _package(t) == "train"]


def test_modules_have_no_import_cycles():
    graph = _graph()
    state, cycles = {}, []

    def visit(node, stack):
        state[node] = "open"
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_the_graph_resolves_relative_and_package_imports():
    # Without this the tests above could pass on an empty graph.
    graph = _graph()
    assert "tools.eval.dense" in graph["tools.train.train"]
    assert "tools.eval.align" in graph["tools.eval.runner"]
    assert "tools.render.homography" in graph["tools.render.homography_pairs"]
