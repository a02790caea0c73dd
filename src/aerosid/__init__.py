"""aerosid: flight-vehicle system identification.

From recorded flight data to validated dynamic models (stability and control
derivatives, nonlinear aerodynamic coefficient models) with Cramér–Rao error
bounds. Layers, bottom to top: ``data``/``units``/``atmosphere``, ``io``,
``preprocess``, ``models``, ``design``, ``analysis``, ``estimation``,
``validation``, ``batch``, ``report``, ``cli``.

The public API is re-exported here lazily so that ``import aerosid`` stays fast
and JAX is imported only when a model or estimator is used.
"""

from __future__ import annotations

from aerosid._lazy import lazy_exports
from aerosid.data import Channel, FlightData
from aerosid.errors import (
    AerosidError,
    AerosidWarning,
    CaseFileError,
    ChannelError,
    DataFileError,
    EstimationError,
    ModelError,
    OptionError,
    PresetError,
    SamplingError,
    TimeVectorError,
    UnitError,
)

__version__ = "0.1.0"

# public name -> module that defines it (imported on first access)
_LAZY = {
    # data, units, atmosphere, io
    "isa": "aerosid.atmosphere",
    "to_si": "aerosid.units",
    "from_si": "aerosid.units",
    "read": "aerosid.io",
    "load_case": "aerosid.io.case",
    "write_csv": "aerosid.io.writers",
    # models
    "Model": "aerosid.models",
    "LinearModel": "aerosid.models",
    "simulate": "aerosid.models",
    "Parameter": "aerosid.models.parameters",
    "flight_path_reconstruction": "aerosid.models.kinematics",
    # preprocess
    "differentiate": "aerosid.preprocess",
    "fourier_smooth": "aerosid.preprocess",
    "smooth_channels": "aerosid.preprocess",
    "zero_phase_filter": "aerosid.preprocess",
    "filter_channels": "aerosid.preprocess",
    "psd": "aerosid.preprocess",
    "propose_sample_rate": "aerosid.preprocess",
    "decimate": "aerosid.preprocess",
    "resample": "aerosid.preprocess",
    # design and analysis
    "doublet": "aerosid.design",
    "three_two_one_one": "aerosid.design",
    "design_3211": "aerosid.design",
    "orthogonal_multisines": "aerosid.design",
    "energy_spectrum": "aerosid.design",
    "predicted_information": "aerosid.design.fisher",
    "optimise_input": "aerosid.design.fisher",
    "modal_analysis": "aerosid.analysis",
    "root_locus": "aerosid.analysis",
    "to_nondimensional": "aerosid.analysis",
    "to_dimensional": "aerosid.analysis",
    "trim": "aerosid.analysis.trim",
    "linearise": "aerosid.analysis.trim",
    # estimation
    "output_error": "aerosid.estimation",
    "filter_error": "aerosid.estimation.filter_error",
    "ekf": "aerosid.estimation.recursive",
    "ukf": "aerosid.estimation.recursive",
    "rls": "aerosid.estimation.recursive",
    "least_squares": "aerosid.estimation.regression",
    "least_squares_data": "aerosid.estimation.regression",
    "stepwise": "aerosid.estimation.stepwise",
    "stepwise_data": "aerosid.estimation.stepwise",
    "family_pool": "aerosid.estimation.regressors",
    "inflight_coefficients": "aerosid.estimation.inflight",
    "clip": "aerosid.estimation.collinearity",
    "collinearity_diagnostics": "aerosid.estimation.collinearity",
    "startup_values": "aerosid.estimation.startup",
    "compatibility_check": "aerosid.estimation.compatibility",
    "corrected_data": "aerosid.estimation.compatibility",
    "EstimationResult": "aerosid.estimation",
    "Status": "aerosid.estimation",
    # validation
    "predict": "aerosid.validation",
    "split_record": "aerosid.validation",
    "fit_metrics": "aerosid.validation",
    "ljung_box": "aerosid.validation",
    "corrected_bounds": "aerosid.validation",
    "metrics_table": "aerosid.validation",
    # report
    "write_report": "aerosid.report.html",
}

__all__ = [
    "AerosidError",
    "AerosidWarning",
    "CaseFileError",
    "Channel",
    "ChannelError",
    "DataFileError",
    "EstimationError",
    "FlightData",
    "ModelError",
    "OptionError",
    "PresetError",
    "SamplingError",
    "TimeVectorError",
    "UnitError",
    "__version__",
    *_LAZY,
]

__getattr__, __dir__ = lazy_exports(globals(), _LAZY)
