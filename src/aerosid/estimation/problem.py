"""The estimation problem shared by output error and filter error.

:func:`build_problem` validates the front-door options once and turns a model,
one or more maneuvers and the parameter settings into a :class:`Problem`: the
list of all :class:`~aerosid.models.parameters.Parameter` objects (system
parameters, per-maneuver copies, initial states, output biases, time delays),
and for each maneuver the flat vector ``full`` of the simulator's
:class:`~aerosid.models.simulate.Layout` with the positions that are free and
the index of the free parameter each position takes its value from.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from aerosid.data import FlightData
from aerosid.errors import ChannelError, EstimationError
from aerosid.models.parameters import Parameter

if TYPE_CHECKING:
    from aerosid.models.simulate import Layout

__all__ = ["FreeParameters", "ManeuverSetup", "Problem", "build_problem", "initial_state_values"]


@dataclass(frozen=True, eq=False)
class ManeuverSetup:
    """One maneuver as the estimator sees it."""

    time: np.ndarray  #: (N,) [s]
    inputs: np.ndarray  #: (N, n_inputs), model input order
    measured: np.ndarray  #: (N, n_outputs), model output order
    full: np.ndarray  #: (layout.size,) values of fixed entries (free ones overwritten)
    positions: tuple[int, ...]  #: indices of free entries in ``full``
    theta_index: np.ndarray  #: for each position, index into the free-parameter vector
    source: str = ""


class FreeParameters:
    """Views of the free entries of ``self.parameters`` (shared by the problem classes)."""

    parameters: tuple[Parameter, ...]

    @property
    def free(self) -> tuple[Parameter, ...]:
        return tuple(p for p in self.parameters if p.free)

    @property
    def theta0(self) -> np.ndarray:
        """Start values of the free parameters."""
        return np.array([p.value for p in self.free], dtype=np.float64)

    @property
    def lower(self) -> np.ndarray:
        return np.array([p.lower for p in self.free])

    @property
    def upper(self) -> np.ndarray:
        return np.array([p.upper for p in self.free])

    def with_values(self, theta) -> tuple[Parameter, ...]:
        """All parameters with the free ones set to ``theta``."""
        it = iter(np.asarray(theta, dtype=float).tolist())
        return tuple(p.with_value(next(it)) if p.free else p for p in self.parameters)


@dataclass(frozen=True, eq=False)
class Problem(FreeParameters):
    """Model, simulator, parameters and maneuvers of one estimation."""

    model: object
    layout: Layout
    parameters: tuple[Parameter, ...]
    maneuvers: tuple[ManeuverSetup, ...]
    simulator: object
    input_channels: tuple[str, ...]
    output_channels: tuple[str, ...]

    @property
    def n_samples(self) -> int:
        return int(sum(m.time.size for m in self.maneuvers))

    def full_vector(self, m: ManeuverSetup, theta) -> np.ndarray:
        """The simulator's parameter vector of maneuver ``m`` at ``theta`` (host-side numpy)."""
        full = m.full.copy()
        full[list(m.positions)] = np.asarray(theta)[m.theta_index]
        return full

    def simulate(self, theta) -> list[np.ndarray]:
        """Model outputs of every maneuver at ``theta`` (free-parameter vector)."""
        sim = self.simulator
        return [np.asarray(sim.outputs(self.full_vector(m, theta), m.time, m.inputs, m.measured))
                for m in self.maneuvers]

    def _equal_length_groups(self) -> list[list[int]]:
        """Indices of the maneuvers that one vectorised pass can simulate together
        (same length and the same free entries), in first-seen order."""
        groups: dict[tuple, list[int]] = {}
        for k, m in enumerate(self.maneuvers):
            groups.setdefault((m.time.size, m.positions), []).append(k)
        return list(groups.values())

    @cached_property
    def _stacked_groups(self) -> list[tuple[list[int], tuple]]:
        """Each group of :meth:`_equal_length_groups` with its maneuvers' arrays stacked
        (free-parameter index, full, time, inputs, measured), put on the simulator's
        device once."""
        out = []
        for group in self._equal_length_groups():
            ms = [self.maneuvers[k] for k in group]
            out.append((group, self.simulator.on_device(*(np.stack(a) for a in zip(
                *((m.theta_index, m.full, m.time, m.inputs, m.measured) for m in ms),
                strict=True)))))
        return out

    def output_moments(self, theta):
        """Outputs and the per-output moments ``(JᵀJ)_i``, ``(Jᵀe)_i`` over all maneuvers.

        Maneuvers of equal length (with the same free entries) are simulated
        together in one vectorised pass that also sums their moments
        (:meth:`Simulator.output_moments_batch`).
        """
        return self._moments(theta, sensitivities=False)[:3]

    def sensitivities(self, theta) -> list[tuple[np.ndarray, np.ndarray]]:
        """Outputs ``y`` (N, ny) and exact sensitivities ``dy/dθ`` (N, ny, n_free) of every
        maneuver at ``theta`` (:meth:`moments_and_sensitivities`)."""
        ys, _, _, S = self.moments_and_sensitivities(theta)
        return list(zip(ys, S, strict=True))

    def moments_and_sensitivities(self, theta):
        """:meth:`output_moments` and each maneuver's exact ``dy/dθ`` (N, ny, n_free), from
        one pass.

        The sensitivities come from the moments pass itself (the same groups, the kernel
        the estimate compiled: :meth:`Simulator.sensitivities_batch`), so that the
        coloured-residual correction and the held-value sensitivities of a staged estimate
        compile no pass of their own and share one.

        Returns
        -------
        ys : list of ndarray, each (N_k, ny)
        JtJ : ndarray, shape (ny, n_free, n_free)
        Jte : ndarray, shape (ny, n_free)
        S : list of ndarray, each (N_k, ny, n_free)
        """
        return self._moments(theta, sensitivities=True)

    def _moments(self, theta, *, sensitivities: bool):
        """(ys, JtJ, Jte, S): S the list of each maneuver's sensitivities where asked for
        (else None)."""
        n, ny = len(self.free), len(self.model.outputs)
        JtJ, Jte = np.zeros((ny, n, n)), np.zeros((ny, n))
        ys: list = [None] * len(self.maneuvers)
        S = [np.zeros((m.time.size, ny, n)) for m in self.maneuvers] if sensitivities else None
        theta = np.asarray(theta, dtype=np.float64)
        sim = self.simulator
        for group, (index, full, t, u, z) in self._stacked_groups:
            positions = self.maneuvers[group[0]].positions
            if not positions:
                for k in group:
                    m = self.maneuvers[k]
                    ys[k] = np.asarray(sim.outputs(m.full, m.time, m.inputs, m.measured))
                continue
            if sensitivities:
                y, J, A, b = sim.sensitivities_batch(theta, index, full, t, u, z, positions)
            else:
                y, A, b = sim.output_moments_batch(theta, index, full, t, u, z, positions)
            JtJ += A
            Jte += b
            for j, k in enumerate(group):
                ys[k] = y[j]
                if S is not None:
                    index_k = self.maneuvers[k].theta_index
                    np.add.at(S[k], (slice(None), slice(None), index_k), J[j])
        return ys, JtJ, Jte, S

    def information(self, theta, weight, *, sensitivities: str = "exact"):
        """Outputs, information matrix Σ Jᵀ W J and gradient Σ Jᵀ W e over all maneuvers.

        ``sensitivities='fd'`` uses central finite differences instead of the exact
        forward-mode derivatives (for comparison with the peers only).
        """
        n = len(self.free)
        M, g, ys = np.zeros((n, n)), np.zeros(n), []
        theta = np.asarray(theta)
        for m in self.maneuvers:
            if not m.positions:
                ys.append(np.asarray(self.simulator.outputs(m.full, m.time, m.inputs, m.measured)))
                continue
            sub = theta[m.theta_index]
            if sensitivities == "exact":
                y, Mk, gk = self.simulator.information(sub, m.full, m.time, m.inputs,
                                                       m.measured, weight, m.positions)
            else:
                y, J = self.simulator.jacobian(sub, m.full, m.time, m.inputs, m.measured,
                                               m.positions, method="fd")
                y, J = np.asarray(y), np.asarray(J)
                WJ = np.einsum("ij,nja->nia", weight, J)
                Mk = np.einsum("nia,nib->ab", J, WJ)
                gk = np.einsum("nia,ni->a", WJ, m.measured - y)
            ix = m.theta_index
            np.add.at(M, (ix[:, None], ix[None, :]), np.asarray(Mk))
            np.add.at(g, ix, np.asarray(gk))
            ys.append(np.asarray(y))
        return ys, M, g


def _as_list(data) -> list[FlightData]:
    items = [data] if isinstance(data, FlightData) else list(data)
    if not items or not all(isinstance(d, FlightData) for d in items):
        raise EstimationError("data must be a FlightData or a non-empty list of FlightData")
    return items


def _channel_map(names: Sequence[str], mapping, kind: str) -> tuple[str, ...]:
    mapping = dict(mapping or {})
    unknown = set(mapping) - set(names)
    if unknown:
        raise EstimationError(f"{kind} map names unknown model {kind}: {sorted(unknown)}")
    return tuple(mapping.get(n, n) for n in names)


def _columns(d: FlightData, channels: Sequence[str], kind: str, k: int) -> np.ndarray:
    missing = [c for c in channels if c not in d]
    if missing:
        src = d.metadata.get("source", f"maneuver {k + 1}")
        raise ChannelError(
            f"{src}: {kind} channel(s) {missing} not in the data (channels: {', '.join(d.names)}); "
            f"map model {kind} to data channels with the '{kind}' option"
        )
    if not channels:
        return np.zeros((d.n_samples, 0))
    values = d.matrix(list(channels))
    bad = ~np.isfinite(values)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        src = d.metadata.get("source", f"maneuver {k + 1}")
        raise ChannelError(
            f"{src}: {kind} channel {channels[col]!r} has {int(bad[:, col].sum())} non-finite "
            f"value(s), first at t = {d.time[row]:g} s; fill or cut the gap before estimating"
        )
    return values


def initial_state_values(x0, model, d: FlightData, out_channels, k: int) -> np.ndarray:
    """Initial state of maneuver ``k`` from 'measured', values, a dict, or a per-maneuver list.

    Given values and measured ones may be mixed per state: a dict
    ``{"V": 106.0, "alpha": "measured", "q": "q_filtered"}`` or a list
    ``[106.0, "measured", ...]`` in state order. ``"measured"`` (and a state left
    out of a dict) takes the first sample of the output, else the channel, named
    like the state; another string names the channel whose first sample is used.
    """
    states = model.states
    if isinstance(x0, list | tuple) and x0 and isinstance(x0[0], list | tuple | dict | np.ndarray):
        x0 = x0[k] if k < len(x0) else x0[-1]
    if isinstance(x0, str):
        if x0 != "measured":
            raise EstimationError(f"x0 must be 'measured', values or a dict, got {x0!r}")
        x0 = {}
    if isinstance(x0, list | tuple) and any(isinstance(v, str) for v in x0):
        if len(x0) != len(states):
            raise EstimationError(f"x0 has {len(x0)} entries, the model has {len(states)} "
                                  f"states {list(states)}")
        x0 = dict(zip(states, x0, strict=True))
    if isinstance(x0, Mapping):
        unknown = sorted(set(x0) - set(states))
        if unknown:
            raise EstimationError(f"x0 names unknown state(s) {unknown}; the states are "
                                  f"{list(states)}")
        vals = []
        for s in states:
            v = x0.get(s, "measured")
            if not isinstance(v, str):
                vals.append(float(v))
                continue
            if v == "measured":
                v = out_channels[model.outputs.index(s)] if s in model.outputs else s
            if v not in d:
                raise EstimationError(
                    f"x0 of state {s!r} cannot be taken from the data (no channel {v!r}); "
                    "give it a value in x0"
                )
            vals.append(float(d[v][0]))
        return np.array(vals)
    arr = np.asarray(x0, dtype=float).reshape(-1)
    if arr.size != len(states):
        raise EstimationError(f"x0 has {arr.size} values, the model has {len(states)} states")
    return arr


def _suffix(k: int, n: int) -> str:
    return f"@m{k + 1}" if n > 1 else ""


def build_problem(
    model,
    data,
    *,
    inputs=None,
    outputs=None,
    parameters=None,
    fixed: Sequence[str] = (),
    bounds=None,
    x0="measured",
    x0_free: bool | Sequence[str] = False,
    per_maneuver: Sequence[str] = (),
    output_bias: Sequence[str] = (),
    input_delay=None,
    output_delay=None,
    integrator: str = "rk4",
    stabilization=None,
    stabilization_convention: str = "aerosid",
    delay_convention: str = "interpolate",
) -> Problem:
    """Validate the estimation settings and assemble a :class:`Problem`.

    See :func:`aerosid.output_error` for the meaning of each argument. Every
    maneuver must have a uniform step (:meth:`~aerosid.data.FlightData.check_uniform`:
    no gap over 1.5 median steps, no jitter over 0.1 %), else
    :class:`~aerosid.errors.SamplingError` names the file, the time and the size.
    """
    from aerosid.models.simulate import Layout, get_simulator  # JAX: only once a problem is built

    items = _as_list(data)
    for d in items:  # every integrator steps on the sample grid: never over a gap or jitter
        d.check_uniform()
    n_m = len(items)
    names = model.parameter_names
    start = dict(model.parameters)
    parameters = dict(parameters or {})
    delays = {f"delay_{n}" for n in (*dict(input_delay or {}), *dict(output_delay or {}))}
    for label, group in (("parameters", parameters), ("fixed", fixed), ("bounds", bounds or {}),
                         ("per_maneuver", per_maneuver)):
        unknown = sorted(set(group) - set(names) - (delays if label == "fixed" else set()))
        if unknown:
            raise EstimationError(f"{label} names unknown model parameter(s) {unknown}; "
                                  f"the model has {list(names)}")
    start.update({k: float(v) for k, v in parameters.items()})
    bounds = {k: (float(lo) if lo is not None else -math.inf,
                  float(hi) if hi is not None else math.inf)
              for k, (lo, hi) in dict(bounds or {}).items()}
    x0_free = set(model.states if x0_free is True else (x0_free or ()))
    for label, group, pool in (("x0_free", x0_free, model.states),
                               ("output_bias", output_bias, model.outputs),
                               ("input_delay", input_delay or {}, model.inputs),
                               ("output_delay", output_delay or {}, model.outputs)):
        unknown = sorted(set(group) - set(pool))
        if unknown:
            raise EstimationError(f"{label} names unknown model name(s) {unknown} (choose from "
                                  f"{list(pool)})")
    in_delay, out_delay = dict(input_delay or {}), dict(output_delay or {})
    layout = Layout(names, model.states, model.outputs, tuple(in_delay), tuple(out_delay))
    in_ch = _channel_map(model.inputs, inputs, "inputs")
    out_ch = _channel_map(model.outputs, outputs, "outputs")

    params: list[Parameter] = []
    index: dict[str, int] = {}

    def add(p: Parameter) -> int:
        index[p.name] = len(params)
        params.append(p)
        return index[p.name]

    shared = {}
    for n in names:
        if n in per_maneuver:
            continue
        lo, hi = bounds.get(n, (-math.inf, math.inf))
        shared[n] = add(Parameter(n, start[n], n not in fixed, lo, hi, "system",
                                  unit=model.unit(n)))
    for n, v in (*in_delay.items(), *out_delay.items()):
        shared[f"delay_{n}"] = add(Parameter(f"delay_{n}", float(v), f"delay_{n}" not in fixed,
                                             role="delay", unit="s"))

    entry_maps, x0s = [], []
    for k, d in enumerate(items):
        sfx = _suffix(k, n_m)
        emap = {}
        for n in per_maneuver:
            lo, hi = bounds.get(n, (-math.inf, math.inf))
            emap[n] = add(Parameter(n + sfx, start[n], n not in fixed, lo, hi, "system", k,
                                    model.unit(n)))
        x0k = initial_state_values(x0, model, d, out_ch, k)
        x0s.append(x0k)
        for s, v in zip(model.states, x0k, strict=True):
            emap[f"x0_{s}"] = add(Parameter(f"x0_{s}{sfx}", float(v), s in x0_free,
                                            role="initial_state", maneuver=k,
                                            unit=model.unit(s)))
        for o in output_bias:
            emap[f"bias_{o}"] = add(Parameter(f"bias_{o}{sfx}", 0.0, True, role="output_bias",
                                              maneuver=k, unit=model.unit(o)))
        entry_maps.append(emap)

    free_pos = {}
    for i, p in enumerate(params):
        if p.free:
            free_pos[i] = len(free_pos)
    setups = []
    for k, d in enumerate(items):
        full = np.zeros(layout.size)
        positions, tidx = [], []
        for e, ename in enumerate(layout.names):
            pi = entry_maps[k].get(ename, shared.get(ename))
            if pi is None:  # a constant entry (zero output bias)
                continue
            full[e] = params[pi].value
            if params[pi].free:
                positions.append(e)
                tidx.append(free_pos[pi])
        setups.append(ManeuverSetup(
            time=d.time, inputs=_columns(d, in_ch, "inputs", k),
            measured=_columns(d, out_ch, "outputs", k), full=full, positions=tuple(positions),
            theta_index=np.array(tidx, dtype=np.int64),
            source=str(d.metadata.get("source", f"maneuver {k + 1}"))))
    sim = get_simulator(model, layout, integrator=integrator, stabilization=stabilization,
                        stabilization_convention=stabilization_convention,
                        delay_convention=delay_convention)
    if not any(p.free for p in params):
        raise EstimationError("no free parameters: everything is fixed")
    return Problem(model, layout, tuple(params), tuple(setups), sim, in_ch, out_ch)
