"""Model validation: fit and residual metrics, corrected error bounds, prediction on new data.

* :mod:`~aerosid.validation.metrics` — TIC, fit %, R², residual RMS and bias per output;
* :mod:`~aerosid.validation.residuals` — residual autocorrelation, Ljung–Box test, PSD;
* :mod:`~aerosid.validation.bounds` — Cramér–Rao bounds corrected for coloured residuals
  (bandwidth factor of the airship study, Morelli–Klein autocorrelation correction);
* :mod:`~aerosid.validation.prediction` — prediction with frozen derivatives and
  re-estimated initial states/biases, split-record validation, metrics tables.

Names are re-exported lazily, so that e.g. the coloured-residual bounds load
without the scipy.signal/scipy.stats imports of the residual tests.
"""

from __future__ import annotations

from aerosid._lazy import lazy_exports

_LAZY = {
    "CorrectedBounds": "aerosid.validation.bounds",
    "bandwidth_factor": "aerosid.validation.bounds",
    "colored_residual_covariance": "aerosid.validation.bounds",
    "corrected_bounds": "aerosid.validation.bounds",
    "cross_correlation": "aerosid.validation.bounds",
    "sensitivities": "aerosid.validation.bounds",
    "METRIC_NAMES": "aerosid.validation.metrics",
    "fit_metrics": "aerosid.validation.metrics",
    "fit_percent": "aerosid.validation.metrics",
    "r_squared": "aerosid.validation.metrics",
    "residual_bias": "aerosid.validation.metrics",
    "residual_rms": "aerosid.validation.metrics",
    "result_metrics": "aerosid.validation.metrics",
    "theil_inequality": "aerosid.validation.metrics",
    "REESTIMABLE": "aerosid.validation.prediction",
    "SplitValidation": "aerosid.validation.prediction",
    "bias_parameters": "aerosid.validation.prediction",
    "format_metrics_table": "aerosid.validation.prediction",
    "metrics_table": "aerosid.validation.prediction",
    "predict": "aerosid.validation.prediction",
    "split_record": "aerosid.validation.prediction",
    "LjungBox": "aerosid.validation.residuals",
    "autocorrelation": "aerosid.validation.residuals",
    "ljung_box": "aerosid.validation.residuals",
    "residual_psd": "aerosid.validation.residuals",
    "whiteness_band": "aerosid.validation.residuals",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(globals(), _LAZY)
