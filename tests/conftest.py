"""Shared fixtures: the reference flight data in ../shared/data (skipped when absent)."""

from __future__ import annotations

import os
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


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """Folder of the reference flight data; skips when absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"reference data folder {SHARED_DATA} not found")
    return SHARED_DATA
