"""The method registry: which ``[method] name`` runs which adapter.

Every method a case file can name is one entry here. An *adapter* turns the
case tables into one call of the pure estimator (which knows no files) and
returns its result object::

    def adapter(job: aerosid.cases.Job, **overrides) -> result

``job`` holds the parsed case (:class:`~aerosid.cases.schema.Case`), the
method table of this run or stage (:class:`~aerosid.cases.schema.MethodSpec`),
the model (None for ``needs_model=False`` methods) and the maneuvers after the
data pipeline; ``overrides`` are keyword arguments from the caller (the CLI
passes ``progress``). Registering a method is one line, with the adapter named
lazily as ``"module:function"`` so that parsing a case file imports no JAX::

    from aerosid.cases.registry import register_method

    register_method("freq_output_error", "aerosid.cases.methods.frequency:run",
                    tables=("frequency",))

``tables`` lists the top-level tables the method reads besides the common ones
(for example ``[regression]``); the schema accepts them and the adapter
validates their content. ``needs_model=False`` methods (equation error) need no
``[model]`` table. The built-in methods are registered at the bottom of this
module; a helper adding a method adds its line there (or calls
:func:`register_method` from its own module, imported before cases are parsed).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from aerosid.cases._check import check_registration, did_you_mean, resolve_target
from aerosid.errors import CaseFileError

__all__ = ["MethodEntry", "method_entry", "method_names", "method_tables", "register_method"]


@dataclass(frozen=True)
class MethodEntry:
    """One registered method.

    Attributes
    ----------
    name : str
        ``[method] name`` in a case file.
    adapter : str or callable
        ``"module:function"`` (imported on first use) or the function itself.
    needs_model : bool
        Whether the case must have a ``[model]`` table.
    tables : tuple of str
        Extra top-level tables this method reads.
    description : str
        One line for listings.
    own_channels : bool
        The adapter maps (and derives) the data channels of the model's signals
        itself, so the runner does not require a channel per model input/output.
    needs_time : bool
        The method uses the time vector (False for regression on tables: it then
        accepts time-less data, ``metadata['time_less']``, such as a MAT table).
    """

    name: str
    adapter: str | Callable
    needs_model: bool = True
    tables: tuple[str, ...] = ()
    description: str = ""
    own_channels: bool = False
    needs_time: bool = True

    def function(self) -> Callable:
        """The adapter function (importing its module when given as a string)."""
        return resolve_target(self.adapter)


_METHODS: dict[str, MethodEntry] = {}


def register_method(name: str, adapter: str | Callable, *, needs_model: bool = True,
                    tables: Iterable[str] = (), description: str = "",
                    own_channels: bool = False, needs_time: bool = True) -> MethodEntry:
    """Register (or replace) the adapter of method ``name``; returns the entry."""
    check_registration("method", name, adapter)
    entry = MethodEntry(name, adapter, needs_model, tuple(tables), description, own_channels,
                        needs_time)
    _METHODS[name] = entry
    return entry


def method_names() -> list[str]:
    """The registered method names, sorted."""
    return sorted(_METHODS)


def method_tables() -> set[str]:
    """Every extra top-level table some registered method reads."""
    return {t for e in _METHODS.values() for t in e.tables}


def method_entry(name: str, *, where: str = "") -> MethodEntry:
    """The entry of method ``name``; CaseFileError with the closest name when unknown."""
    entry = _METHODS.get(name)
    if entry is None:
        raise CaseFileError(f"{where}unknown method {name!r}{did_you_mean(name, _METHODS)}; "
                            f"available: {', '.join(method_names())}")
    return entry


# ----------------------------------------------------------------------------- built-ins
_M = "aerosid.cases.methods"
register_method("output_error", f"{_M}.time_domain:run_output_error",
                description="maximum-likelihood output error")
register_method("filter_error", f"{_M}.time_domain:run_filter_error",
                description="maximum-likelihood filter error (process noise)")
register_method("ekf", f"{_M}.time_domain:run_ekf", description="extended Kalman filter")
register_method("ukf", f"{_M}.time_domain:run_ukf", description="unscented Kalman filter")
register_method("rls", f"{_M}.time_domain:run_rls", needs_model=False,
                description="recursive least squares")
register_method("compatibility", f"{_M}.compatibility:run_compatibility",
                description="data compatibility check (flight-path reconstruction)",
                own_channels=True)
register_method("least_squares", f"{_M}.equation_error:run_least_squares", needs_model=False,
                tables=("regression",), description="equation-error least squares",
                needs_time=False)
register_method("stepwise", f"{_M}.equation_error:run_stepwise", needs_model=False,
                tables=("regression",), description="automatic stepwise regression",
                needs_time=False)
register_method("coefficients", f"{_M}.coefficients:run_coefficients", needs_model=False,
                tables=("regression",), needs_time=False,
                description="several coefficients in one equation-error run (one table)")
register_method("orthogonal", f"{_M}.orthogonal:run_orthogonal", needs_model=False,
                tables=("regression",), needs_time=False,
                description="multivariate orthogonal function modelling (SIDPAC offit)")
register_method("fd_equation_error", f"{_M}.frequency:run_fd_equation_error", needs_model=False,
                tables=("regression",),
                description="frequency-domain equation error (complex least squares)")
register_method("fd_output_error", f"{_M}.frequency:run_fd_output_error",
                description="frequency-domain output error")
