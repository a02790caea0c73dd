"""aerosid: flight-vehicle system identification.

From recorded flight data to validated dynamic models (stability and control
derivatives, nonlinear aerodynamic coefficient models) with Cramér–Rao error
bounds. Layers, bottom to top: ``data``/``units``/``atmosphere``, ``io``,
``preprocess``, ``models``, ``design``, ``analysis``, ``estimation``,
``validation``, ``cases``, ``batch``, ``report``, ``cli``.

The public API is re-exported here lazily so that ``import aerosid`` stays fast
and JAX is imported only when a model or estimator is used.
"""

from __future__ import annotations

import os as _os
import sys as _sys


def _drop_working_directory() -> None:
    """Under ``python -m aerosid`` remove the working directory Python put first on sys.path.

    Runs before anything else is imported, so no file in the working directory
    (a ``numpy.py``, someone's ``model.py``) can be imported in place of a module.
    """
    argv = list(getattr(_sys, "orig_argv", ()))
    target = argv[argv.index("-m") + 1:][:1] if "-m" in argv else []
    if (_sys.argv[:1] == ["-m"] and target and target[0].split(".")[0] == "aerosid"
            and _sys.path and _sys.path[0] in ("", _os.getcwd())):
        del _sys.path[0]


_drop_working_directory()

from aerosid._lazy import lazy_exports  # noqa: E402
from aerosid.data import Channel, FlightData  # noqa: E402
from aerosid.errors import (  # noqa: E402
    AerosidError,
    AerosidWarning,
    CaseFileError,
    ChannelError,
    DataFileError,
    DependencyError,
    EstimationError,
    ModelError,
    OptionError,
    PresetError,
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
    "write_csv": "aerosid.io.writers",
    # models
    "Model": "aerosid.models",
    "LinearModel": "aerosid.models",
    "simulate": "aerosid.models.simulate",
    "Parameter": "aerosid.models.parameters",
    "model_factory": "aerosid.models.factory",
    "flight_path_reconstruction": "aerosid.models.kinematics",
    # preprocess
    "differentiate": "aerosid.preprocess",
    "fourier_smooth": "aerosid.preprocess",
    "smooth_channels": "aerosid.preprocess",
    "zero_phase_filter": "aerosid.preprocess",
    "filter_channels": "aerosid.preprocess",
    "psd": "aerosid.preprocess",
    "fourier_transform": "aerosid.preprocess",
    "propose_sample_rate": "aerosid.preprocess",
    "decimate": "aerosid.preprocess",
    "resample": "aerosid.preprocess",
    "align": "aerosid.preprocess",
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
    "fd_regression": "aerosid.estimation",
    "fd_equation_error": "aerosid.estimation",
    "fd_output_error": "aerosid.estimation",
    "tfest": "aerosid.estimation",
    "loest": "aerosid.estimation",
    "frequency_response": "aerosid.estimation",
    "realtime_fd_regression": "aerosid.estimation",
    "EstimationResult": "aerosid.estimation",
    "Status": "aerosid.estimation",
    # validation
    "predict": "aerosid.validation",
    "split_record": "aerosid.validation",
    "fit_metrics": "aerosid.validation",
    "ljung_box": "aerosid.validation",
    "corrected_bounds": "aerosid.validation",
    "metrics_table": "aerosid.validation",
    # cases
    "load_case": "aerosid.cases",
    "run_case": "aerosid.cases",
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
    "DependencyError",
    "EstimationError",
    "FlightData",
    "ModelError",
    "OptionError",
    "PresetError",
    "TimeVectorError",
    "UnitError",
    "__version__",
    *_LAZY,
]

__getattr__, __dir__ = lazy_exports(globals(), _LAZY)
