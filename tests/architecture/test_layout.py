"""The house's rules, read from the source: packages one concept each, dependencies one way,
no import circles, small files, no pickles."""

from __future__ import annotations

import ast
import importlib
import pkgutil
import subprocess

import pytest

from tests.architecture.imports import PACKAGES, ROOT, cycles, import_graph, module_name, source_files

RUNTIME = ("perception.sources", "perception.hands", "perception.posture", "perception.gestures",
           "perception.skeleton", "perception.assembly", "perception.kernels", "perception.models",
           "perception.pipeline", "perception.body", "perception.draw", "perception.errors")
OFFLINE = ("perception.synthetic", "perception.training", "perception.eval")
MAX_LINES = 400


def _within(name: str, prefixes) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def test_no_import_circles_type_only_and_function_level_imports_included():
    assert cycles(import_graph()) == []


@pytest.mark.parametrize("importer,forbidden", [
    (RUNTIME, OFFLINE + ("robot", "scenarios")),  # a node never needs the renderer
    (("bridge",), ("perception", "robot", "scenarios")),
    (("robot",), ("perception", "scenarios")),  # robot and perception meet only through messages
    (("perception",), ("robot", "scenarios")),
])
def test_dependencies_flow_one_way(importer, forbidden):
    bad = sorted((m, t) for m, targets in import_graph().items() if _within(m, importer)
                 for t in targets if _within(t, forbidden))
    assert bad == []


def test_no_python_file_is_over_400_lines():
    files = [f for f in (*source_files(), *(ROOT / "tests").rglob("*.py"))]
    long = {str(f.relative_to(ROOT)): n for f in files if (n := len(f.read_text().splitlines())) > MAX_LINES}
    assert long == {}


def test_perception_is_a_package_of_sub_packages_each_saying_what_it_offers():
    top = ROOT / "perception"
    modules = [f for f in top.glob("*.py")]
    subs = [d for d in top.iterdir() if (d / "__init__.py").is_file()]
    assert len(modules) <= 12 and len(subs) >= 4
    for d in subs:
        tree = ast.parse((d / "__init__.py").read_text())
        assert ast.get_docstring(tree), f"{d.name}/__init__.py says nothing about the package"
        exported = [n for n in tree.body if isinstance(n, ast.Assign)
                    and any(getattr(t, "id", "") == "__all__" for t in n.targets)]
        if d.name not in ("eval",):  # eval's modules are commands' back ends, each used by one
            assert exported, f"{d.name}/__init__.py has no __all__"


def test_every_module_imports():
    for top in PACKAGES:
        pkg = importlib.import_module(top)
        for m in pkgutil.walk_packages(pkg.__path__, top + "."):
            if not m.name.endswith("__main__"):
                importlib.import_module(m.name)


def test_no_pickled_file_is_in_the_repository():
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True).stdout.split()
    if not tracked:  # not a checkout: the files on disk
        tracked = [str(p.relative_to(ROOT)) for p in ROOT.rglob("*") if ".venv" not in p.parts]
    assert [f for f in tracked if f.endswith((".joblib", ".pkl", ".pickle"))] == []


# exercised by tests that run the `gesturearm` command in a subprocess (or, for the URDF
# builder, run the script): each is the back end of the command named
THROUGH_THE_COMMAND = {
    "bridge.router": "router (tests/e2e/test_distributed.py)",
    "perception.eval.assembly": "eval gestures (tests/perception/test_pipeline.py)",
    "perception.eval.perception": "eval perception --quick (tests/perception/test_pipeline.py)",
    "perception.skeleton.model": "train / eval gestures (tests/perception/skeleton/test_folder.py)",
    "perception.training.warm_kernels": "models (make test's first step; tests/scenarios/test_cli.py)",
    "robot.compiled": "models (make test's first step)",
    "scenarios.bench.interop": "bench bridge (tests/bridge/test_transport.py)",
    "scenarios.teleop.realtime": "teleop --realtime (tests/e2e/test_distributed.py)",
    "urdf.build_iiwa14": "runpy of the builder (tests/urdf/test_urdf.py)",
}


def test_every_module_is_named_by_a_test():
    """Each module is imported by a test (itself, or its names through its package), or is
    the back end of a command a test runs (`THROUGH_THE_COMMAND`, `scenarios.cli.*`)."""
    tests = [f for f in (ROOT / "tests").rglob("test_*.py")]
    named: set[str] = set()
    for f in tests:
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                named.add(node.module)
                named.update(f"{node.module}.{a.name}" for a in node.names)
            elif isinstance(node, ast.Import):
                named.update(a.name for a in node.names)
    graph = import_graph()
    missing = []
    for f in source_files():
        m = module_name(f)
        if f.name in ("__init__.py", "__main__.py") or m in named or m in THROUGH_THE_COMMAND \
                or m.startswith("scenarios.cli."):
            continue
        # reached through its package's exports
        pkg = m.rpartition(".")[0]
        if pkg in named and m in graph.get(pkg, ()):
            continue
        missing.append(m)
    assert missing == []
