"""Modal analysis of linear state-space models: eigenvalues, modes, eigenvectors, root loci.

For :math:`\\dot x = A x + B u` the eigen-decomposition :math:`A = S \\Lambda S^{-1}`
gives the modal form (airship study eq. 3.29)

.. math:: \\dot\\xi = \\Lambda\\,\\xi + S^{-1} B\\, u, \\qquad x = S\\,\\xi .

Each real eigenvalue :math:`\\lambda` is an aperiodic mode with time constant
:math:`\\tau = -1/\\lambda`; each complex pair :math:`\\lambda = \\sigma \\pm i\\omega_d`
an oscillation with natural frequency :math:`\\omega_n = |\\lambda|`, damping ratio
:math:`\\zeta = -\\sigma/\\omega_n`, period :math:`P = 2\\pi/\\omega_d` and time
constant :math:`-1/\\sigma`. Because eigenvectors depend on the units of the
states, the analysis is done on a scaled system :math:`\\tilde x = D x`
(:math:`\\tilde A = D A D^{-1}`, :math:`\\tilde B = D B E^{-1}`) with the user's
units, e.g. velocities in m/s, rates in °/s and angles in ° as in the airship
study; eigenvectors are then shown as magnitude (largest component = 1) and phase
relative to that component (eigenvector or "phasor" diagrams). The rows of the
modal control matrix :math:`S^{-1}\\tilde B` show which input excites which mode.

Modes are named by small classifier objects (a registry, not an if-chain) for
aircraft (short period, phugoid; roll, spiral, Dutch roll) and airships (surge,
heave/pitch subsidence, longitudinal pendulum; sideslip subsidence, yaw
subsidence, roll pendulum), using the eigenvalue ordering and the state shares
of the scaled eigenvectors.

References
----------
Airship study, sect. 3.3 (modal analysis of the Lotte airship, figs. 3.3-3.6).
Etkin, B., Reid, L. D., *Dynamics of Flight*, 3rd ed., Wiley 1996, ch. 6-7.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from aerosid.errors import ModelError
from aerosid.units import from_si

__all__ = [
    "CLASSIFIERS",
    "Mode",
    "ModalAnalysis",
    "ModeClassifier",
    "RootLocus",
    "modal_analysis",
    "root_locus",
    "state_role",
]

# state name -> physical role; used by the classifiers (names the field uses)
_ROLES: dict[str, tuple[str, ...]] = {
    "u": ("u", "du", "v_tas", "vtas", "tas", "speed", "v_a", "va", "vt"),
    "w": ("w", "dw", "alpha", "alfa", "alf", "aoa"),
    "q": ("q", "dq"),
    "theta": ("theta", "the", "dtheta"),
    "v": ("v", "dv", "beta", "bet"),
    "p": ("p", "dp"),
    "r": ("r", "dr"),
    "phi": ("phi", "dphi"),
    "psi": ("psi", "dpsi"),
}


def state_role(name: str) -> str | None:
    """Physical role (``'u'``, ``'w'``, ``'q'``, ``'theta'``, ``'v'``, ``'p'``, ``'r'``,
    ``'phi'``, ``'psi'``) of a state name, or None. ``'V'`` (airspeed) maps to ``'u'``."""
    if name == "V":
        return "u"
    low = name.lower()
    for role, names in _ROLES.items():
        if low in names:
            return role
    return None


# ---------------------------------------------------------------------------- results
@dataclass(frozen=True)
class Mode:
    """One mode: a real eigenvalue or a complex-conjugate pair (represented by Im > 0).

    Attributes
    ----------
    name : str
        Mode name (``'short period'``, ``'longitudinal pendulum'``) or ``'mode k'``.
    eigenvalue : complex
        :math:`\\lambda` [1/s] (the one with positive imaginary part for a pair).
    omega_n : float
        Natural frequency :math:`|\\lambda|` [rad/s].
    zeta : float
        Damping ratio :math:`-\\mathrm{Re}\\lambda/|\\lambda|` (±1 for real modes).
    time_constant : float
        :math:`-1/\\mathrm{Re}\\lambda` [s] (negative: unstable; inf at zero).
    period : float
        :math:`2\\pi/|\\mathrm{Im}\\lambda|` [s] (inf for real modes).
    time_to_half : float
        Time to half (stable) or double (unstable) amplitude,
        :math:`\\ln 2/|\\mathrm{Re}\\lambda|` [s].
    eigenvector : ndarray of complex, shape (n,)
        Scaled eigenvector normalised so that its largest component is 1.
    magnitude : ndarray, shape (n,)
        :math:`|v_i|` of the normalised eigenvector (largest = 1).
    phase_deg : ndarray, shape (n,)
        Phase of each component relative to the largest [deg].
    index : int
        Column of the eigenvalue in :attr:`ModalAnalysis.eigenvalues`.
    """

    name: str
    eigenvalue: complex
    omega_n: float
    zeta: float
    time_constant: float
    period: float
    time_to_half: float
    eigenvector: np.ndarray = field(repr=False)
    magnitude: np.ndarray = field(repr=False)
    phase_deg: np.ndarray = field(repr=False)
    index: int = 0

    @property
    def is_oscillatory(self) -> bool:
        return self.eigenvalue.imag > 0

    @property
    def is_stable(self) -> bool:
        return self.eigenvalue.real < 0

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "eigenvalue": [self.eigenvalue.real, self.eigenvalue.imag],
            "omega_n": self.omega_n, "zeta": self.zeta,
            "time_constant": _json_float(self.time_constant),
            "period": _json_float(self.period),
            "time_to_half": _json_float(self.time_to_half),
            "magnitude": self.magnitude.tolist(), "phase_deg": self.phase_deg.tolist(),
        }


def _json_float(x: float):
    return x if math.isfinite(x) else None


@dataclass(frozen=True, eq=False)
class ModalAnalysis:
    """Result of :func:`modal_analysis`.

    Attributes
    ----------
    modes : tuple of Mode
        One per real eigenvalue or complex pair, fastest first.
    eigenvalues : ndarray of complex, shape (n,)
        All eigenvalues [1/s], in the order of the eigenvector columns.
    eigenvectors : ndarray of complex, shape (n, n)
        Columns of :math:`S` for the scaled system (each normalised to largest = 1).
    modal_control : ndarray of complex, shape (n, m) or None
        :math:`S^{-1}\\tilde B`, rows in the order of :attr:`eigenvalues`.
    states, inputs : tuple of str
        Names.
    state_scale, input_scale : ndarray
        Factors :math:`D`, :math:`E` from SI to the display units.
    state_units : tuple of str
        Display units of the states.
    vehicle : str or None
        Name of the classifier used.
    """

    modes: tuple[Mode, ...]
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    modal_control: np.ndarray | None
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    state_scale: np.ndarray
    input_scale: np.ndarray
    state_units: tuple[str, ...]
    vehicle: str | None

    def mode(self, name: str) -> Mode:
        """The mode called ``name``."""
        for m in self.modes:
            if m.name == name:
                return m
        raise ModelError(f"no mode named {name!r}; modes: {', '.join(m.name for m in self.modes)}")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.modes)

    @property
    def is_stable(self) -> bool:
        return bool(np.all(self.eigenvalues.real < 0))

    def control_of(self, mode: str) -> np.ndarray:
        """|row of S⁻¹B̃| for ``mode``: how strongly each input drives it, shape (m,)."""
        if self.modal_control is None:
            raise ModelError("modal control matrix needs B; pass B to modal_analysis")
        return np.abs(self.modal_control[self.mode(mode).index])

    def summary(self) -> str:
        """Modal table: name, eigenvalue, ωn, ζ, time constant, period, T½/T2."""
        head = (f"{'mode':<24} {'eigenvalue [1/s]':>22} {'wn [rad/s]':>10} {'zeta':>7} "
                f"{'tau [s]':>8} {'P [s]':>8} {'T1/2|T2 [s]':>11}")
        lines = [head, "-" * len(head)]
        for m in self.modes:
            lam = m.eigenvalue
            ev = f"{lam.real:.4g} ± {lam.imag:.4g}i" if m.is_oscillatory else f"{lam.real:.4g}"
            tag = "" if m.is_stable else " (unstable)"
            lines.append(
                f"{m.name + tag:<24} {ev:>22} {m.omega_n:10.4g} {m.zeta:7.3f} "
                f"{m.time_constant:8.3g} {m.period:8.3g} {m.time_to_half:11.3g}")
        lines.append("eigenvector magnitudes (largest = 1) in " +
                     ", ".join(f"{s} [{u}]" for s, u in zip(self.states, self.state_units,
                                                            strict=True)))
        for m in self.modes:
            comp = "  ".join(f"{s}:{a:.3f}∠{p:+.0f}°" for s, a, p in
                             zip(self.states, m.magnitude, m.phase_deg, strict=True))
            lines.append(f"  {m.name:<22} {comp}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        out = {
            "vehicle": self.vehicle, "states": list(self.states), "inputs": list(self.inputs),
            "state_units": list(self.state_units),
            "modes": [m.to_dict() for m in self.modes],
        }
        if self.modal_control is not None:
            out["modal_control_magnitude"] = {
                m.name: np.abs(self.modal_control[m.index]).tolist() for m in self.modes}
        return out


# ---------------------------------------------------------------------------- classifiers
@dataclass(frozen=True)
class _ModeInfo:
    lam: complex
    shares: Mapping[str, float]  # role -> largest normalised magnitude of that role


class ModeClassifier:
    """Names the modes of one kind of vehicle and subsystem; subclasses define :meth:`name`."""

    key: str = ""

    def name(self, modes: Sequence[_ModeInfo]) -> list[str | None]:  # pragma: no cover
        raise NotImplementedError


def _split(modes):
    osc = [i for i, m in enumerate(modes) if m.lam.imag > 0]
    real = [i for i, m in enumerate(modes) if m.lam.imag == 0]
    return osc, real


def _is_zero(lam: complex, scale: float) -> bool:
    return abs(lam) <= 1e-9 * max(scale, 1.0)


class AircraftLongitudinal(ModeClassifier):
    """Short period (fast) and phugoid (slow); aperiodic variants when a pair splits."""

    key = "aircraft_longitudinal"

    def name(self, modes):
        names: list[str | None] = [None] * len(modes)
        osc, real = _split(modes)
        osc.sort(key=lambda i: abs(modes[i].lam))
        if len(osc) >= 2:
            names[osc[-1]], names[osc[0]] = "short period", "phugoid"
        elif len(osc) == 1:
            i = osc[0]
            if not real:
                names[i] = "short period"
            else:
                mean_real = np.exp(np.mean([np.log(abs(modes[j].lam) + 1e-300) for j in real]))
                fast = abs(modes[i].lam) > mean_real
                names[i] = "short period" if fast else "phugoid"
                other = "phugoid (aperiodic)" if fast else "short period (aperiodic)"
                for j in real:
                    names[j] = other
        return names


class AircraftLateral(ModeClassifier):
    """Dutch roll (oscillatory), roll subsidence (fastest real), spiral (slowest real)."""

    key = "aircraft_lateral"

    def name(self, modes):
        names: list[str | None] = [None] * len(modes)
        osc, real = _split(modes)
        scale = max(abs(m.lam) for m in modes)
        for i in osc[:1]:
            names[i] = "dutch roll"
        zero = [j for j in real if _is_zero(modes[j].lam, scale)]
        for j in zero:
            names[j] = "heading"
        real = sorted((j for j in real if j not in zero), key=lambda j: abs(modes[j].lam))
        if len(real) >= 2:
            names[real[-1]], names[real[0]] = "roll", "spiral"
        elif len(real) == 1:
            names[real[0]] = "roll"
        return names


class AirshipLongitudinal(ModeClassifier):
    """Surge (real, u-dominated), heave/pitch subsidence (real), longitudinal pendulum (pair)."""

    key = "airship_longitudinal"

    def name(self, modes):
        names: list[str | None] = [None] * len(modes)
        osc, real = _split(modes)
        for i in osc[:1]:
            names[i] = "longitudinal pendulum"
        if len(real) >= 2 and any("u" in modes[j].shares for j in real):
            surge = max(real, key=lambda j: modes[j].shares.get("u", 0.0)
                        - max((v for k, v in modes[j].shares.items() if k != "u"), default=0.0))
            names[surge] = "surge"
            real = [j for j in real if j != surge]
        if real:
            heave = max(real, key=lambda j: abs(modes[j].lam))
            names[heave] = "heave/pitch subsidence"
        return names


class AirshipLateral(ModeClassifier):
    """Roll pendulum (pair), sideslip subsidence (v-dominated), yaw subsidence (r-dominated)."""

    key = "airship_lateral"

    def name(self, modes):
        names: list[str | None] = [None] * len(modes)
        osc, real = _split(modes)
        scale = max(abs(m.lam) for m in modes)
        for i in osc[:1]:
            names[i] = "roll pendulum"
        zero = [j for j in real if _is_zero(modes[j].lam, scale)]
        for j in zero:
            names[j] = "heading"
        real = [j for j in real if j not in zero]

        def v_over_r(j):
            s = modes[j].shares
            return s.get("v", 0.0) / max(s.get("r", 0.0), 1e-300)

        if len(real) >= 2:
            order = sorted(real, key=v_over_r)
            names[order[-1]], names[order[0]] = "sideslip subsidence", "yaw subsidence"
        elif len(real) == 1:
            names[real[0]] = "sideslip subsidence" if v_over_r(real[0]) >= 1 else "yaw subsidence"
        return names


CLASSIFIERS: dict[str, ModeClassifier] = {
    c.key: c for c in (AircraftLongitudinal(), AircraftLateral(), AirshipLongitudinal(),
                       AirshipLateral())
}
"""Registry of mode classifiers by key; ``'aircraft'`` / ``'airship'`` pick lon/lat by states."""


def _pick_classifier(vehicle, roles) -> ModeClassifier | None:
    if vehicle is None:
        return None
    if isinstance(vehicle, ModeClassifier):
        return vehicle
    if vehicle in CLASSIFIERS:
        return CLASSIFIERS[vehicle]
    if vehicle in ("aircraft", "airship"):
        lat = {"v", "p", "r", "phi"} & set(roles)
        lon = {"u", "w", "q", "theta"} & set(roles)
        if lat and lon:
            raise ModelError(
                f"vehicle={vehicle!r}: states mix longitudinal and lateral roles; split the model "
                "(aerosid.analysis.split_subsystems) or name the classifier, e.g. "
                f"'{vehicle}_longitudinal'")
        return CLASSIFIERS[f"{vehicle}_{'lateral' if lat else 'longitudinal'}"]
    raise ModelError(
        f"vehicle must be None, a ModeClassifier, 'aircraft', 'airship' or one of "
        f"{sorted(CLASSIFIERS)}, got {vehicle!r}")


# ---------------------------------------------------------------------------- front door
def _square(A, name="A") -> np.ndarray:
    a = np.asarray(A, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] < 1:
        raise ModelError(f"{name} must be a square matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ModelError(f"{name} has non-finite entries")
    return a


def _scales(spec, names, what) -> tuple[np.ndarray, tuple[str, ...]]:
    factors, units = [], []
    spec = dict(spec or {})
    unknown = set(spec) - set(names)
    if unknown:
        raise ModelError(f"{what} names unknown {sorted(unknown)}; known: {list(names)}")
    for n in names:
        s = spec.get(n, 1.0)
        if isinstance(s, str):
            factors.append(float(from_si(1.0, s, where=f"{what}[{n!r}]")))
            units.append(s)
        else:
            f = float(s)
            if not (math.isfinite(f) and f > 0):
                raise ModelError(f"{what}[{n!r}] must be a positive factor or a unit, got {s!r}")
            factors.append(f)
            units.append("SI" if f == 1.0 else f"×{f:g}")
    return np.asarray(factors), tuple(units)


def _mode_numbers(lam: complex) -> tuple[float, float, float, float, float]:
    wn = abs(lam)
    sigma = lam.real
    zeta = (-sigma / wn) if wn > 0 else 0.0
    tau = -1.0 / sigma if sigma != 0 else math.inf
    period = 2 * math.pi / abs(lam.imag) if lam.imag != 0 else math.inf
    t_half = math.log(2) / abs(sigma) if sigma != 0 else math.inf
    return wn, zeta, tau, period, t_half


def modal_analysis(
    A,
    B=None,
    *,
    states: Sequence[str] | None = None,
    inputs: Sequence[str] | None = None,
    state_scale: Mapping[str, float | str] | None = None,
    input_scale: Mapping[str, float | str] | None = None,
    vehicle: str | ModeClassifier | None = None,
) -> ModalAnalysis:
    """Eigenvalues, modal characteristics, scaled eigenvectors and modal control matrix.

    Parameters
    ----------
    A : array_like, shape (n, n)
        System matrix [1/s], states in SI units and radians.
    B : array_like, shape (n, m), optional
        Control matrix; gives the modal control matrix :math:`S^{-1}\\tilde B`.
    states, inputs : sequence of str, optional
        Names (default ``x0, x1, ...`` / ``u0, ...``); role names such as ``u, w, q,
        theta, alpha, v, beta, p, r, phi`` let the classifiers find the states.
    state_scale, input_scale : mapping, optional
        Per name a display unit (``'deg'``, ``'deg/s'``, ``'m/s'``) or a positive factor
        from SI to display units; eigenvectors are computed on the scaled system.
    vehicle : str or ModeClassifier, optional
        ``'aircraft'`` or ``'airship'`` (longitudinal or lateral chosen by the states),
        a key of :data:`CLASSIFIERS`, or a classifier object; None leaves modes unnamed.

    Returns
    -------
    ModalAnalysis

    Examples
    --------
    Airship α–q–θ model with the model values of the airship study's Table C.2:

    >>> A = [[-0.390, 3.937, 0.0], [0.108, -0.620, -0.137], [0.0, 1.0, 0.0]]
    >>> ma = modal_analysis(A, states=["w", "q", "theta"], vehicle="airship")
    >>> round(ma.mode("heave/pitch subsidence").eigenvalue.real, 2)
    -1.1
    """
    a = _square(A)
    n = a.shape[0]
    states = tuple(states) if states is not None else tuple(f"x{i}" for i in range(n))
    if len(states) != n or len(set(states)) != n:
        raise ModelError(f"states must be {n} unique names for A of shape {a.shape}, got {states}")
    b = None
    if B is not None:
        b = np.asarray(B, dtype=np.float64)
        if b.ndim == 1:
            b = b[:, None]
        if b.ndim != 2 or b.shape[0] != n or not np.all(np.isfinite(b)):
            raise ModelError(f"B must be finite with shape ({n}, m), got {b.shape}")
    m_in = 0 if b is None else b.shape[1]
    inputs = tuple(inputs) if inputs is not None else tuple(f"u{i}" for i in range(m_in))
    if len(inputs) != m_in:
        raise ModelError(f"inputs must name the {m_in} columns of B, got {inputs}")
    D, units = _scales(state_scale, states, "state_scale")
    E, _ = _scales(input_scale, inputs, "input_scale")
    roles = [state_role(s) for s in states]
    classifier = _pick_classifier(vehicle, [r for r in roles if r])

    As = (D[:, None] * a) / D[None, :]
    lam, S = np.linalg.eig(As)
    lam = np.where(np.abs(lam.imag) <= 1e-12 * np.maximum(np.abs(lam), 1.0), lam.real + 0j, lam)
    # normalise each column so that its largest component is 1 (phase reference)
    piv = np.argmax(np.abs(S), axis=0)
    S = S / S[piv, np.arange(n)][None, :]
    mc = None
    if b is not None:
        Bs = (D[:, None] * b) / E[None, :]
        mc = np.linalg.solve(S, Bs)

    reps = [i for i in range(n) if lam[i].imag >= 0]
    reps.sort(key=lambda i: (-abs(lam[i]), lam[i].real))
    infos = []
    for i in reps:
        mag = np.abs(S[:, i])
        shares: dict[str, float] = {}
        for r, v in zip(roles, mag, strict=True):
            if r is not None:
                shares[r] = max(shares.get(r, 0.0), float(v))
        infos.append(_ModeInfo(complex(lam[i]), shares))
    labels = classifier.name(infos) if classifier is not None else [None] * len(reps)
    modes = []
    for k, (i, label) in enumerate(zip(reps, labels, strict=True)):
        wn, zeta, tau, period, t_half = _mode_numbers(complex(lam[i]))
        v = S[:, i]
        modes.append(Mode(
            name=label or f"mode {k + 1}", eigenvalue=complex(lam[i]), omega_n=wn, zeta=zeta,
            time_constant=tau, period=period, time_to_half=t_half, eigenvector=v,
            magnitude=np.abs(v), phase_deg=np.degrees(np.angle(v)), index=i))
    return ModalAnalysis(
        modes=tuple(modes), eigenvalues=lam, eigenvectors=S, modal_control=mc, states=states,
        inputs=inputs, state_scale=D, input_scale=E, state_units=units,
        vehicle=None if classifier is None else classifier.key)


# ---------------------------------------------------------------------------- root locus
@dataclass(frozen=True, eq=False)
class RootLocus:
    """Eigenvalues of :math:`A(\\kappa)` over a swept parameter, tracked branch by branch.

    Attributes
    ----------
    values : ndarray, shape (k,)
        Parameter values :math:`\\kappa` (speed [m/s], CG position [m], B/G ...).
    eigenvalues : ndarray of complex, shape (k, n)
        Column j follows one branch continuously through the sweep.
    """

    values: np.ndarray
    eigenvalues: np.ndarray

    def branch(self, j: int) -> np.ndarray:
        return self.eigenvalues[:, j]

    def to_dict(self) -> dict:
        return {"values": self.values.tolist(),
                "real": self.eigenvalues.real.tolist(), "imag": self.eigenvalues.imag.tolist()}


def root_locus(a_of: Callable[[float], np.ndarray], values) -> RootLocus:
    """Root locus of ``a_of(value)`` over ``values``, branches matched by nearest eigenvalue.

    Parameters
    ----------
    a_of : callable
        ``value -> A`` (square array, the same size for all values).
    values : array_like, shape (k,)
        Parameter values, in sweep order.
    """
    vals = np.asarray(values, dtype=np.float64)
    if vals.ndim != 1 or vals.size < 1 or not np.all(np.isfinite(vals)):
        raise ModelError("values must be a finite 1-D sequence of parameter values")
    if not callable(a_of):
        raise ModelError("a_of must be a callable value -> A")
    from scipy.optimize import linear_sum_assignment  # on use: scipy.optimize takes ~0.3 s

    rows = []
    prev = None
    for v in vals:
        lam = np.linalg.eigvals(_square(a_of(float(v)), f"a_of({v:g})"))
        if prev is not None:
            if lam.size != prev.size:
                raise ModelError(f"a_of({v:g}) changed size from {prev.size} to {lam.size}")
            cost = np.abs(prev[:, None] - lam[None, :])
            _, col = linear_sum_assignment(cost)
            lam = lam[col]
        else:
            lam = lam[np.lexsort((lam.imag, lam.real))]
        rows.append(lam)
        prev = lam
    return RootLocus(vals, np.array(rows))
