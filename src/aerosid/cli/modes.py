"""``aerosid modes CASE_OR_RESULT``: the modal table of a case's model.

A thin layer over :mod:`aerosid.analysis`. The source is either

* a case file (``.toml``): the model of its ``[model]`` table at the start values
  of its ``[parameters]`` table, or
* a ``result.json`` written by ``aerosid run``: the model of the case file named
  in its ``case.file`` entry, at the result's estimates.

A :class:`~aerosid.models.LinearModel` gives A and B directly
(``model.matrices(p)``); a nonlinear model is linearised with exact Jacobians
(:func:`aerosid.analysis.linearise`) about the first measured sample of
maneuver 1 (``--at measured``: its initial state and inputs) or about the trim
point found from there (``--at trim``: :func:`aerosid.analysis.trim` with rates
zero, the flight-path angle θ − α of that sample held, and alpha/theta plus all
inputs free unless ``--free`` names others). The modal table is
:meth:`~aerosid.analysis.modes.ModalAnalysis.summary`, with eigenvectors in
degrees and degrees per second for angles and rates (``--si`` keeps SI units);
``--json`` prints :meth:`~aerosid.analysis.modes.ModalAnalysis.to_dict` together
with the model, parameter values, operating point and the matrices A and B.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from aerosid.errors import CaseFileError, DataFileError, ModelError, OptionError

# keyword arguments of aerosid.estimation.problem.build_problem taken from a case
_PROBLEM_KEYS = ("inputs", "outputs", "parameters", "fixed", "bounds", "x0", "x0_free",
                 "per_maneuver", "output_bias")
_ANGLE_ROLES, _RATE_ROLES = {"theta", "phi", "psi"}, {"p", "q", "r"}
_VELOCITY_NAMES = {"u", "v", "w", "du", "dv", "dw", "v_tas", "vtas", "tas", "speed", "va", "v_a",
                   "vt", "V"}


def register(subparsers) -> None:
    """Add the ``modes`` sub-command to ``subparsers``."""
    p = subparsers.add_parser(
        "modes", help="modal table of a case's model (start values) or of a result",
        description="Eigenvalues, natural frequency, damping, time constant, period and "
                    "eigenvectors of the (linearised) model of a case file or result.json.")
    p.add_argument("source", metavar="CASE_OR_RESULT",
                   help="case file (.toml) or result.json written by 'aerosid run'")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--vehicle", choices=("aircraft", "airship", "none"), default="aircraft",
                   help="mode names of this vehicle (default aircraft; none: unnamed)")
    p.add_argument("--at", choices=("measured", "trim"), default="measured",
                   help="operating point of a nonlinear model: the first measured sample "
                        "(default) or the trim found from it")
    p.add_argument("--free", metavar="A,B,...",
                   help="states/inputs solved for by --at trim (default: alpha, theta and "
                        "all inputs)")
    p.add_argument("--si", action="store_true",
                   help="eigenvectors in SI units (default: angles in deg, rates in deg/s)")
    p.set_defaults(func=run)


# ---------------------------------------------------------------------------- loading
def _model_of(case):
    from aerosid.cases.run import case_model

    if case.model is None:  # equation error (least_squares, stepwise), compatibility
        raise ModelError(f"{case.path}: method {case.method.name!r} has no state-space model "
                         "(no [model] table), so there are no modes; use 'aerosid modes' on "
                         "an output-error or filter-error case or its result")
    return case_model(case)


def _point_from(parameters, first_inputs, model, source: str):
    """System values, x0 and u0 of maneuver 1 from a parameter list (result or problem)."""
    values = {}
    for p in parameters:
        if p.role == "system" and p.maneuver in (None, 0):
            values[p.name.split("@")[0]] = float(p.value)
    unknown = sorted(set(values) - set(model.parameters))
    if unknown:
        raise ModelError(f"{source}: parameters {unknown} are not in model {model.name} "
                         f"(its parameters: {list(model.parameters)}); was the case file "
                         "changed after the run?")
    x0 = [float(p.value) for p in parameters if p.role == "initial_state" and p.maneuver == 0]
    if first_inputs is None or len(x0) != model.n_states:
        return values, None
    u0 = np.asarray(first_inputs, dtype=np.float64).reshape(-1)
    if u0.size != model.n_inputs:
        raise ModelError(f"{source}: maneuver 1 has {u0.size} inputs, model {model.name} "
                         f"has {model.n_inputs} ({list(model.inputs)})")
    return values, (np.asarray(x0), u0)


def _from_result(path: Path):
    from aerosid.cases import load_case
    from aerosid.estimation.results import EstimationResult

    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise DataFileError(f"{path}: cannot read result file ({exc.strerror})") from None
    except json.JSONDecodeError as exc:
        raise DataFileError(f"{path}: invalid JSON at line {exc.lineno}: {exc.msg}") from None
    case_file = (record.get("case") or {}).get("file") if isinstance(record, dict) else None
    if not case_file:
        raise CaseFileError(f"{path}: no 'case.file' entry naming the case file; give the case "
                            "file instead, or write the result with 'aerosid run'")
    try:
        result = EstimationResult.from_dict(record)
    except (KeyError, TypeError, ValueError) as exc:
        raise DataFileError(f"{path}: not a result written by 'aerosid run' "
                            f"(missing or bad entry {exc})") from None
    case = load_case(case_file)
    model = _model_of(case)
    if result.model != model.name:
        raise ModelError(f"{path}: the result is of model {result.model!r} but its case file "
                         f"{case.path} now builds {model.name!r}")
    first = result.maneuvers[0].inputs[0] if result.maneuvers and \
        result.maneuvers[0].inputs.shape[0] else None
    values, point = _point_from(result.parameters, first, model, str(path))
    return model, values, point, f"estimates of {path}"


def _from_case(path: Path):
    from aerosid.cases import load_case, prepare
    from aerosid.cases.job import estimator_keywords, parameter_settings
    from aerosid.estimation.problem import build_problem
    from aerosid.models import LinearModel

    case = load_case(path)
    model = _model_of(case)
    if isinstance(model, LinearModel):  # no data needed: the start values are enough
        values = {**dict(model.parameters), **parameter_settings(case.parameters)[0]}
        return model, values, None, f"start values of {case.path}"
    job = prepare(case)
    kw = estimator_keywords(job)
    problem = build_problem(model, list(job.data),
                            **{k: kw[k] for k in _PROBLEM_KEYS if k in kw})
    first = problem.maneuvers[0].inputs[0]
    values, point = _point_from(problem.parameters, first, model, str(case.path))
    return model, values, point, f"start values of {case.path}"


def load_source(source):
    """``(model, parameter values, (x0, u0) or None, description)`` of a case or result."""
    path = Path(source)
    if path.suffix.lower() == ".json":
        return _from_result(path)
    if path.suffix.lower() == ".toml":
        return _from_case(path)
    raise OptionError(f"{source}: give a case file (.toml) or a result.json of 'aerosid run'")


# ---------------------------------------------------------------------------- system
def _trim_point(model, values, point, free_option):
    from aerosid.analysis.modes import state_role
    from aerosid.analysis.trim import trim

    x0, u0 = point
    x_guess = {s: (0.0 if state_role(s) in _RATE_ROLES else float(v))
               for s, v in zip(model.states, x0, strict=True)}
    if free_option:
        free = [s.strip() for s in free_option.split(",") if s.strip()]
    else:
        free = [s for s in model.states if state_role(s) in ("w", "theta")] + list(model.inputs)
    gamma = None
    if "theta" in model.states and "alpha" in model.states:
        gamma = x_guess["theta"] - x_guess["alpha"]
    tr = trim(model, x_guess, dict(zip(model.inputs, map(float, u0), strict=True)), free=free,
              flight_path_angle=gamma, parameters=values)
    if not tr.success:
        raise ModelError(f"{model.name}: trim from the first measured sample failed "
                         f"(|residual| = {tr.residual_norm:.3g}, {tr.message}); choose other "
                         "--free variables or use --at measured")
    return tr.x, tr.u


def system(model, values, point, *, at: str, free=None):
    """A, B and the operating point ``{"at", "states", "inputs"}`` (None for linear models)."""
    from aerosid.analysis.trim import linearise
    from aerosid.models import LinearModel

    if isinstance(model, LinearModel):
        if at != "measured" or free:
            raise OptionError(f"--at/--free apply to nonlinear models; {model.name} is linear")
        A, B, _, _ = model.matrices(values)
        return np.asarray(A, dtype=np.float64), np.asarray(B, dtype=np.float64), None
    if point is None:
        raise ModelError(f"{model.name}: no initial state and inputs of maneuver 1 to "
                         "linearise about")
    if free and at != "trim":
        raise OptionError("--free applies only with --at trim")
    x, u = _trim_point(model, values, point, free) if at == "trim" else point
    lin = linearise(model, x, u, parameters=values)
    op = {"at": "trim" if at == "trim" else "first measured sample of maneuver 1",
          "states": dict(zip(model.states, map(float, x), strict=True)),
          "inputs": dict(zip(model.inputs, map(float, u), strict=True))}
    return lin.A, lin.B, op


def display_scale(states) -> dict[str, str]:
    """Display units of the eigenvectors: deg for angles, deg/s for rates (airship study)."""
    from aerosid.analysis.modes import state_role

    scale = {}
    for s in states:
        role = state_role(s)
        if role in _RATE_ROLES:
            scale[s] = "deg/s"
        elif role in _ANGLE_ROLES or (role in ("w", "v") and s not in _VELOCITY_NAMES):
            scale[s] = "deg"
    return scale


def vehicle_model(model) -> bool:
    """False for models that describe no vehicle dynamics (the kinematic model of the data
    compatibility check): their modes get no aircraft/airship names."""
    return model.metadata.get("kind") != "flight_path_reconstruction"


def run(args) -> int:
    """Execute ``aerosid modes`` for parsed ``args``; returns the exit status."""
    from aerosid.analysis.modes import modal_analysis
    from aerosid.cli._cache import enable_compilation_cache

    enable_compilation_cache()  # the exact Jacobians of a nonlinear model compile once
    model, values, point, origin = load_source(args.source)
    A, B, op = system(model, values, point, at=args.at, free=args.free)
    ma = modal_analysis(A, B, states=model.states, inputs=model.inputs,
                        state_scale=None if args.si else display_scale(model.states),
                        vehicle=None if args.vehicle == "none" or not vehicle_model(model)
                        else args.vehicle)
    if args.json:
        out = {"source": str(args.source), "model": model.name, "parameters_from": origin,
               "parameters": values, "operating_point": op, "A": A.tolist(), "B": B.tolist(),
               **ma.to_dict()}
        print(json.dumps(out, allow_nan=False))
        return 0
    kind = "linear model" if op is None else "nonlinear model"
    print(f"{model.name} ({kind}) at the {origin}")
    if op is not None:
        pt = ", ".join(f"{k} = {v:.6g}" for k, v in {**op["states"], **op["inputs"]}.items())
        print(f"linearised at the {op['at']}: {pt}")
    print(ma.summary())
    return 0
