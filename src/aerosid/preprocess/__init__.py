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

from aerosid._lazy import lazy_exports
from aerosid.preprocess.align import align  # eager: the name is also its module's

# public name -> module that defines it (imported on first use, so that a path needing
# one function does not load scipy.signal, scipy.ndimage and the rest)
_LAZY = {
    **dict.fromkeys((
        "air_data", "flow_conditions",
    ), f"{__name__}.airdata"),
    "derive_channels": f"{__name__}.derived",
    **dict.fromkeys((
        "METHODS", "CentralDifference", "FourierDerivative", "SavitzkyGolay", "differentiate",
        "differentiate_channels",
    ), f"{__name__}.differentiation"),
    **dict.fromkeys((
        "AIRSHIP_FIR", "END_RULES", "KERNELS", "SPENCER_15", "Butterworth", "SymmetricFIR",
        "filter_channels", "moving_average", "zero_phase_filter",
    ), f"{__name__}.filters"),
    **dict.fromkeys((
        "RecursiveFourier", "endpoint_detrend", "fourier_transform",
    ), f"{__name__}.fourier"),
    "add_kinematics": f"{__name__}.kinematics",
    **dict.fromkeys((
        "ANTI_ALIAS", "decimate", "resample",
    ), f"{__name__}.resampling"),
    **dict.fromkeys((
        "Segment", "detect_excitation", "segments_by_value", "time_window",
    ), f"{__name__}.segments"),
    **dict.fromkeys((
        "NOISE_FLOORS", "FourierSmoother", "FourierSmoothResult", "fourier_smooth",
        "smooth_channels",
    ), f"{__name__}.smoothing"),
    **dict.fromkeys((
        "PowerSpectrum", "RateProposal", "fourier_coefficients", "propose_sample_rate", "psd",
        "significant_frequency",
    ), f"{__name__}.spectra"),
}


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

__getattr__, __dir__ = lazy_exports(globals(), _LAZY)
