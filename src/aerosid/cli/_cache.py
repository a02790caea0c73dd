"""JAX's persistent compilation cache for the CLI (a folder under the user's cache directory).

With it a second ``aerosid run`` of the same case skips compilation. The folder
is ``$AEROSID_CACHE_DIR`` or ``$XDG_CACHE_HOME/aerosid/jax`` (default
``~/.cache/aerosid/jax``). Caching compiled code never changes results.

Next to it, in ``aerosid-export/``, :class:`FolderStore` keeps aerosid's kernels
compiled (:func:`aerosid.models._jax.stored_jit`), so that a cached run does not
trace or lower them either.

JAX itself is not imported here: when it is not loaded yet, the settings go into
the environment variables JAX reads when it is first imported, so that commands
which never simulate (equation error, reports, typos in a case file) do not pay
for the JAX import.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from aerosid.errors import AerosidError
from aerosid.models._store import set_store

#: JAX options of the cache: store every compiled function, however quick or small
_SETTINGS = {"jax_persistent_cache_min_compile_time_secs": 0.0,
             "jax_persistent_cache_min_entry_size_bytes": 0}


class FolderStore:
    """Traced kernels as files ``<folder>/<key>``: the store of :mod:`aerosid.models._store`."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)

    def load(self, key: str) -> bytes | None:
        try:
            return (self.folder / key).read_bytes()
        except OSError:
            return None

    def save(self, key: str, data: bytes) -> None:
        from aerosid.io.results import write_bytes

        try:  # atomic; an unwritable cache only costs the next run its tracing
            self.folder.mkdir(parents=True, exist_ok=True)
            write_bytes(self.folder / key, data)
        except (OSError, AerosidError):
            pass


def enable_compilation_cache() -> Path:
    """Point JAX's persistent compilation cache at aerosid's cache folder; return it."""
    base = os.environ.get("AEROSID_CACHE_DIR")
    if base:
        folder = Path(base)
    else:
        folder = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "aerosid" / "jax"
    folder.mkdir(parents=True, exist_ok=True)
    settings = {"jax_compilation_cache_dir": str(folder), **_SETTINGS}
    set_store(FolderStore(folder / "aerosid-export"))
    if "jax" in sys.modules:
        for name, value in settings.items():
            sys.modules["jax"].config.update(name, value)
    else:
        os.environ.update({name.upper(): str(value) for name, value in settings.items()})
    return folder
