"""Derived channels from safe expressions of other channels (``phat = p * b / (2 * V)``).

:func:`derive_channels` evaluates :mod:`aerosid.expressions` expressions on the
channels of a maneuver (SI units and radians, as stored) and named constants,
and adds the results as channels with the given units. Nothing is evaluated as
Python code.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from aerosid.data import FlightData
from aerosid.errors import ChannelError, OptionError
from aerosid.expressions import parse_expression

__all__ = ["derive_channels"]


def derive_channels(data: FlightData, channels: Mapping[str, object], *,
                    constants: Mapping[str, float] | None = None) -> FlightData:
    """Add channels computed from expressions of the data's channels.

    Parameters
    ----------
    data : FlightData
        The maneuver.
    channels : mapping
        New channel name -> expression string, or -> ``{"expression": str,
        "unit": str}``. Expressions see the channels in SI units (and the
        channels derived before them, in order) and ``constants``; allowed are
        numbers, names, ``+ - * / **``, unary minus and ``sin cos tan atan2 sqrt
        abs exp log``.
    constants : mapping, optional
        Name -> value in SI units (e.g. span ``b`` [m]).

    Returns
    -------
    FlightData
        ``data`` with the new channels; ``metadata['preprocessing']`` records them.

    Raises
    ------
    ChannelError
        An expression names a channel the data does not have.
    OptionError
        An expression that is not allowed, or a non-finite result where the
        inputs are finite.

    Examples
    --------
    >>> import numpy as np
    >>> d = FlightData.from_arrays(np.arange(3.0), {"p": [0.1, 0.2, 0.3], "V": [50.0] * 3})
    >>> derive_channels(d, {"phat": "p * b / (2 * V)"}, constants={"b": 10.0})["phat"]
    array([0.01, 0.02, 0.03])
    """
    out, notes = data, []
    for name, spec in channels.items():
        unit = ""
        if isinstance(spec, Mapping):
            unknown = sorted(set(spec) - {"expression", "unit"})
            if unknown or "expression" not in spec:
                raise OptionError(f"derived channel {name!r}: give {{expression, unit}}, got "
                                  f"keys {sorted(spec)}")
            unit, spec = str(spec.get("unit", "")), spec["expression"]
        expr = parse_expression(spec, constants=constants, what=f"derived channel {name!r}:",
                                error=OptionError)
        missing = sorted(n for n in expr.names if n not in out)
        if missing:
            raise ChannelError(f"derived channel {name!r} = {expr.text!r}: no channel(s) "
                               f"{missing} in the data (channels: {', '.join(out.names)})")
        with np.errstate(all="ignore"):
            value = np.broadcast_to(np.asarray(expr.evaluate({n: out[n] for n in expr.names}),
                                               dtype=np.float64), (out.n_samples,))
        inputs_finite = np.all([np.isfinite(out[n]) for n in expr.names], axis=0) \
            if expr.names else np.ones(out.n_samples, bool)
        bad = inputs_finite & ~np.isfinite(value)
        if bad.any():
            k = int(np.argmax(bad))
            raise OptionError(f"derived channel {name!r} = {expr.text!r} is not finite at "
                              f"t = {out.time[k]:g} s ({int(bad.sum())} samples)")
        out = out.with_channels({name: value}, units={name: unit})
        notes.append(f"{name} = {expr.text}")
    md = dict(out.metadata)
    md["preprocessing"] = (*md.get("preprocessing", ()), "derived " + "; ".join(notes))
    return FlightData(out.time, out.values, out.channels, md, out.allow_nonfinite)
