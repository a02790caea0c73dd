"""JAX's persistent compilation cache for the CLI (a folder under the user's cache directory).

With it a second ``aerosid run`` of the same case skips compilation. The folder
is ``$AEROSID_CACHE_DIR`` or ``$XDG_CACHE_HOME/aerosid/jax`` (default
``~/.cache/aerosid/jax``). Caching compiled code never changes results.

JAX itself is not imported here: when it is not loaded yet, the settings go into
the environment variables JAX reads when it is first imported, so that commands
which never simulate (equation error, reports, typos in a case file) do not pay
for the JAX import.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

#: JAX options of the cache: store every compiled function, however quick or small
_SETTINGS = {"jax_persistent_cache_min_compile_time_secs": 0.0,
             "jax_persistent_cache_min_entry_size_bytes": 0}


def enable_compilation_cache() -> Path:
    """Point JAX's persistent compilation cache at aerosid's cache folder; return it."""
    base = os.environ.get("AEROSID_CACHE_DIR")
    if base:
        folder = Path(base)
    else:
        folder = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "aerosid" / "jax"
    folder.mkdir(parents=True, exist_ok=True)
    settings = {"jax_compilation_cache_dir": str(folder), **_SETTINGS}
    if "jax" in sys.modules:
        for name, value in settings.items():
            sys.modules["jax"].config.update(name, value)
    else:
        os.environ.update({name.upper(): str(value) for name, value in settings.items()})
    return folder
