"""The aerosid error family.

Every error aerosid raises on bad input derives from :class:`AerosidError`, so a
caller (and the CLI) can catch them all with one ``except``. Each message names
the file, channel, line, column or parameter at fault and, where it can, what
would fix it.
"""

from __future__ import annotations

__all__ = [
    "AerosidError",
    "AerosidWarning",
    "BatchError",
    "CaseFileError",
    "ChannelError",
    "DataFileError",
    "DependencyError",
    "EstimationError",
    "ModelError",
    "OptionError",
    "PresetError",
    "TimeVectorError",
    "UnitError",
]


class AerosidError(Exception):
    """Base class of every error aerosid raises on bad input or misuse."""


class AerosidWarning(UserWarning):
    """Base class of aerosid's warnings (turned into errors in the test suite)."""


class DataFileError(AerosidError):
    """A data file is missing, empty, truncated or malformed."""


class ChannelError(AerosidError):
    """A channel is unknown, out of range, or holds invalid values."""


class TimeVectorError(AerosidError):
    """A time vector is not float64, finite and strictly increasing."""


class UnitError(AerosidError):
    """A unit is not in the conversion table."""


class PresetError(AerosidError):
    """A reader preset name is unknown."""


class ModelError(AerosidError):
    """A model definition or parameter set is inconsistent."""


class EstimationError(AerosidError):
    """An estimator was called with inconsistent data, options or parameters."""


class CaseFileError(AerosidError):
    """A TOML case file is malformed or refers to something that does not exist."""


class OptionError(AerosidError, ValueError):
    """A keyword option has an invalid value or does not apply to this call."""


class BatchError(AerosidError):
    """A batch run cannot start: no items, no Dask, or an unreachable scheduler."""


class DependencyError(AerosidError, ImportError):
    """An optional dependency this call needs is not installed (the message names the extra)."""
