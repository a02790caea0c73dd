"""JAX's persistent compilation cache for the CLI (a folder under the user's cache directory).

With it a second ``aerosid run`` of the same case skips compilation. The folder
is ``$AEROSID_CACHE_DIR`` or ``$XDG_CACHE_HOME/aerosid/jax`` (default
``~/.cache/aerosid/jax``). Caching compiled code never changes results.
"""

from __future__ import annotations

import os
from pathlib import Path


def enable_compilation_cache() -> Path:
    """Point JAX's persistent compilation cache at aerosid's cache folder; return it."""
    import jax

    base = os.environ.get("AEROSID_CACHE_DIR")
    if base:
        folder = Path(base)
    else:
        folder = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "aerosid" / "jax"
    folder.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return folder
