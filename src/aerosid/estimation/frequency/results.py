"""Result of the frequency-domain output-error estimator (frozen, JSON-ready)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aerosid.data import frozen_array
from aerosid.errors import EstimationError
from aerosid.estimation.results import Status, jsonable

__all__ = ["FrequencyDomainResult", "complex_json"]


def complex_json(a) -> Any:
    """A real or complex array as JSON-ready lists (complex: ``{'real', 'imag'}``)."""
    a = np.asarray(a)
    if np.iscomplexobj(a):
        return {"real": a.real.tolist(), "imag": a.imag.tolist()}
    return a.tolist()


@dataclass(frozen=True, eq=False)
class FrequencyDomainResult:
    """Estimates of a frequency-domain output-error fit.

    Attributes
    ----------
    names : tuple of str
        Estimated parameters.
    estimates, std : ndarray, shape (np,)
        Estimates and Cramér–Rao standard deviations ``sqrt(diag(M^-1))``.
    covariance, correlation : ndarray, shape (np, np)
    residual_covariance : ndarray of complex, shape (ny, ny)
        :math:`R = \\frac1N\\sum_k v_k v_k^H` over the N frequency points.
    frequency : ndarray, shape (nf,)
        Analysis frequencies [Hz] (repeated per maneuver in the series below).
    measured, fitted : ndarray of complex, shape (N, ny)
        Fourier transforms of the measured and model outputs.
    outputs, inputs : tuple of str
    cost_history : ndarray
        :math:`\\tfrac12\\sum_k v_k^H R^{-1} v_k` after every iteration and R update.
    iterations : int
    status : Status
    message : str
    method : str
    options : mapping
    """

    names: tuple[str, ...]
    estimates: np.ndarray
    std: np.ndarray
    covariance: np.ndarray
    correlation: np.ndarray
    residual_covariance: np.ndarray
    frequency: np.ndarray
    measured: np.ndarray
    fitted: np.ndarray
    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    cost_history: np.ndarray
    iterations: int
    status: Status
    message: str = ""
    method: str = "fd_output_error"
    options: Mapping[str, Any] = field(default_factory=dict)

    _ARRAYS = ("estimates", "std", "covariance", "correlation", "residual_covariance",
               "frequency", "measured", "fitted", "cost_history")

    def __post_init__(self):
        for name in self._ARRAYS:
            object.__setattr__(self, name, frozen_array(getattr(self, name)))
        for name in ("names", "outputs", "inputs"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        object.__setattr__(self, "options", dict(self.options))

    @property
    def converged(self) -> bool:
        return self.status is Status.CONVERGED

    @property
    def residuals(self) -> np.ndarray:
        """Measured minus model output transforms, shape (N, ny)."""
        return self.measured - self.fitted

    def __getitem__(self, name: str) -> float:
        try:
            return float(self.estimates[self.names.index(name)])
        except ValueError:
            raise EstimationError(
                f"no parameter {name!r}; parameters are {', '.join(self.names)}") from None

    def summary(self) -> str:
        """Table of name, value, Cramér–Rao std and std %; then the fit."""
        head = f"{'name':<18}{'value':>14}{'std':>12}{'std %':>9}"
        lines = [f"{self.method}: {len(self.names)} parameters, {self.frequency.size} "
                 f"frequencies {self.frequency.min():g}-{self.frequency.max():g} Hz, "
                 f"{self.status.value} after {self.iterations} iterations", head,
                 "-" * len(head)]
        for k, name in enumerate(self.names):
            val, sd = self.estimates[k], self.std[k]
            pct = 100.0 * sd / abs(val) if val != 0 else np.inf
            lines.append(f"{name:<18}{val:>14.6g}{sd:>12.4g}{pct:>9.2f}")
        lines.append("-" * len(head))
        rms = np.sqrt(np.real(np.diag(self.residual_covariance)))
        lines.append("rms residual per output: " + ", ".join(
            f"{o} {r:.4g}" for o, r in zip(self.outputs, rms, strict=True)))
        if self.message:
            lines.append(self.message)
        return "\n".join(lines)

    def to_dict(self, *, include_series: bool = True) -> dict[str, Any]:
        """JSON-ready dictionary (complex arrays as ``{'real': ..., 'imag': ...}``)."""
        out: dict[str, Any] = {"kind": "FrequencyDomainResult", "names": list(self.names),
                               "outputs": list(self.outputs), "inputs": list(self.inputs)}
        for name in self._ARRAYS:
            if name in ("measured", "fitted") and not include_series:
                continue
            out[name] = complex_json(getattr(self, name))
        out.update(iterations=self.iterations, status=self.status.name, message=self.message,
                   method=self.method, options=jsonable(self.options))
        return out

    def to_json(self, **kwargs) -> str:
        return json.dumps(self.to_dict(**kwargs))
