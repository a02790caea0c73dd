"""Maneuver design: identification input signals, their spectra and Fisher-information design.

- :mod:`aerosid.design.signals` — step, pulse, doublet, 3-2-1-1, 2-1-1 and any multistep,
  linear/log sweeps, Schroeder-phased multisines; the design rules Δt = 2.3/ωn (doublet)
  and Δt = 1.6/ωn (3-2-1-1).
- :mod:`aerosid.design.multisine` — Morelli's mutually orthogonal, minimum-peak-factor
  multisines for several inputs.
- :mod:`aerosid.design.spectra` — energy spectra, PSD and useful bandwidth.
- :mod:`aerosid.design.fisher` — predicted Cramér–Rao bounds from exact sensitivities and
  D-/A-optimal input design (imported lazily: it needs JAX).
"""

from aerosid._lazy import lazy_exports
from aerosid.design.multisine import MultisineDesign, assign_harmonics, orthogonal_multisines
from aerosid.design.signals import (
    DOUBLET_RULE,
    MULTISTEP_3211_RULE,
    InputSignal,
    LinearSweep,
    LogSweep,
    Multisine,
    Multistep,
    Pulse,
    SignalError,
    Step,
    design_3211,
    design_doublet,
    doublet,
    doublet_step_time,
    relative_peak_factor,
    schroeder_multisine,
    schroeder_phases,
    three_two_one_one,
    three_two_one_one_step_time,
    two_one_one,
)
from aerosid.design.spectra import Band, Spectrum, energy_spectrum, sample_energy_spectrum

_LAZY = {
    "CRITERIA": "aerosid.design.fisher",
    "FisherPrediction": "aerosid.design.fisher",
    "InputDesign": "aerosid.design.fisher",
    "MultistepFamily": "aerosid.design.fisher",
    "optimise_input": "aerosid.design.fisher",
    "predicted_information": "aerosid.design.fisher",
}

__all__ = [
    *_LAZY,
    "DOUBLET_RULE",
    "MULTISTEP_3211_RULE",
    "Band",
    "InputSignal",
    "LinearSweep",
    "LogSweep",
    "Multisine",
    "MultisineDesign",
    "Multistep",
    "Pulse",
    "SignalError",
    "Spectrum",
    "Step",
    "assign_harmonics",
    "design_3211",
    "design_doublet",
    "doublet",
    "doublet_step_time",
    "energy_spectrum",
    "orthogonal_multisines",
    "relative_peak_factor",
    "sample_energy_spectrum",
    "schroeder_multisine",
    "schroeder_phases",
    "three_two_one_one",
    "three_two_one_one_step_time",
    "two_one_one",
]

__getattr__, __dir__ = lazy_exports(globals(), _LAZY)
