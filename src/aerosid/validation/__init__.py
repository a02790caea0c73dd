"""Model validation: fit and residual metrics, corrected error bounds, prediction on new data.

* :mod:`~aerosid.validation.metrics` — TIC, fit %, R², residual RMS and bias per output;
* :mod:`~aerosid.validation.residuals` — residual autocorrelation, Ljung–Box test, PSD;
* :mod:`~aerosid.validation.bounds` — Cramér–Rao bounds corrected for coloured residuals
  (bandwidth factor of the airship study, Morelli–Klein autocorrelation correction);
* :mod:`~aerosid.validation.prediction` — prediction with frozen derivatives and
  re-estimated initial states/biases, split-record validation, metrics tables.
"""

from __future__ import annotations

from aerosid.validation.bounds import (
    CorrectedBounds,
    bandwidth_factor,
    colored_residual_covariance,
    corrected_bounds,
    cross_correlation,
    sensitivities,
)
from aerosid.validation.metrics import (
    METRIC_NAMES,
    fit_metrics,
    fit_percent,
    r_squared,
    residual_bias,
    residual_rms,
    result_metrics,
    theil_inequality,
)
from aerosid.validation.prediction import (
    REESTIMABLE,
    SplitValidation,
    bias_parameters,
    format_metrics_table,
    metrics_table,
    predict,
    split_record,
)
from aerosid.validation.residuals import (
    LjungBox,
    autocorrelation,
    ljung_box,
    residual_psd,
    whiteness_band,
)

__all__ = [
    "METRIC_NAMES",
    "REESTIMABLE",
    "CorrectedBounds",
    "LjungBox",
    "SplitValidation",
    "autocorrelation",
    "bandwidth_factor",
    "bias_parameters",
    "colored_residual_covariance",
    "corrected_bounds",
    "cross_correlation",
    "fit_metrics",
    "fit_percent",
    "format_metrics_table",
    "ljung_box",
    "metrics_table",
    "predict",
    "r_squared",
    "residual_bias",
    "residual_psd",
    "residual_rms",
    "result_metrics",
    "sensitivities",
    "split_record",
    "theil_inequality",
    "whiteness_band",
]
