"""State-space matrices A(θ), B(θ), C(θ), D(θ) of a model as one JAX function of θ.

A :class:`~aerosid.models.LinearModel` gives its parameterised matrices
directly; any other :class:`~aerosid.models.Model` is linearised exactly
(``jax.jacfwd`` through :func:`aerosid.analysis.linearise`'s compiled Jacobians)
about an operating point ``(x0, u0)`` at every θ, so its derivatives with
respect to θ are exact as well.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from aerosid.errors import EstimationError, OptionError
from aerosid.models.model import Model


def free_names(model: Model, free: Sequence[str] | None, where: str) -> tuple[str, ...]:
    """The estimated parameters (default all of the model's), validated."""
    if not isinstance(model, Model):
        raise OptionError(f"{where}: model must be an aerosid Model or LinearModel")
    names = tuple(model.parameters) if free is None else tuple(free)
    unknown = [n for n in names if n not in model.parameters]
    if unknown:
        raise EstimationError(f"{where}: free parameter(s) {unknown} are not parameters of "
                              f"{model.name!r} ({', '.join(model.parameters)})")
    if not names:
        raise EstimationError(f"{where}: no free parameters")
    return names


def _operating_point(values, names, what, where) -> np.ndarray:
    if values is None:
        return np.zeros(len(names))
    if isinstance(values, Mapping):
        missing = [n for n in names if n not in values]
        if missing:
            raise OptionError(f"{where}: {what} lacks {missing}")
        return np.array([float(values[n]) for n in names])
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if v.size != len(names):
        raise OptionError(f"{where}: {what} needs {len(names)} values ({list(names)})")
    return v


def start_values(model: Model, parameters, where: str) -> dict[str, float]:
    """The model's parameter values updated with ``parameters`` (validated)."""
    values = dict(model.parameters)
    if parameters is not None:
        unknown = sorted(set(parameters) - set(values))
        if unknown:
            raise EstimationError(f"{where}: parameters {unknown} are not parameters of "
                                  f"{model.name!r}")
        values.update({k: float(v) for k, v in parameters.items()})
    return values


def matrices_function(model: Model, names: Sequence[str], *, x0=None, u0=None,
                      where: str, values: Mapping[str, float] | None = None) -> Callable:
    """``theta (np,) -> (A, B, C, D)`` in JAX; the other parameters at ``values``."""
    from aerosid.models._jax import jnp  # JAX: only for the state-space estimators
    from aerosid.models.linear import LinearModel

    fixed = dict(model.parameters if values is None else values)
    if isinstance(model, LinearModel):
        if x0 is not None or u0 is not None:
            raise OptionError(f"{where}: x0/u0 apply to nonlinear models, not to a LinearModel")
        build = model.spec["matrices"]
    else:
        from aerosid.analysis.trim import _jacobians

        x = jnp.asarray(_operating_point(x0, model.states, "x0", where))
        u = jnp.asarray(_operating_point(u0, model.inputs, "u0", where))
        jac = _jacobians(model)

        def build(p):
            return jac(x, u, p, 0.0)[:4]

    def matrices(theta):
        p = dict(fixed)
        p.update({n: theta[k] for k, n in enumerate(names)})
        return tuple(jnp.asarray(m, dtype=jnp.float64) for m in build(p))

    return matrices
