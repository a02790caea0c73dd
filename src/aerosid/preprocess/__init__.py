"""Preprocessing of flight data before estimation.

Zero-phase filters (:mod:`~aerosid.preprocess.filters`), global Fourier smoothing
with a Wiener filter (:mod:`~aerosid.preprocess.smoothing`), smoothed numerical
differentiation (:mod:`~aerosid.preprocess.differentiation`), finite Fourier
transforms for frequency-domain estimation (:mod:`~aerosid.preprocess.fourier`), spectra and
resampling (:mod:`~aerosid.preprocess.spectra`, :mod:`~aerosid.preprocess.resampling`),
channels derived from safe expressions (:mod:`~aerosid.preprocess.derived`) and air
data (:mod:`~aerosid.preprocess.airdata`: α, β, V, ρ, Mach, q̄).

Every function takes plain arrays ``time`` (uniform, [s]) and ``values`` of shape
(n,) or (n, m); the ``*_channels`` conveniences take a :class:`~aerosid.FlightData`
and return a new one. Nothing here shifts a signal in time.

Flight logs: :func:`align` puts a :class:`~aerosid.io.FlightLog`'s topics on one
time base (:mod:`~aerosid.preprocess.align`); :mod:`~aerosid.preprocess.kinematics`
converts attitude representations, frames and air data; :mod:`~aerosid.preprocess.segments`
cuts records into time windows, mode runs and proposed excitation manoeuvres.
"""

from aerosid.preprocess.airdata import air_data, flow_conditions
from aerosid.preprocess.align import align
from aerosid.preprocess.derived import derive_channels
from aerosid.preprocess.differentiation import (
    METHODS,
    CentralDifference,
    FourierDerivative,
    SavitzkyGolay,
    differentiate,
    differentiate_channels,
)
from aerosid.preprocess.filters import (
    AIRSHIP_FIR,
    END_RULES,
    KERNELS,
    SPENCER_15,
    Butterworth,
    SymmetricFIR,
    filter_channels,
    moving_average,
    zero_phase_filter,
)
from aerosid.preprocess.fourier import RecursiveFourier, endpoint_detrend, fourier_transform
from aerosid.preprocess.kinematics import add_kinematics
from aerosid.preprocess.resampling import ANTI_ALIAS, decimate, resample
from aerosid.preprocess.segments import (
    Segment,
    detect_excitation,
    segments_by_value,
    time_window,
)
from aerosid.preprocess.smoothing import (
    NOISE_FLOORS,
    FourierSmoother,
    FourierSmoothResult,
    fourier_smooth,
    smooth_channels,
)
from aerosid.preprocess.spectra import (
    PowerSpectrum,
    RateProposal,
    fourier_coefficients,
    propose_sample_rate,
    psd,
    significant_frequency,
)

__all__ = [
    "AIRSHIP_FIR",
    "ANTI_ALIAS",
    "END_RULES",
    "KERNELS",
    "METHODS",
    "NOISE_FLOORS",
    "SPENCER_15",
    "Butterworth",
    "CentralDifference",
    "FourierDerivative",
    "FourierSmoothResult",
    "FourierSmoother",
    "PowerSpectrum",
    "RecursiveFourier",
    "RateProposal",
    "SavitzkyGolay",
    "Segment",
    "SymmetricFIR",
    "add_kinematics",
    "air_data",
    "align",
    "decimate",
    "derive_channels",
    "detect_excitation",
    "differentiate",
    "differentiate_channels",
    "endpoint_detrend",
    "filter_channels",
    "fourier_coefficients",
    "flow_conditions",
    "fourier_smooth",
    "fourier_transform",
    "moving_average",
    "propose_sample_rate",
    "psd",
    "resample",
    "segments_by_value",
    "significant_frequency",
    "smooth_channels",
    "time_window",
    "zero_phase_filter",
]
