"""The tree is the architecture: imports point only downwards, matplotlib only in report/."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

import aerosid

SRC = Path(aerosid.__file__).resolve().parent

# bottom to top; a module may import only from its own layer or lower ones
LAYERS = ["base", "io", "preprocess", "models", "design", "analysis", "estimation",
          "validation", "cases", "batch", "report", "cli"]
BASE = {"data", "units", "atmosphere", "errors", "expressions"}
TOP_LEVEL = {"__init__", "__main__", "testing"}  # re-export / entry points / test helpers


def _layer(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "aerosid" or len(parts) == 1:
        return None
    head = parts[1]
    if head in BASE:
        return "base"
    return head if head in LAYERS else None


def _imports(path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name


def _modules():
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC.parent).with_suffix("")
        yield ".".join(rel.parts), path


def test_imports_point_only_downwards():
    bad = []
    for module, path in _modules():
        if module.split(".")[-1] in TOP_LEVEL and module.count(".") == 1:
            continue
        own = _layer(module)
        if own is None:
            continue
        for imported in _imports(path):
            other = _layer(imported)
            if other is not None and LAYERS.index(other) > LAYERS.index(own):
                bad.append(f"{module} ({own}) imports {imported} ({other})")
    assert not bad, "\n".join(bad)


def test_numerical_layers_know_no_files():
    """Estimators, models and validation never import the readers or the case layer."""
    offenders = []
    for module, path in _modules():
        if _layer(module) not in ("estimation", "models", "validation"):
            continue
        for imported in _imports(path):
            if imported.split(".")[:2] in (["aerosid", "io"], ["aerosid", "cases"]):
                offenders.append(f"{module} imports {imported}")
    assert not offenders, "\n".join(offenders)


def test_only_report_imports_matplotlib():
    offenders = [m for m, p in _modules() if not m.startswith("aerosid.report")
                 and any(i.split(".")[0] == "matplotlib" for i in _imports(p))]
    assert not offenders


@pytest.mark.parametrize("name", sorted(aerosid._LAZY))
def test_every_public_name_resolves(name):
    assert getattr(aerosid, name) is getattr(importlib.import_module(aerosid._LAZY[name]), name)


def test_every_error_derives_from_aerosid_error():
    from aerosid import errors

    for name in errors.__all__:
        cls = getattr(errors, name)
        if name != "AerosidWarning":
            assert issubclass(cls, aerosid.AerosidError), name
