"""Shared fixtures: the reference flight data in ../shared/data (skipped when absent), the
airship example's flight module."""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("AEROSID_SHARED_DATA", ROOT.parent / "shared" / "data"))


def shared_file(relative: str) -> Path:
    """Path of a reference data file; skips the calling test (with the reason) when absent."""
    path = SHARED_DATA / relative
    if not path.is_file():
        pytest.skip(f"reference data {path} not found "
                    "(../shared/data is absent outside the project)")
    return path


def airship_flight_module():
    """``examples/airship/flight.py`` imported as the module ``airship_flight``."""
    spec = importlib.util.spec_from_file_location("airship_flight",
                                                  ROOT / "examples" / "airship" / "flight.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod          # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="session")
def hfb320_cli_run(tmp_path_factory) -> Path:
    """Output folder of one ``aerosid run examples/hfb320_output_error.toml`` (result.json and
    report.html) shared by the report tests; they only read it."""
    from aerosid.cli import main

    shared_file("fvsysid/hfb320_1_10.asc")
    out = tmp_path_factory.mktemp("hfb320-cli")
    assert main(["run", str(ROOT / "examples/hfb320_output_error.toml"), "--quiet",
                 "--output", str(out)]) == 0
    return out


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """Folder of the reference flight data; skips when absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"reference data folder {SHARED_DATA} not found")
    return SHARED_DATA


#: environment variables that aerosid.cli._cache.enable_compilation_cache sets before JAX loads
_CACHE_VARIABLES = ("JAX_COMPILATION_CACHE_DIR", "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS",
                    "JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES")


@pytest.fixture(scope="session", autouse=True)
def _cache_folder(tmp_path_factory):
    """The CLI's compilation cache and kernel store of the tests: a session folder, never
    the user's ``~/.cache/aerosid``."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("AEROSID_CACHE_DIR", str(tmp_path_factory.mktemp("aerosid_cache")))
        yield


@pytest.fixture(autouse=True)
def _no_cache_after_cli():
    """An in-process ``aerosid run``/``modes``/``compat`` switches JAX's persistent cache and
    the kernel store on for the whole process; switch them off after the test, so that the
    other tests of the worker compile as a library user's code does (no cache writes)."""
    yield
    import sys

    for name in _CACHE_VARIABLES:
        os.environ.pop(name, None)
    store = sys.modules.get("aerosid.models._store")
    if store is not None:
        store.set_store(None)
    jax = sys.modules.get("jax")
    if jax is not None and jax.config.jax_compilation_cache_dir is not None:
        from jax._src import compilation_cache

        jax.config.update("jax_compilation_cache_dir", None)
        compilation_cache.reset_cache()
