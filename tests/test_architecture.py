"""The import graph of trajik: layers one way, no cycles, lazy imports included.

Read from the sources (every ``import`` statement, at module level or inside a function), so a
lazy import cannot hide a cycle; imports under ``if TYPE_CHECKING:`` (annotations only) are not
run and do not count. ``from package import submodule`` is an edge to the submodule only: the
package's ``__init__`` is not what it reads.
"""

import ast
import pathlib

import pytest

SRC = pathlib.Path(__file__).resolve().parents[1] / "src" / "trajik"

# Lowest first: a module may import its own layer and the layers below, never one above.
LAYERS = (
    ("trajik._kernels", "trajik.exceptions", "trajik._version", "trajik.validation",
     "trajik._checks", "trajik._files", "trajik._writer", "trajik._exits", "trajik._lazy",
     "trajik._terminal"),
    ("trajik.models",),
    ("trajik.kinematics",),
    ("trajik.presets", "trajik.references", "trajik.schemes", "trajik.results",
     "trajik.objectives"),
    ("trajik.integration",),
    ("trajik.singular",),
    ("trajik.tracking", "trajik.timing", "trajik.online"),
    ("trajik.demos", "trajik.scenarios", "trajik.batch", "trajik.warmup"),
    ("trajik.cli", "trajik"),
)


def _modules():
    mods = {}
    for path in SRC.rglob("*.py"):
        parts = path.relative_to(SRC.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        mods[name] = path
    return mods


def _graph():
    mods = _modules()
    graph = {}
    for name, path in mods.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges = set()
        tree = ast.parse(path.read_text(encoding="utf-8"))
        typing_only = {id(n) for block in ast.walk(tree) if _is_type_checking(block)
                       for n in ast.walk(block)}
        for node in ast.walk(tree):
            if id(node) in typing_only:  # annotations only: no import at run time
                continue
            if isinstance(node, ast.Import):
                edges |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*up, base] if base else up)
                subs = {f"{base}.{a.name}" for a in node.names} & mods.keys()
                edges |= subs if subs else {base}
        graph[name] = {m for m in edges if m in mods and m != name}
    return graph


def _is_type_checking(node):
    return isinstance(node, ast.If) and (
        getattr(node.test, "id", None) == "TYPE_CHECKING"
        or getattr(node.test, "attr", None) == "TYPE_CHECKING")


def _layer(module):
    best = None
    for rank, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            if module == prefix or module.startswith(prefix + "."):
                if best is None or len(prefix) > best[1]:
                    best = (rank, len(prefix))
    if best is None:
        pytest.fail(f"{module} is in no layer of tests/test_architecture.py: place it")
    return best[0]


def test_every_import_goes_down_or_sideways():
    graph = _graph()
    wrong = [f"{a} (layer {_layer(a)}) imports {b} (layer {_layer(b)})"
             for a, targets in sorted(graph.items()) for b in sorted(targets)
             if a != "trajik" and b != "trajik" and _layer(b) > _layer(a)]
    assert not wrong, "\n".join(wrong)


def test_no_import_cycle():
    graph = _graph()
    state, stack, cycles = {}, [], []

    def visit(u):
        state[u] = "open"
        stack.append(u)
        for v in sorted(graph[u]):
            if state.get(v) == "open":
                cycles.append(" -> ".join([*stack[stack.index(v):], v]))
            elif v not in state:
                visit(v)
        stack.pop()
        state[u] = "done"

    for module in sorted(graph):
        if module not in state and module != "trajik":
            visit(module)
    assert not cycles, "\n".join(cycles)


def test_the_graph_is_read():
    # the checks above are empty if the parser finds no edge: the run layer's known imports
    graph = _graph()
    assert "trajik._kernels.loop" in graph["trajik.integration"]
    assert "trajik.integration" in graph["trajik.singular.analysis"]
    assert "trajik.singular.passage" in graph["trajik.tracking"]


def test_the_lazy_attributes_name_modules_that_define_them():
    # trajik, trajik.demos and trajik.scenarios import names on first use (trajik._lazy): each
    # listed in __all__ resolves, to the object its module defines
    import importlib

    for package in ("trajik", "trajik.demos", "trajik.scenarios"):
        module = importlib.import_module(package)
        for name in module.__all__:
            assert getattr(module, name) is not None, f"{package}.{name}"
            assert name in dir(module)


def _probe(code):
    # what a fresh interpreter on this tree prints after running ``code``
    import os
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": str(SRC.parent)}
    return subprocess.run([sys.executable, "-c", code], env=env, check=True,
                          capture_output=True, text=True, timeout=300).stdout


def test_the_console_script_starts_without_the_batch_runner_tracker_or_scenario_runs():
    # what every `trajik` command pays before it starts: the CLI, its parser, and the solver
    out = _probe("import sys, trajik.cli; trajik.cli.build_parser(); "
                 "print(sorted(m for m in sys.modules if m.startswith(('trajik.batch', "
                 "'trajik.online', 'trajik.scenarios.core', 'trajik.scenarios.outputs'))))")
    assert out.strip() == "[]"


def test_the_console_script_and_the_results_load_no_numba():
    # `trajik demo` forks its writer before anything compiled is loaded: the writer draws and
    # writes a demo's files with these modules alone, and imports matplotlib meanwhile
    out = _probe("import sys, trajik, trajik.cli, trajik.results.plots, trajik.results.postures, "
                 "trajik.results.report, trajik.demos.solved; trajik.cli.build_parser(); "
                 "print(sorted(m for m in sys.modules if m.split('.')[0] in ('numba', 'llvmlite') "
                 "or m.startswith('trajik._kernels')))")
    assert out.strip() == "[]"


def test_the_demos_writer_prepares_without_numba():
    # what trajik demo's writer runs ahead (matplotlib, the demos' figure grids) needs nothing
    # compiled: it is forked before this process loads Numba
    out = _probe("import sys, trajik.cli as c; "
                 "steps = c._prepare_demo_figures(c.build_parser().parse_args(['demo'])); "
                 "n = sum(1 for _ in steps); from trajik.results import plots; "
                 "print(n, sum(map(len, plots._BUILT.values())), "
                 "[m for m in sys.modules if m.split('.')[0] in ('numba', 'llvmlite')])")
    assert out.split() == ["3", "3", "[]"]  # (the PUMA's two figures, the IRb-6's one)
