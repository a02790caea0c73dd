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

import importlib

from aerosid.data import Channel, FlightData
from aerosid.errors import (
    AerosidError,
    AerosidWarning,
    CaseFileError,
    ChannelError,
    DataFileError,
    EstimationError,
    ModelError,
    PresetError,
    TimeVectorError,
    UnitError,
)

__version__ = "0.1.0"

# public name -> module that defines it (imported on first access)
_LAZY = {
    "isa": "aerosid.atmosphere",
    "to_si": "aerosid.units",
    "from_si": "aerosid.units",
    "Model": "aerosid.models",
    "LinearModel": "aerosid.models",
    "simulate": "aerosid.models",
    "Parameter": "aerosid.models.parameters",
    "output_error": "aerosid.estimation",
    "EstimationResult": "aerosid.estimation",
    "Status": "aerosid.estimation",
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
    "PresetError",
    "TimeVectorError",
    "UnitError",
    "__version__",
    *_LAZY,
]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'aerosid' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(__all__)
