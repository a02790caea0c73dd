"""``aerosid freq FILE --input de --output q``: frequency responses, coherence, transfer functions.

Reads a flight-data file (any reader, optional preset), estimates the frequency
responses of the outputs to the inputs (several inputs: conditioned MISO
responses with partial and multiple coherence) from overlapping windows, several
window lengths combined (composite window), and writes, atomically, into the
output folder:

* ``response.csv`` — frequency, then per pair magnitude [dB], phase [deg],
  coherence and normalised random error;
* ``response.json`` — the full :class:`~aerosid.estimation.frequency.FrequencyResponse`;
* ``bode.png`` — Bode and coherence figure with ±2σ bands.

``--tf M N`` also identifies the transfer function of the first output/input
pair with numerator order M and denominator order N (frequency-domain equation
error, SIDPAC ``tfest``; ``--delay`` adds an equivalent time delay found by
search, ``loest``) over the same band, writes ``transfer.json`` and draws it on
the Bode plot. Channels are in SI units and radians as the readers deliver them.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from aerosid.errors import OptionError


def register(sub) -> None:
    p = sub.add_parser("freq", help="frequency responses and coherence (CSV, JSON, Bode figure)")
    p.add_argument("file", help="flight-data file")
    p.add_argument("--preset", help="reader preset (fvsysid-hfb320, fvsysid-attas, ...)")
    p.add_argument("--input", action="append", required=True,
                   help="input channel (repeat or comma-separate for MISO)")
    p.add_argument("--output", action="append", required=True,
                   help="output channel (repeat or comma-separate)")
    p.add_argument("--band", type=float, nargs=2, metavar=("LO", "HI"),
                   help="frequency band [Hz] (default 2/longest window to rate/5)")
    p.add_argument("--points", type=int, default=100, help="log-spaced frequencies (100)")
    p.add_argument("--window", type=float, nargs="+", metavar="S",
                   help="window length(s) [s]; several are combined (default T/4, T/8)")
    p.add_argument("--overlap", type=float, default=0.5, help="window overlap (0.5)")
    p.add_argument("--tf", type=int, nargs=2, metavar=("M", "N"),
                   help="also fit a transfer function of orders M/N to the first pair")
    p.add_argument("--delay", type=float, metavar="MAX_S",
                   help="with --tf: estimate an equivalent time delay up to MAX_S seconds")
    p.add_argument("-o", "--out", required=True, help="output folder")
    p.set_defaults(func=freq)


def _names(values) -> list[str]:
    return [c.strip() for v in values for c in v.split(",") if c.strip()]


def _csv(columns, rows) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in rows:
        w.writerow([format(float(v), ".10g") for v in row])
    return buf.getvalue()


def freq(args) -> int:
    from aerosid.estimation.frequency import frequency_response, loest, tfest
    from aerosid.io import read
    from aerosid.io.results import write_json, write_text
    from aerosid.report.figures import save_figure
    from aerosid.report.frequency import plot_bode

    if args.delay is not None and args.tf is None:
        raise OptionError("--delay needs --tf M N")
    data = read(args.file, preset=args.preset)
    inputs, outputs = _names(args.input), _names(args.output)
    fr = frequency_response(data, inputs, outputs, band=args.band, points=args.points,
                            window_s=args.window, overlap=args.overlap)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "response.csv", _csv(*fr.table()))
    write_json(out / "response.json", fr.to_dict())
    model = None
    if args.tf is not None:
        kw = dict(numerator_order=args.tf[0], denominator_order=args.tf[1],
                  frequency=fr.frequency)
        model = (loest(data, inputs[0], outputs[0], max_delay=args.delay, **kw)
                 if args.delay is not None else tfest(data, inputs[0], outputs[0], **kw))
        write_json(out / "transfer.json", model.to_dict(include_series=False))
    save_figure(plot_bode(fr, model=model, title=Path(args.file).name), out / "bode.png")
    print(fr.summary())
    if model is not None:
        print(model.summary())
    print(f"-> {out / 'response.csv'}, {out / 'response.json'}, {out / 'bode.png'}"
          + (f", {out / 'transfer.json'}" if model is not None else ""))
    return 0
