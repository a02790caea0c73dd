"""Safe model resolution: what a case file's ``[model] source`` may name.

A case file cannot run code it does not name explicitly. ``source`` resolves
only to

1. a factory of aerosid's own model package, ``"aerosid.models.library:NAME"``
   (any module under :mod:`aerosid.models`, e.g.
   ``"aerosid.models.kinematics:flight_path_reconstruction"``);
2. a model registered by an installed package as an entry point of the group
   ``aerosid.models``: by its entry-point name (``source = "my_uav"``) or by the
   exact ``"module:function"`` the entry point names;
3. a ``"model.py:NAME"`` file inside the case file's own folder tree (no
   ``..``, no absolute path, no symbolic link leading out of it), unless the
   caller allows external files (``aerosid run --allow-external-model``).

The function must be declared with :func:`aerosid.model_factory`, its
``[model] options`` must be keyword arguments of its signature (of the type of
their default), and it must return a :class:`~aerosid.models.Model`. Anything
else (``"os:system"``, ``"subprocess:run"``, an undecorated function) is a
:class:`~aerosid.errors.CaseFileError` naming the file and key, raised before
anything is imported or called. A model *file* is Python code and runs when
loaded: name only files you trust.
"""

from __future__ import annotations

import importlib
import json
import re
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from aerosid.cases._check import Where, check_signature_options, did_you_mean
from aerosid.errors import AerosidError

__all__ = ["ENTRY_POINT_GROUP", "check_source", "load_model", "resolve_factory"]

#: entry-point group under which installed packages register model factories
ENTRY_POINT_GROUP = "aerosid.models"
_LIBRARY = "aerosid.models"
_DOTTED = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)*$")
_ALLOWED = ("'aerosid.models.library:NAME' (aerosid's model library), a registered entry "
            f"point (group {ENTRY_POINT_GROUP!r}) or 'model.py:NAME' inside the case folder")
_MODELS: dict[tuple, Any] = {}


def _entry_points():
    import importlib.metadata

    return importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)


def _model_file(where_: str, base: Path, w: Where, allow_external: bool) -> Path:
    """The resolved ``model.py`` a source names, checked to lie inside the case folder."""
    rel = Path(where_)
    if not allow_external and (rel.is_absolute() or ".." in rel.parts):
        raise w.error("source", f"model file {where_!r} must lie inside the case folder "
                                f"{base} (no '..', no absolute path; aerosid run "
                                "--allow-external-model allows it)")
    file = (base / rel).resolve()
    if not allow_external and not file.is_relative_to(base.resolve()):
        raise w.error("source", f"model file {where_!r} resolves to {file}, outside the case "
                                f"folder {base} (aerosid run --allow-external-model allows it)")
    if not file.is_file():
        raise w.error("source", f"model file {file} not found")
    return file


def _import_file(file: Path, name: str, w: Where):
    import hashlib
    import importlib.util

    module_name = "aerosid_case_model_" + hashlib.sha1(str(file).encode()).hexdigest()[:12]
    spec = importlib.util.spec_from_file_location(module_name, file)
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        sys.modules.pop(module_name, None)
        raise w.error("source", f"model file {file} failed to import: "
                                f"{type(exc).__name__}: {exc}") from None
    return getattr(module, name, None), str(file)


def check_source(source: str, *, base_dir, where: Where, allow_external: bool = False):
    """Check that ``source`` names something a case file may name, importing nothing.

    Returns what :func:`resolve_factory` loads: ``("entry point", ep)``,
    ``("file", path, name)`` or ``("module", module, name)``. Raises
    :class:`CaseFileError` for anything else.
    """
    w = where
    if ":" not in source:
        eps = {ep.name: ep for ep in _entry_points()}
        if source not in eps:
            raise w.error("source", f"{source!r} is not a registered model entry point"
                                    f"{did_you_mean(source, eps)}; give 'module:function' "
                                    f"— one of {_ALLOWED}")
        return ("entry point", eps[source])
    module, _, name = source.partition(":")
    if not name.isidentifier() or not module:
        raise w.error("source", f"{source!r} must look like 'module:function' or "
                                "'model.py:function'")
    if module.endswith(".py"):
        return ("file", _model_file(module, Path(base_dir), w, allow_external), name)
    if _DOTTED.match(module) and (module == _LIBRARY or module.startswith(_LIBRARY + ".")):
        return ("module", module, name)
    match = [ep for ep in _entry_points() if ep.value.replace(" ", "") == source]
    if not match:
        raise w.error("source", f"{source!r} is not allowed: a case file may name "
                                f"{_ALLOWED}")
    return ("entry point", match[0])


def resolve_factory(source: str, *, base_dir, where: Where, allow_external: bool = False):
    """The model factory named by ``source`` (checked, not yet called).

    Returns ``(function, origin)`` where ``origin`` is the resolved file or
    module. Raises :class:`CaseFileError` for anything a case file may not name.
    """
    w = where
    kind, *what = check_source(source, base_dir=base_dir, where=w,
                               allow_external=allow_external)
    if kind == "entry point":
        factory, origin = _load_entry_point(what[0], w), what[0].value
    elif kind == "file":
        factory, origin = _import_file(*what, w)
    else:
        module, name = what
        try:
            mod = importlib.import_module(module)
        except ImportError:
            raise w.error("source", f"{module!r} is not a module of aerosid's model "
                                    "package") from None
        factory, origin = getattr(mod, name, None), module
    from aerosid.models.factory import is_model_factory

    if factory is None:
        raise w.error("source", f"{source!r}: no function {source.split(':')[-1]!r} in {origin}")
    if not is_model_factory(factory):
        raise w.error("source", f"{source!r} is not declared a model factory (decorate it "
                                "with @aerosid.model_factory)")
    return factory, origin


def _load_entry_point(ep, w: Where):
    try:
        return ep.load()
    except Exception as exc:
        raise w.error("source", f"model entry point {ep.name!r} ({ep.value}) cannot be "
                                f"loaded: {type(exc).__name__}: {exc}") from None


def load_model(source: str, *, base_dir, options: Mapping[str, Any] | None = None,
               where: Where | None = None, allow_external: bool = False):
    """Build the model named by ``source`` with keyword ``options`` (see the module doc).

    Within one process the same source and options (and model-file modification
    time) give the same model object, so its compiled simulation is reused by
    every step of a run (estimation, validation, bounds, report).

    Raises
    ------
    CaseFileError
        A source a case may not name, an undeclared function, an unknown option
        or one of the wrong type, a factory that raises or returns no model.
    """
    from aerosid.models import Model

    w = (where or Where(Path(base_dir) / "<case>")).at("model")
    options = dict(options or {})
    factory, origin = resolve_factory(source, base_dir=base_dir, where=w,
                                      allow_external=allow_external)
    file = Path(origin)
    key = (source, origin, file.stat().st_mtime_ns if origin.endswith(".py") else None,
           json.dumps(options, sort_keys=True, default=repr))
    if key in _MODELS:
        return _MODELS[key]
    check_signature_options(w, "options", factory, options)
    try:
        model = factory(**options)
    except AerosidError as exc:
        raise w.error("source", f"model factory {source!r} rejected its options: {exc}") from None
    except Exception as exc:
        raise w.error("source", f"model factory {source!r} raised {type(exc).__name__}: "
                                f"{exc}") from None
    if not isinstance(model, Model):
        raise w.error("source", f"model factory {source!r} returned {type(model).__name__}, "
                                "not an aerosid Model or LinearModel")
    _MODELS[key] = model
    return model
