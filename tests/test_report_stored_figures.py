"""aerosid report draws from what result.json stores: the same figures, without JAX, SciPy's
statistics or matplotlib, and the same page as the report written by aerosid run."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest

_PROBE = """
import sys
from aerosid.cli import main
status = main(["report", sys.argv[1], "-o", sys.argv[2]])
print(status, *(m in sys.modules for m in ("jax", "scipy.stats", "scipy.signal", "matplotlib")))
"""


def test_result_json_stores_the_figure_data(hfb320_cli_run):
    figures = json.loads((hfb320_cli_run / "result.json").read_text())["figures"]
    lam = np.array(figures["eigenvalues"]["real"]) + 1j * np.array(figures["eigenvalues"]["imag"])
    assert lam.size == 4 and np.all(lam.real < 0)  # HFB-320: short period and phugoid, stable
    assert "linearised at the initial state" in figures["eigenvalue_caption"]
    res = figures["residuals"]
    assert res["band"] == pytest.approx(1.959964 / np.sqrt(601), rel=1e-6)
    for o in ("V", "alpha", "theta", "q", "qdot", "ax", "az"):
        assert res["outputs"][o]["rho"][0] == pytest.approx(1.0)
        assert 0.0 <= res["outputs"][o]["pvalue"] <= 1.0
        assert len(figures["spectra"][o]["measured"]) == len(figures["spectra"][o]["frequency"])


def test_report_rebuilt_without_jax_scipy_stats_signal_or_matplotlib(hfb320_cli_run, tmp_path):
    again = tmp_path / "again.html"
    proc = subprocess.run([sys.executable, "-c", _PROBE, str(hfb320_cli_run / "result.json"),
                           str(again)], capture_output=True, text=True, check=True)
    assert proc.stdout.split() == ["0", "False", "False", "False", "False"], proc.stderr[-2000:]

    def body(page):  # the page without its time stamp
        return re.sub(r"report generated [^<]*", "", page.read_text())

    assert body(again) == body(hfb320_cli_run / "report.html")
