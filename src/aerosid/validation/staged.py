"""Error bounds of a staged (sequential) estimation.

In a staged output error each stage estimates a subset :math:`\\theta_f` of the
parameters with the others :math:`\\theta_h` held at the values earlier stages
estimated. Its Cramér–Rao bounds :math:`M_{ff}^{-1}` are *conditional*: they
assume the held values are exact, and are too optimistic when they are not.
To first order the stage's estimate moves with the held values as

.. math::

    \\hat\\theta_f(\\theta_h) \\approx \\hat\\theta_f
        + S\\,(\\theta_h - \\hat\\theta_h), \\qquad
    S = \\frac{\\partial\\hat\\theta_f}{\\partial\\theta_h} = -M_{ff}^{-1} M_{fh},

with the blocks of the information matrix
:math:`M = \\sum_i J_i^T R^{-1} J_i` of the output sensitivities :math:`J_i`
to :math:`(\\theta_f, \\theta_h)` at the estimate (:func:`held_sensitivity`).
With the stage's measurement noise independent of the held estimates (it fits
other outputs or other records than the stages that estimated them) the joint
covariance of all estimates so far is updated as

.. math::

    \\Sigma_{ff} \\leftarrow M_{ff}^{-1} + S\\,\\Sigma_{hh}S^T, \\qquad
    \\Sigma_{f\\cdot} \\leftarrow S\\,\\Sigma_{h\\cdot}

(:meth:`StagedCovariance.update`); a stage that re-estimates parameters
replaces their rows. Parameters held at start values that no stage has
estimated carry no statistical uncertainty and are not propagated. Where a
stage fits the same output as the stage that estimated a held value, the
neglected noise correlation makes the update approximate.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from aerosid.errors import EstimationError
from aerosid.validation.bounds import estimate_problem, information_matrix

__all__ = ["StagedCovariance", "held_sensitivity", "staged_bounds"]


def held_sensitivity(result, model, data, held: Sequence[str], *,
                     values: Mapping[str, float] | None = None, **settings) -> np.ndarray:
    """:math:`S = \\partial\\hat\\theta_f / \\partial\\theta_h` of an output-error stage.

    Parameters
    ----------
    result : EstimationResult
        The stage's estimate (free parameters :math:`\\theta_f`, residual covariance R).
    model : Model
        The stage's model.
    data : FlightData or list of FlightData
        The stage's identification data.
    held : sequence of str
        Model parameters held in the stage whose sensitivity is wanted.
    values : mapping, optional
        The values the held parameters had in the stage (default: the model's).
    **settings
        The stage's problem settings (:func:`aerosid.validation.sensitivities`);
        ``held`` are taken out of ``fixed``.

    Returns
    -------
    ndarray, shape (n_free, n_held)
        Rows in the order of ``result.free_names``, columns in that of ``held``.

    Notes
    -----
    The blocks :math:`M_{ff}`, :math:`M_{fh}` are exact (forward-mode output
    sensitivities, :func:`aerosid.validation.bounds.information_matrix`), from the
    stage's own compiled moments pass: the held parameters are taken a group at a time
    with the free ones, each group as large as the pass serves without compiling again
    (:data:`aerosid.models.simulate.FREE_BUCKET` entries in all; one group when the
    free set alone is larger). Held parameters that no output can reach
    (:attr:`aerosid.models.simulate.Simulator.inert_parameters`) have zero sensitivity
    and take no pass.
    """
    return _held_passes(result, model, data, held, values, settings, free_columns=False)[0]


def staged_bounds(result, model, data, held: Sequence[str], *,
                  values: Mapping[str, float] | None = None, max_lag: int | None = None,
                  lag_symmetry: str = "transpose", **settings):
    """:func:`held_sensitivity` and the stage's coloured-residual bounds
    (:func:`aerosid.validation.corrected_bounds`) from the same passes at the estimate.

    Parameters
    ----------
    result, model, data, held, values, **settings
        As for :func:`held_sensitivity`.
    max_lag, lag_symmetry
        See :func:`aerosid.validation.bounds.colored_residual_covariance`.

    Returns
    -------
    S : ndarray, shape (n_free, n_held)
        :func:`held_sensitivity`.
    bounds : CorrectedBounds
        :func:`aerosid.validation.corrected_bounds` of the stage.

    Notes
    -----
    The bounds need the output sensitivities to the free parameters at the estimate,
    which the first group's pass of :func:`held_sensitivity` forms with the held
    parameters' (the moments pass hands them out,
    :func:`aerosid.validation.bounds.information_and_sensitivities`): they are taken
    from it, so that the bounds take no pass of their own (the stage's own pass only
    where no held parameter reaches an output). The pass serves the free set and each
    group with one kernel, the free columns formed as in the stage's own pass: the
    numbers are those of the two functions called apart.
    """
    from aerosid.validation.bounds import bounds_from_sensitivities

    S, stage, pairs = _held_passes(result, model, data, held, values, settings,
                                   free_columns=True)
    problem, names, theta = stage
    if pairs is None:
        pairs = problem.sensitivities(theta)
    residuals = [m.measured - y for m, (y, _) in zip(problem.maneuvers, pairs, strict=True)]
    bounds = bounds_from_sensitivities(result, names, [J for _, J in pairs], residuals,
                                       max_lag=max_lag, lag_symmetry=lag_symmetry)
    return S, bounds


def _held_passes(result, model, data, held, values, settings, *, free_columns: bool):
    """(S, stage, pairs) of :func:`held_sensitivity`: ``stage`` the stage's own problem,
    free parameters and their values (:func:`aerosid.validation.bounds.estimate_problem`);
    with ``free_columns`` ``pairs`` the outputs and the sensitivities to those free
    parameters (in ``stage``'s order) of every maneuver from the first group's pass (None
    where there is none)."""
    from aerosid.models.simulate import FREE_BUCKET
    from aerosid.validation.bounds import information_and_sensitivities

    held = tuple(held)
    free = tuple(result.free_names)
    unknown = sorted(set(held) - set(model.parameter_names))
    if unknown or set(held) & set(free):
        raise EstimationError(f"held_sensitivity: {unknown or sorted(set(held) & set(free))} "
                              "are not held parameters of the model")
    S = np.zeros((len(free), len(held)))
    point = {**dict(model.parameters), **dict(values or {}), **result.values}
    settings = dict(settings)
    fixed = set(settings.pop("fixed", ()))

    def problem(names: tuple[str, ...]):
        at = SimpleNamespace(values=point, free_names=free + names)
        rest = {*fixed, *model.parameter_names} - set(at.free_names)
        return estimate_problem(at, model, data, fixed=sorted(rest), **settings)

    if not held:
        return S, (problem(()) if free_columns else None), None
    stage = problem(())
    reach = [h for h in held if h not in stage[0].simulator.inert_parameters]
    taken = max(len(m.positions) for m in stage[0].maneuvers)  # entries of one maneuver's pass
    size = FREE_BUCKET - taken if taken < FREE_BUCKET else max(1, len(reach))
    pairs = None
    for k in range(0, len(reach), size):
        group = tuple(reach[k:k + size])
        joint, order, theta = problem(group)
        f = [order.index(n) for n in free]
        h = [order.index(n) for n in group]
        if free_columns and pairs is None:
            M, joint_pairs = information_and_sensitivities(joint, theta, result.R)
            # the stage's columns, contiguous as its own pass's (the bounds' sums, which
            # take another path for a strided array, then round alike)
            columns = [order.index(n) for n in stage[1]]
            pairs = [(y, np.ascontiguousarray(J[..., columns])) for y, J in joint_pairs]
        else:
            M = information_matrix(joint, theta, result.R)
        S[:, [held.index(n) for n in group]] = -np.linalg.solve(M[np.ix_(f, f)], M[np.ix_(f, h)])
    return S, stage, pairs


@dataclass(frozen=True)
class StagedCovariance:
    """Joint covariance of the estimates of a staged estimation so far.

    Attributes
    ----------
    names : tuple of str
        Parameters estimated by some stage, in the order they first were.
    matrix : ndarray, shape (n, n)
    """

    names: tuple[str, ...] = ()
    matrix: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    def update(self, free: Sequence[str], covariance, held: Sequence[str] = (),
               sensitivity=None) -> StagedCovariance:
        """The covariance after a stage (see the module notes).

        Parameters
        ----------
        free : sequence of str
            The stage's free parameters.
        covariance : array_like, shape (n_free, n_free)
            The stage's (conditional) Cramér–Rao covariance.
        held : sequence of str
            Held parameters with sensitivities; those not estimated before are ignored.
        sensitivity : array_like, shape (n_free, n_held), optional
            :func:`held_sensitivity` (default: zero).
        """
        free, held = tuple(free), tuple(held)
        C = np.asarray(covariance, dtype=float)
        S = np.zeros((len(free), len(held))) if sensitivity is None else \
            np.asarray(sensitivity, dtype=float)
        if C.shape != (len(free), len(free)) or S.shape != (len(free), len(held)):
            raise EstimationError(f"StagedCovariance.update: covariance {C.shape} and "
                                  f"sensitivity {S.shape} do not fit {len(free)} free and "
                                  f"{len(held)} held parameters")
        names = self.names + tuple(n for n in free if n not in self.names)
        n = len(names)
        sigma = np.zeros((n, n))
        k = len(self.names)
        sigma[:k, :k] = self.matrix
        known = [j for j, h in enumerate(held) if h in self.names and h not in free]
        hi = [names.index(held[j]) for j in known]
        S = S[:, known]
        fi = [names.index(f) for f in free]
        rows = S @ sigma[hi, :]
        sigma[fi, :] = rows
        sigma[:, fi] = rows.T
        sigma[np.ix_(fi, fi)] = C + S @ sigma[np.ix_(hi, hi)] @ S.T
        return StagedCovariance(names, sigma)

    def std(self) -> dict[str, float]:
        """Standard deviation of each estimate."""
        d = np.sqrt(np.clip(np.diag(self.matrix), 0.0, None))
        return dict(zip(self.names, d.tolist(), strict=True))

    def summary(self) -> str:
        return "\n".join(f"{n:12s} ± {s:.3e}" for n, s in self.std().items())

    def to_dict(self) -> dict:
        return {"names": list(self.names), "matrix": self.matrix.tolist()}
