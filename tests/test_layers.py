"""The package's layers: no module imports from a layer above its own, and every import
of the package's own modules stands at the top of its module (none hidden in a function)."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "puma_redundancy"

#: Folders (and top-level modules) from the bottom layer up; a module may import from its
#: own layer and the ones below it.
LAYERS = (("errors", "registry", "checks"), ("robot",), ("numerics",), ("criteria",), ("resolvers",),
          ("control",), ("analysis",), ("app",))


def _layer(parts: tuple[str, ...]) -> int:
    for i, names in enumerate(LAYERS):
        if parts and parts[0] in names:
            return i
    raise AssertionError(f"module {'.'.join(parts)} belongs to no layer; add it to LAYERS")


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).with_suffix("").parts
        if rel == ("__init__",):
            continue  # the package's public face re-exports from every layer
        yield path, rel


def _imports(tree: ast.Module, rel: tuple[str, ...]):
    """(node, imported module parts inside the package) for each import of the package in
    the module ``rel`` (its path parts inside the package, without the suffix)."""
    package = rel[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)] if node.level > 1 else package
                target = base + tuple(node.module.split(".")) if node.module else base
                if not node.module:  # from . import a, b: modules of that package
                    for alias in node.names:
                        yield node, target + (alias.name,)
                    continue
                yield node, target
            elif node.module and node.module.split(".")[0] == "puma_redundancy":
                yield node, tuple(node.module.split(".")[1:])
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "puma_redundancy":
                    yield node, tuple(alias.name.split(".")[1:])


def test_no_module_imports_from_a_layer_above():
    upward = []
    for path, rel in _modules():
        own = _layer(rel)
        for node, target in _imports(ast.parse(path.read_text()), rel):
            if target and _layer(target) > own:
                upward.append(f"{'/'.join(rel)}.py:{node.lineno} imports {'.'.join(target)}")
    assert not upward, "\n".join(upward)


def test_the_package_is_imported_at_the_top_of_each_module():
    hidden = []
    for path, rel in _modules():
        tree = ast.parse(path.read_text())
        top = {id(n) for n in tree.body}
        for node, target in _imports(tree, rel):
            if id(node) not in top:
                hidden.append(f"{'/'.join(rel)}.py:{node.lineno} imports {'.'.join(target)} inside a block")
    assert not hidden, "\n".join(hidden)


def test_the_checker_sees_relative_and_absolute_imports():
    """A guard against a checker that finds nothing."""
    tree = ast.parse("from ..robot.model import RobotModel\nfrom . import base\n"
                     "def f():\n    from puma_redundancy.app import cli\n")
    found = [(type(n).__name__, t) for n, t in _imports(tree, ("resolvers", "qp"))]
    assert found == [("ImportFrom", ("robot", "model")), ("ImportFrom", ("resolvers", "base")),
                     ("ImportFrom", ("app",))]
