"""``aerosid models [NAME]``: the library models, their signals, parameters and options.

Without NAME one line per model; with NAME its states, inputs and outputs (with
units), parameters (unit and default start value) and the options of the model
function (keyword arguments a case file passes as ``[model] options``), and the
``source`` string a case file names it by. ``--json`` prints the same as one
JSON object. Models are built with their default options for the listing.
"""

from __future__ import annotations

import inspect
import json

from aerosid.errors import OptionError

#: case-file source -> model function, in the order listed
SOURCES = (
    "aerosid.models.library:short_period",
    "aerosid.models.library:lateral_directional",
    "aerosid.models.library:hfb320_longitudinal",
    "aerosid.models.library:rigid_body_6dof",
    "aerosid.models.kinematics:flight_path_reconstruction",
    "aerosid.models.library:lotte",
    "aerosid.models.tailsitter:tailsitter",
    "aerosid.models.glider:glider",
)


def register(sub) -> None:
    p = sub.add_parser("models", help="list the library models (states, parameters, options)",
                       description="List the library models, or show one model's states, "
                                   "inputs, outputs, parameters (units, defaults) and options.")
    p.add_argument("name", nargs="?", metavar="NAME",
                   help="a model (e.g. short_period) for its details")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _options(fn) -> dict[str, object]:
    out = {}
    for n, par in inspect.signature(fn).parameters.items():
        if par.kind is inspect.Parameter.KEYWORD_ONLY and n != "parameters":
            default = par.default
            out[n] = default if isinstance(default, int | float | str | bool | None) else repr(
                default)
    return out


def describe(source: str) -> dict:
    """JSON-ready description of the model built by ``source`` with default options."""
    from aerosid.cases._check import resolve_target

    fn = resolve_target(source)
    model = fn()

    def signals(names):
        return [{"name": n, "unit": model.unit(n)} for n in names]

    doc = (inspect.getdoc(fn) or "").split("\n\n")[0].replace("\n", " ")
    return {
        "name": source.partition(":")[2], "source": source, "summary": doc,
        "states": signals(model.states), "inputs": signals(model.inputs),
        "outputs": signals(model.outputs),
        "parameters": [{"name": n, "unit": model.unit(n), "default": v}
                       for n, v in model.parameters.items()],
        "options": _options(fn),
    }


def _unit(u) -> str:
    return "?" if u is None else (u or "-")


def _print_one(d: dict) -> None:
    print(f"{d['name']}: {d['summary']}")
    print(f"  case file: [model] source = \"{d['source']}\"")
    for kind in ("states", "inputs", "outputs"):
        items = ", ".join(f"{s['name']} [{_unit(s['unit'])}]" for s in d[kind]) or "none"
        print(f"  {kind}: {items}")
    print(f"  parameters ({len(d['parameters'])}; unit, default start value):")
    width = max((len(p["name"]) for p in d["parameters"]), default=0)
    for p in d["parameters"]:
        print(f"    {p['name']:<{width}}  {_unit(p['unit']):<10} {p['default']:.6g}")
    opts = ", ".join(f"{k} = {v!r}" for k, v in d["options"].items()) or "none"
    print(f"  options ([model] options = {{...}}): {opts}")


def run(args) -> int:
    """Execute ``aerosid models`` for parsed ``args``; returns the exit status."""
    names = {s.partition(":")[2]: s for s in SOURCES}
    if args.name is not None and args.name not in names:
        raise OptionError(f"no library model {args.name!r}; the models are "
                          f"{', '.join(names)}")
    chosen = [names[args.name]] if args.name else list(SOURCES)
    docs = [describe(s) for s in chosen]
    if args.json:
        print(json.dumps(docs[0] if args.name else {"models": docs}))
        return 0
    if args.name:
        _print_one(docs[0])
        return 0
    for d in docs:
        print(f"{d['name']:<28} {len(d['states'])} states, {len(d['inputs'])} inputs, "
              f"{len(d['outputs'])} outputs, {len(d['parameters'])} parameters — "
              f"{d['summary']}")
    print("details: aerosid models NAME; a user model is \"model.py:function\" in a case file")
    return 0
