"""``aerosid batch``: one case over many flights on a real Dask cluster, resumable, isolated."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aerosid.batch import BatchItem
from aerosid.cli import main
from aerosid.io.writers import write_csv
from aerosid.testing import SHORT_PERIOD_TRUTH, short_period_problem

pytest.importorskip("dask.distributed")

CASE = """
name = "short period fleet"
output = "out/fleet"

[data]
files = ["unused.csv"]

[model]
source = "aerosid.models.library:short_period"

[parameters]
{start}

[initial_state]
values = [0.0, 0.0]

[method]
name = "output_error"
max_iter = 30
"""


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    """Folder with a case file, 4 simulated flights (seeds 0–3) and one corrupt log."""
    root = tmp_path_factory.mktemp("fleet")
    for seed in range(4):
        write_csv(root / f"flight{seed}.csv", short_period_problem(seed).data[0])
    (root / "flight9.csv").write_text("time,alpha,q,de\n0,1,2\n0.02,x,y,z\n")
    start = "\n".join(f"{k} = {0.7 * v!r}" for k, v in SHORT_PERIOD_TRUTH.items())
    (root / "case.toml").write_text(CASE.format(start=start), encoding="utf-8")
    return root


def _run(fleet, *extra):
    return main(["batch", str(fleet / "case.toml"), "--data", str(fleet / "flight*.csv"),
                 "--output", str(fleet / "out"), "--quiet", *extra])


def test_batch_on_a_local_dask_cluster_isolates_the_bad_log_and_resumes(fleet, capsys):
    assert _run(fleet, "--workers", "2") == 1           # one item failed
    out = fleet / "out"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["items"] == 5 and summary["ok"] == 4 and summary["failed"] == 1
    bad = [o for o in summary["outcomes"] if o["status"] == "failed"]
    assert bad[0]["label"] == "flight9.csv" and bad[0]["error"].startswith("DataFileError")
    # every good item recovers the truth within 3 Cramér–Rao std
    for o in summary["outcomes"]:
        if o["status"] == "ok":
            assert o["converged"]
            for name in ("Z_alpha", "M_alpha", "M_q", "M_de"):
                err = abs(o["estimates"][name] - SHORT_PERIOD_TRUTH[name])
                assert err < 3 * o["std"][name], (o["label"], name)
    import pandas as pd

    table = pd.read_parquet(out / "summary.parquet")
    assert list(table["item"]) == [f"flight{s}.csv" for s in (0, 1, 2, 3, 9)]
    assert np.allclose(pd.read_csv(out / "summary.csv")["M_q"].dropna(),
                       table["M_q"].dropna(), rtol=1e-9)
    assert (out / "fleet.html").read_text().count("<img") == len(SHORT_PERIOD_TRUTH)
    # the rerun skips the four finished items (the bad one is tried again)
    capsys.readouterr()
    assert _run(fleet, "--workers", "0") == 1
    again = json.loads((out / "summary.json").read_text())
    assert again["skipped"] == 4
    assert again["outcomes"][:4] == summary["outcomes"][:4]


def test_a_changed_case_runs_every_item_again(fleet, tmp_path):
    from aerosid.batch import item_key

    item = BatchItem(fleet / "flight0.csv")
    assert item_key(item, "case-a") != item_key(item, "case-b")
    assert item_key(item, "case-a") == item_key(BatchItem(fleet / "flight0.csv"), "case-a")
    assert item_key(BatchItem(item.path, 0.0, 5.0), "case-a") != item_key(item, "case-a")


def test_bad_batch_input_is_a_typed_error(fleet, capsys):
    assert main(["batch", str(fleet / "case.toml"), "--data", str(fleet / "none*.ulg")]) == 2
    assert "matches no file" in capsys.readouterr().err
