"""Total least squares as FVSysID computes it (chapter 6), and where the asymptotic std fails.

The side-by-side run needs the FVSysID copy (``AEROSID_FVSYSID``), ``octave-cli`` and
``fAttasElv1.mat``; it skips, saying which is missing, otherwise.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aerosid.estimation.regression import least_squares, total_least_squares

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "compare_tls_fvsysid.py"
DATA = ROOT.parent / "shared" / "data" / "fvsysid" / "fAttasElv1.mat"


def test_asymptotic_tls_std_is_nan_with_a_reason_when_undefined():
    """A regressor whose spread is below the common TLS error variance: X'X - N s^2 D is
    indefinite, so the asymptotic covariance does not exist (NaN, and the options say why)
    while FVSysID's definition still gives numbers."""
    rng = np.random.default_rng(1)
    n = 400
    x1, x2 = rng.normal(size=n), 1e-3 * rng.normal(size=n)
    X = np.column_stack([np.ones(n), x1, x2])
    Z = np.column_stack([2 * x1 + 0.5 * rng.normal(size=n), -x1 + 0.5 * rng.normal(size=n)])
    res = total_least_squares(X, Z, ["const", "x1", "x2"], exact=[], colored=False)
    assert np.isnan(res[0].std).all() and "not positive definite" in res[0].options["covariance"]
    fv = total_least_squares(X, Z, ["const", "x1", "x2"], exact=[], tls_std="fvsysid",
                             colored=False)
    assert np.isfinite(fv[0].std).all() and "covariance" not in fv[0].options
    ok = least_squares(X[:, :2], Z[:, 0], method="tls", colored=False)
    assert np.isfinite(ok.std).all() and "covariance" not in ok.options


def test_fvsysid_tls_std_reproduced_side_by_side():
    """FVSysID's chapter-6 multivariate and univariate TLS (its umr_reg_attas data
    preparation, its SVD and LS_Stat) on fAttasElv1: aerosid's estimates and
    tls_std="fvsysid" std agree to rounding."""
    folder = os.environ.get("AEROSID_FVSYSID", "")
    if not folder or not Path(folder, "chapter06", "LS_Stat.m").is_file():
        pytest.skip("AEROSID_FVSYSID does not name the FVSysID folder (chapter06/LS_Stat.m)")
    if shutil.which("octave-cli") is None:
        pytest.skip("octave-cli is not on PATH")
    if not DATA.is_file():
        pytest.skip(f"{DATA} is not there")
    out = subprocess.run([sys.executable, str(SCRIPT)], capture_output=True, text=True,
                         cwd=ROOT / "benchmarks", timeout=300, check=True).stdout
    last = out.strip().splitlines()[-1]
    assert last.startswith("largest relative difference"), out
    est, std = (float(w.rstrip(",")) for w in (last.split()[7], last.split()[-1]))
    assert est < 1e-10 and std < 1e-10, last
