"""``aerosid`` gives XLA's CPU client one pool thread unless the environment says otherwise."""

from __future__ import annotations

import os

import pytest

from aerosid.cli import main


def test_the_command_line_sets_one_xla_thread(monkeypatch):
    monkeypatch.delenv("PJRT_NPROC", raising=False)
    with pytest.raises(SystemExit):
        main(["--version"])
    assert os.environ["PJRT_NPROC"] == "1"


def test_a_thread_count_the_user_set_is_kept(monkeypatch):
    monkeypatch.setenv("PJRT_NPROC", "4")
    with pytest.raises(SystemExit):
        main(["--version"])
    assert os.environ["PJRT_NPROC"] == "4"
