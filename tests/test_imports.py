"""The import graph of tractor_fem, read from the source: no cycles, and no module importing
another module's private name (shared pieces live in leaf modules that say what they are)."""

from __future__ import annotations

import ast
import importlib.util
import subprocess
import sys
from pathlib import Path

# The package being tested (the source tree's through an editable install, the wheel's in CI:
# the wheel carries the same .py files).
_SPEC = importlib.util.find_spec("tractor_fem")
assert _SPEC is not None and _SPEC.origin is not None
PACKAGE = Path(_SPEC.origin).resolve().parent

#: No known cycles or private imports: the test fails on any.
KNOWN_CYCLES: set[tuple[str, ...]] = set()
KNOWN_PRIVATE: set[tuple[str, str, str]] = set()


def _modules() -> dict[str, Path]:
    """Dotted names relative to the package (``sweep.core``; ``sweep`` for sweep/__init__.py;
    ``""`` for the package itself)."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py*")):
        if path.suffix not in (".py", ".pyi") or (path.suffix == ".pyi" and path.with_suffix(".py").exists()):
            continue
        parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _type_checking_only(tree: ast.Module) -> set[int]:
    """ids of import nodes inside ``if TYPE_CHECKING:`` (not executed, so no runtime edge)."""
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            for sub in node.body:
                skip.update(id(n) for n in ast.walk(sub))
    return skip


def _graph() -> tuple[dict[str, set[str]], list[tuple[str, str, str]]]:
    modules = _modules()
    edges: dict[str, set[str]] = {m: set() for m in modules}
    private: list[tuple[str, str, str]] = []
    for name, path in modules.items():
        if path.suffix == ".pyi":  # the compiled extension: its stub imports nothing of ours
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        skip = _type_checking_only(tree)
        is_pkg = path.name == "__init__.py"
        here = name.split(".") if name else []
        pkg = here if is_pkg else here[:-1]
        for node in ast.walk(tree):
            if id(node) in skip or not isinstance(node, ast.ImportFrom):
                continue
            if node.level == 0:
                if node.module and (node.module == "tractor_fem" or node.module.startswith("tractor_fem.")):
                    base = node.module.split(".")[1:]
                else:
                    continue
            else:
                base = pkg[: len(pkg) - (node.level - 1)] + (node.module.split(".") if node.module else [])
            target = ".".join(base)
            # Importing ``sweep.capture`` runs ``sweep/__init__.py`` first (and all it imports):
            # an edge to each package on the way that the importer is not itself inside.
            for i in range(1, len(base)):
                parent = ".".join(base[:i])
                if parent in modules and here[:i] != base[:i]:
                    edges[name].add(parent)
            for alias in node.names:
                sub = ".".join([*base, alias.name])
                if sub in modules:
                    edges[name].add(sub)  # a submodule imported by name
                    continue
                if target in modules:
                    edges[name].add(target)
                if alias.name.startswith("_") and not alias.name.startswith("__"):
                    private.append((name, target, alias.name))
    return edges, private


def _cycles(edges: dict[str, set[str]]) -> set[tuple[str, ...]]:
    """The strongly connected components with more than one module (or a self-import), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: set[tuple[str, ...]] = set()

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in edges.get(v, ()):
                out.add(tuple(sorted(comp)))

    for v in edges:
        if v not in index:
            visit(v)
    return out


def test_the_graph_sees_the_package():
    edges, _ = _graph()
    # a few edges known to exist: the reader really resolves relative imports
    assert "model" in edges["modal"] and "galerkin" in edges["response"]
    assert "sweep.core" in edges["sweep"] and "_atomic" in edges["cli"]
    assert "model" in edges[""]
    # a submodule's package runs first: ride reaches the whole sweep package through
    # sweep.results, while sweep.core, inside the package, does not import it again
    assert {"sweep", "sweep.results"} <= edges["ride"] and "sweep" not in edges["sweep.core"]


def test_no_import_cycles():
    edges, _ = _graph()
    found = _cycles({k: {v for v in vs if v != ""} for k, vs in edges.items()})
    assert found == KNOWN_CYCLES, (
        f"import cycles: {sorted(found - KNOWN_CYCLES)}; gone from KNOWN_CYCLES: {sorted(KNOWN_CYCLES - found)}"
    )


def test_no_private_names_across_modules():
    _, private = _graph()
    found = set(private)
    assert found == KNOWN_PRIVATE, f"private imports: {sorted(found - KNOWN_PRIVATE)}; gone: {sorted(KNOWN_PRIVATE - found)}"


def test_cycle_finder_finds_a_cycle():
    # the detector itself, on a small graph with one 3-cycle and one self-loop
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"d"}, "e": set()}) == {("a", "b", "c"), ("d",)}


def test_config_and_sweep_do_not_reach_the_cli():
    edges, _ = _graph()
    seen = _reach(edges, "config") | _reach(edges, "sweep")
    assert "cli" not in seen and "plots" not in seen
    assert not any(m == "sweep" or m.startswith("sweep.") for m in _reach(edges, "config"))


def test_import_leaves_the_heavy_optional_modules_unloaded():
    """``import tractor_fem`` (and so every CLI command) does not pay for what only some calls
    use: ``scipy.signal`` and ``scipy.stats`` (ride comfort filters, 2 s of a 2.5 s import when
    they were imported at the top), matplotlib (figures), dask (sweeps), python-control."""
    code = "import sys, tractor_fem; print(' '.join(sorted(m for m in sys.modules if m in NAMES)))"
    names = ("scipy.signal", "scipy.stats", "matplotlib", "matplotlib.pyplot", "dask", "distributed", "control")
    out = subprocess.run(
        [sys.executable, "-c", f"NAMES = {names!r}; {code}"], capture_output=True, text=True, check=True, timeout=120
    ).stdout.split()
    assert out == []


def _reach(edges: dict[str, set[str]], start: str) -> set[str]:
    seen, todo = set(), list(edges.get(start, ()))
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo.extend(edges.get(m, ()))
    return seen


def _all_groups(source: str) -> list[tuple[str, list[str]]]:
    """``(comment, names)`` of each comment-headed group of the package's ``__all__``."""
    body = source[source.index("__all__ = [") : source.index("]", source.index("__all__ = ["))]
    groups: list[tuple[str, list[str]]] = []
    for line in body.splitlines()[1:]:
        text = line.strip()
        if text.startswith("#"):
            groups.append((text.lstrip("# "), []))
        elif text:
            groups[-1][1].append(text.strip('",'))
    return groups


def test_public_namespace_is_grouped_by_pipeline_step_and_sorted():
    import tractor_fem

    groups = _all_groups((PACKAGE / "__init__.py").read_text(encoding="utf-8"))
    steps = [c.split(".")[0] for c, _ in groups if c[:1].isdigit()]
    assert steps == [str(i) for i in range(1, len(steps) + 1)] and len(steps) >= 5
    for comment, names in groups:
        assert names == sorted(names), f"__all__ group {comment!r} is not sorted"
    flat = [n for _, names in groups for n in names]
    assert flat == list(tractor_fem.__all__) and len(set(flat)) == len(flat)


def test_group_reader_sees_an_unsorted_group():
    src = '__all__ = [\n    # 1. a\n    "b",\n    "a",\n    # 2. c\n    "c",\n]\n'
    groups = _all_groups(src)
    assert groups == [("1. a", ["b", "a"]), ("2. c", ["c"])] and groups[0][1] != sorted(groups[0][1])


def test_every_public_name_and_every_module_the_docs_name_is_an_attribute_of_the_package():
    """``tf.<name>`` works for each name of ``__all__`` and for the modules the README and docs
    call by their dotted name (``tractor_fem.ride.default_road_length``: ``tf.ride`` was missing)."""
    import tractor_fem

    missing = [n for n in tractor_fem.__all__ if not hasattr(tractor_fem, n)]
    assert missing == []
    for module in ("comfort", "extremes", "ride", "road", "seat", "sweep"):
        assert hasattr(tractor_fem, module), module
