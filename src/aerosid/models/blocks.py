"""Composable actuator, powertrain and propeller blocks in front of any :class:`Model`.

A :class:`Block` is a small continuous-time system with named states, inputs,
outputs and parameters (``f(x, u, p)``, ``h(x, u, p)`` in ``jax.numpy``; a
static block has no states). :func:`compose` chains blocks in front of a model:
each block input is taken from an earlier block's output of the same name or
else becomes an input of the composed model; each model input named like a
block output is driven by it. The result is an ordinary :class:`Model` (block
states first), so every estimator, simulator and trim routine works on it.

Library blocks (the UAV study, sec. 3.3, eqs. 10–12, 18–19):

* :func:`servo` — first-order lag :math:`\\dot\\delta = (\\delta_c - \\delta)/\\tau`;
  the pure delay :math:`\\tau_a` is recorded in ``model.metadata['input_delay']``
  (apply it to the command data, or estimate it with ``output_error(...,
  input_delay=...)``; a delay is not a finite state);
* :func:`esc` — :math:`u_m = V_{bat}\\,\\delta_t` (eq. 10);
* :func:`hammerstein_motor` — static :math:`\\Omega_{ss} = a_{esc} u_m^2 + b_{esc} u_m`
  (eq. 11) followed by :math:`\\Omega/\\Omega_{ss} = 1/(1 + 2\\zeta s/\\omega_0 + s^2/\\omega_0^2)`
  (eq. 12), states Ω and Ω̇;
* :func:`propeller` — :math:`T = \\rho D^4 (\\Omega/2\\pi)^2 C_T`,
  :math:`Q = \\rho D^5 (\\Omega/2\\pi)^2 C_Q` (eqs. 18–19).

Behind a model, :func:`delay_outputs` delays outputs by Padé approximants of
:math:`e^{-s\\tau}` (finite states, so the delay :math:`\\tau` is an ordinary
parameter that every estimator, filter error included, estimates with exact
sensitivities; e.g. the GPS latency of a compatibility check).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from math import factorial
from types import MappingProxyType

from aerosid.errors import ModelError
from aerosid.models._jax import jnp
from aerosid.models.model import Model, check_names

__all__ = ["Block", "compose", "delay_outputs", "esc", "hammerstein_motor", "pade_coefficients",
           "propeller", "servo"]


@dataclass(frozen=True, eq=False)
class Block:
    """A named sub-system ``ẋ = f(x, u, p)``, ``y = h(x, u, p)`` (jax.numpy).

    Parameters
    ----------
    name : str
    states, inputs, outputs : sequence of str
    parameters : mapping str -> float
        Nominal values (names must be unique across a composition).
    f : callable or None
        State derivative, shape (n_states,); None for a static block.
    h : callable
        Outputs, shape (n_outputs,).
    input_delay : mapping input -> delay [s]
        Pure delays of block inputs (recorded on the composed model).
    """

    name: str
    states: Sequence[str]
    inputs: Sequence[str]
    outputs: Sequence[str]
    parameters: Mapping[str, float]
    f: Callable | None
    h: Callable
    input_delay: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self):
        for kind in ("states", "inputs", "outputs"):
            object.__setattr__(self, kind, check_names(kind, getattr(self, kind),
                                                       model=self.name))
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))
        object.__setattr__(self, "input_delay", MappingProxyType(dict(self.input_delay)))
        if self.states and self.f is None:
            raise ModelError(f"block {self.name}: a block with states needs f(x, u, p)")


def servo(name: str, command: str, *, tau: float = 0.013, delay: float = 0.0) -> Block:
    """First-order servo lag: ``d(name)/dt = (command − name) / tau_<name>``.

    Parameters
    ----------
    name : str
        Deflection (state and output), e.g. ``'de'``.
    command : str
        Commanded deflection (input), e.g. ``'de_cmd'``.
    tau : float
        Time constant [s] (parameter ``tau_<name>``; Table 2: 0.013 s).
    delay : float
        Pure delay of the command [s] (Table 2: τ_a = 0.033 s), recorded in
        ``input_delay``.
    """
    key = f"tau_{name}"
    return Block(f"servo {name}", [name], [command], [name], {key: tau},
                 f=lambda x, u, p: (u - x) / p[key], h=lambda x, u, p: x,
                 input_delay={command: delay} if delay else {})


def esc(*, throttle: str = "dt", voltage: str | None = "V_bat", V_bat: float = 16.0) -> Block:
    """ESC as a switching voltage stage: ``u_m = V_bat · δ_t`` (eq. 10).

    With ``voltage`` a channel name, the battery voltage is an input (measured);
    with ``voltage=None`` it is the fixed parameter ``V_bat`` [V].
    """
    if voltage is None:
        return Block("esc", [], [throttle], ["u_m"], {"V_bat": V_bat}, f=None,
                     h=lambda x, u, p: jnp.stack([p["V_bat"] * u[0]]))
    return Block("esc", [], [throttle, voltage], ["u_m"], {}, f=None,
                 h=lambda x, u, p: jnp.stack([u[1] * u[0]]))


def hammerstein_motor(*, a_esc: float = -14.35, b_esc: float = 287.85, omega0: float = 17.94,
                      zeta: float = 1.86) -> Block:
    """Hammerstein ESC–motor model (eqs. 11–12): static polynomial, then a 2nd-order lag.

    States ``Omega`` [rad/s] and ``Omega_dot`` [rad/s²]; input ``u_m`` [V];
    outputs ``Omega``, ``Omega_dot``. Defaults: Table 2 of the UAV study.
    """
    def f(x, u, p):
        omega_ss = p["a_esc"] * u[0] ** 2 + p["b_esc"] * u[0]
        w0 = p["omega0_motor"]
        return jnp.stack([x[1], w0**2 * (omega_ss - x[0]) - 2 * p["zeta_motor"] * w0 * x[1]])

    return Block("motor", ["Omega", "Omega_dot"], ["u_m"], ["Omega", "Omega_dot"],
                 {"a_esc": a_esc, "b_esc": b_esc, "omega0_motor": omega0, "zeta_motor": zeta},
                 f=f, h=lambda x, u, p: x)


def propeller(*, D: float = 0.2032, C_T: float = 0.146, C_Q: float = 0.066,
              rho: float = 1.225) -> Block:
    """Propeller thrust ``T`` [N] and torque ``Q_prop`` [N m] from ``Omega`` (eqs. 18–19).

    Parameters ``D_prop`` [m] (APC 8×8E: 8 in), ``C_T``, ``C_Q`` (Table 2),
    ``rho_prop`` [kg/m³].
    """
    def h(x, u, p):
        n2 = (u[0] / (2 * jnp.pi)) ** 2
        return jnp.stack([p["rho_prop"] * p["D_prop"] ** 4 * n2 * p["C_T"],
                          p["rho_prop"] * p["D_prop"] ** 5 * n2 * p["C_Q"]])

    return Block("propeller", [], ["Omega"], ["T", "Q_prop"],
                 {"D_prop": D, "C_T": C_T, "C_Q": C_Q, "rho_prop": rho}, f=None, h=h)


def compose(model: Model, blocks: Sequence[Block], *, extra_outputs: Sequence[str] = (),
            name: str | None = None) -> Model:
    """Chain ``blocks`` in front of ``model``; returns a :class:`Model`.

    Parameters
    ----------
    model : Model
        The plant; its inputs named like block outputs are driven by them.
    blocks : sequence of Block
        In signal order (a block may use outputs of blocks before it).
    extra_outputs : sequence of str
        Block outputs appended to the model outputs (e.g. ``'Omega'``).
    name : str, optional

    Returns
    -------
    Model
        States: the blocks' states, then the model's; inputs: the block inputs
        not produced by an earlier block, then the model inputs not produced by
        a block; ``metadata['input_delay']`` collects the blocks' delays.
    """
    produced: list[str] = []
    ext: list[str] = []
    for b in blocks:
        ext += [i for i in b.inputs if i not in produced and i not in ext]
        dup = set(b.outputs) & set(produced)
        if dup:
            raise ModelError(f"compose: outputs {sorted(dup)} are produced by two blocks")
        produced += list(b.outputs)
    used = set(model.inputs) | set(extra_outputs) | {i for b in blocks for i in b.inputs}
    idle = [b.name for b in blocks if not used & set(b.outputs)]
    if idle:
        raise ModelError(f"compose: block(s) {idle} drive nothing in {model.name} (outputs "
                         "named like no model input, block input or extra output)")
    ext += [i for i in model.inputs if i not in produced and i not in ext]
    missing = [o for o in extra_outputs if o not in produced]
    if missing:
        raise ModelError(f"compose: extra_outputs {missing} are not block outputs")
    params = dict(model.parameters)
    for b in blocks:
        clash = set(b.parameters) & set(params)
        if clash:
            raise ModelError(f"compose: parameter(s) {sorted(clash)} of block {b.name} clash")
        params.update(b.parameters)
    sizes = [len(b.states) for b in blocks]
    n_blocks = sum(sizes)
    delays = {k: v for b in blocks for k, v in b.input_delay.items()}

    def signals(x, u, p):
        env = {n: u[i] for i, n in enumerate(ext)}
        off, xs = 0, []
        for b, n in zip(blocks, sizes, strict=True):
            xb = x[off:off + n]
            ub = jnp.stack([env[i] for i in b.inputs])
            env.update(zip(b.outputs, b.h(xb, ub, p), strict=True))
            xs.append((xb, ub))
            off += n
        um = jnp.stack([env[i] for i in model.inputs]) if model.inputs else jnp.zeros(0)
        return env, xs, um

    def f(t, x, u, p):
        _, xs, um = signals(x, u, p)
        parts = [b.f(xb, ub, p) for b, (xb, ub) in zip(blocks, xs, strict=True) if b.states]
        if model.states:
            parts.append(model.f(t, x[n_blocks:], um, p))
        return jnp.concatenate(parts)

    def h(t, x, u, p):
        env, _, um = signals(x, u, p)
        y = model.h(t, x[n_blocks:], um, p)
        if extra_outputs:
            y = jnp.concatenate([y, jnp.stack([env[o] for o in extra_outputs])])
        return y

    return Model(
        states=[s for b in blocks for s in b.states] + list(model.states), inputs=ext,
        outputs=list(model.outputs) + list(extra_outputs), parameters=params, f=f, h=h,
        name=name or f"{model.name} + " + " + ".join(b.name for b in blocks),
        description=model.description,
        metadata={**dict(model.metadata), "input_delay": delays,
                  "blocks": [b.name for b in blocks]},
    )


def pade_coefficients(order: int) -> tuple[float, ...]:
    """Coefficients :math:`c_k` of the Padé denominator :math:`P(s) = \\sum_k c_k (s\\tau)^k`.

    :math:`e^{-s\\tau} \\approx P(-s)/P(s)` with
    :math:`c_k = (2n-k)!\\,n! / ((2n)!\\,k!\\,(n-k)!)`, k = 0 … n (order 2: 1, 1/2, 1/12).
    """
    n = int(order)
    return tuple(factorial(2 * n - k) * factorial(n) / (factorial(2 * n) * factorial(k)
                                                        * factorial(n - k))
                 for k in range(n + 1))


def delay_outputs(model: Model, delays: Mapping[str, str], values: Mapping[str, float], *,
                  order: int = 2, name: str | None = None) -> Model:
    """Delay outputs of ``model`` by Padé approximants of order ``order``.

    Each delayed output :math:`y` passes through
    :math:`P(-s\\tau)/P(s\\tau)` (:func:`pade_coefficients`), realised with the states
    :math:`\\zeta_k = \\tau^k\\,\\mathrm d^k w/\\mathrm dt^k`, :math:`w = y/P(s\\tau)`,
    k = 0 … n−1 (all in the unit of y):

    .. math::

        \\dot\\zeta_k = \\zeta_{k+1}/\\tau, \\qquad
        \\dot\\zeta_{n-1} = \\Bigl(y - \\sum_{k<n} c_k \\zeta_k\\Bigr) / (c_n \\tau), \\qquad
        y_\\tau = (-1)^n y + \\sum_{k<n} c_k\\bigl((-1)^k - (-1)^n\\bigr)\\zeta_k .

    In a steady state :math:`\\zeta_0 = y` and the other states are zero (the initial state
    of a record that starts in trim). The phase error at frequency ω is of order
    :math:`(\\omega\\tau)^{2n+1}`: order 2 delays a sine of ωτ = 0.25, 0.5, 1 by τ to 5·10⁻⁶,
    9·10⁻⁵, 1.3·10⁻³ of τ (order 1: 0.5 %, 2 %, 7 %).
    Above ωτ ≈ 1 the approximant is an all-pass whose phase is no longer -ωτ, so an
    estimate of τ is only as good as the data's content there is small: steps and corners
    in the delayed signal, or broadband process noise above the measurement noise, bias it
    (a square wave through a lag: about +2 Cramér–Rao bounds at order 2); raise the order
    or prefer smooth inputs.
    The poles lie at :math:`|s| \\approx 2n/\\tau` (order 2: :math:`\\sqrt{12}/\\tau`), so
    the RK4 simulation on a grid of step Δt stays stable for τ above about 0.7 Δt (order
    1) or 1.4 Δt (order 2): bound the delay from below in an estimate.

    Parameters
    ----------
    model : Model
    delays : mapping output -> parameter name
        The outputs to delay and the delay parameter [s] of each (outputs may share one).
    values : mapping parameter name -> float
        Start value [s] of each delay parameter (positive).
    order : int
        Padé order n ≥ 1 (n states per delayed output, named ``<output>_pade<k>``).
    name : str, optional

    Returns
    -------
    Model
        The model's states, then the Padé states of each delayed output in the order of
        ``delays``; inputs and output names unchanged; ``metadata['output_delay']`` maps
        each delayed output to its parameter.

    Raises
    ------
    ModelError
        An unknown output, a delay parameter without a positive start value, an unused
        start value, a delay parameter that clashes with a model parameter, an order below 1.
    """
    n = int(order)
    if n < 1 or n != order:
        raise ModelError(f"delay_outputs: order must be an integer >= 1, got {order!r}")
    unknown = sorted(set(delays) - set(model.outputs))
    if unknown:
        raise ModelError(f"delay_outputs: {model.name} has no output(s) {unknown}; outputs: "
                         f"{', '.join(model.outputs)}")
    taus = dict(values)
    missing = sorted(set(delays.values()) - set(taus))
    idle = sorted(set(taus) - set(delays.values()))
    if missing or idle:
        raise ModelError(f"delay_outputs: values must give the start value of each delay "
                         f"parameter and no other (missing {missing}, unused {idle})")
    bad = {k: v for k, v in taus.items() if not float(v) > 0.0}
    if bad:
        raise ModelError(f"delay_outputs: delay start values must be positive, got {bad}")
    clash = sorted(set(taus) & set(model.parameters))
    if clash:
        raise ModelError(f"delay_outputs: delay parameter(s) {clash} clash with parameters "
                         f"of {model.name}")
    c = pade_coefficients(n)
    sign = (-1.0) ** n
    weights = jnp.asarray([ck * ((-1.0) ** k - sign) for k, ck in enumerate(c[:-1])])
    lower = jnp.asarray(c[:-1])
    index = [model.outputs.index(o) for o in delays]
    keys = list(delays.values())
    m = model.n_states

    def f(t, x, u, p):
        y = model.h(t, x[:m], u, p)[jnp.asarray(index)]
        tau = jnp.stack([p[k] for k in keys])
        z = x[m:].reshape(len(index), n)
        last = (y - z @ lower) / (c[-1] * tau)
        dz = jnp.concatenate([z[:, 1:] / tau[:, None], last[:, None]], axis=1)
        parts = [model.f(t, x[:m], u, p)] if m else []
        return jnp.concatenate([*parts, dz.reshape(-1)])

    def h(t, x, u, p):
        y = jnp.asarray(model.h(t, x[:m], u, p))
        z = x[m:].reshape(len(index), n)
        return y.at[jnp.asarray(index)].set(sign * y[jnp.asarray(index)] + z @ weights)

    states = [f"{o}_pade{k}" for o in delays for k in range(n)]
    units = {**dict(model.units), **dict.fromkeys(taus, "s")}
    units.update({f"{o}_pade{k}": model.units[o] for o in delays for k in range(n)
                  if o in model.units})
    return Model(states=[*model.states, *states], inputs=list(model.inputs),
                 outputs=list(model.outputs),
                 parameters={**dict(model.parameters), **{k: float(v) for k, v in taus.items()}},
                 f=f, h=h, name=name or f"{model.name} (Padé-{n} output delay)",
                 description=model.description, units=units,
                 metadata={**dict(model.metadata), "output_delay": dict(delays)})
