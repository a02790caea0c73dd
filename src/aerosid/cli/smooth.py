"""``aerosid smooth FILE``: zero-phase filtering / Fourier smoothing / resampling of flight data.

Reads a flight-data file (any reader, optional preset), applies one cleaning
step to the chosen channels and writes the cleaned data set as CSV (with a
units row; :func:`aerosid.io.read` reads it back), atomically. The steps:

* ``fourier`` — global Fourier smoothing with Wiener filter (Morelli; automatic
  cut-off unless ``--cutoff`` is given);
* ``airship-fir``, ``spencer15`` — the symmetric FIR kernels of the preprocess layer;
* ``butterworth`` — zero-phase Butterworth low-pass at ``--cutoff`` Hz (``--order``);
* ``moving-average`` — centred moving average over ``--points`` samples;

and ``--resample RATE`` (Hz) resamples every channel afterwards with an
anti-alias polyphase filter. Each step is recorded in the data's provenance.

``--plot OUT.png`` (Fourier method) draws, for choosing the cut-off by eye, the
sine-series coefficients |b_k| against frequency with the Wiener filter and its
cut-off (the gliding-vehicle study's fig. 6) above the smoothed against the raw
channels (its fig. 7); ``--cutoff-rule sidpac`` uses SIDPAC's automatic rule.
"""

from __future__ import annotations

from pathlib import Path

from aerosid.errors import OptionError

_METHODS = ("fourier", "airship-fir", "spencer15", "butterworth", "moving-average")


def register(sub) -> None:
    p = sub.add_parser("smooth", help="zero-phase filter or Fourier-smooth channels, write CSV")
    p.add_argument("file", help="flight-data file")
    p.add_argument("--preset", help="reader preset (fvsysid-hfb320, fvsysid-attas, ...)")
    p.add_argument("--channels", required=True,
                   help="comma-separated channels to clean (others are copied)")
    p.add_argument("--method", choices=_METHODS, default="fourier")
    p.add_argument("--cutoff", type=float, help="cut-off frequency [Hz] (fourier, butterworth)")
    p.add_argument("--order", type=int, default=4, help="Butterworth order (default 4)")
    p.add_argument("--points", type=int, default=5, help="moving-average length (odd)")
    p.add_argument("--resample", type=float, metavar="RATE", help="resample to RATE Hz after")
    p.add_argument("--cutoff-rule", choices=("fixed-point", "sidpac"), default="fixed-point",
                   help="automatic Fourier cut-off rule (default fixed-point; sidpac = smoo)")
    p.add_argument("--plot", metavar="OUT.png",
                   help="fourier: sine coefficients with the Wiener cut-off, smoothed vs raw")
    p.add_argument("-o", "--output", required=True, help="output CSV file")
    p.set_defaults(func=smooth)


def _filter(method: str, args):
    from aerosid.preprocess import AIRSHIP_FIR, SPENCER_15, Butterworth, moving_average

    if method == "butterworth":
        if args.cutoff is None:
            raise OptionError("--method butterworth needs --cutoff HZ")
        return Butterworth(args.cutoff, args.order)
    if method == "moving-average":
        return moving_average(args.points)
    return {"airship-fir": AIRSHIP_FIR, "spencer15": SPENCER_15}[method]


def smooth(args) -> int:
    from aerosid.io import read
    from aerosid.io.writers import write_csv
    from aerosid.preprocess import filter_channels, resample, smooth_channels

    data = read(args.file, preset=args.preset)
    names = [c.strip() for c in args.channels.split(",") if c.strip()]
    if args.plot and args.method != "fourier":
        raise OptionError("--plot shows the Fourier sine coefficients: use --method fourier")
    if args.method == "fourier":
        cleaned = smooth_channels(data, names, cutoff_hz=args.cutoff,
                                  cutoff_rule=args.cutoff_rule)
        if args.plot:
            print(f"figure -> {_plot(data, names, args)}")
    else:
        cleaned = filter_channels(data, names, _filter(args.method, args))
    if args.resample is not None:
        cleaned = resample(cleaned, args.resample)
    out = write_csv(Path(args.output), cleaned)
    for step in cleaned.metadata.get("preprocessing", ()):
        print(step)
    print(f"{cleaned.n_samples} samples, dt {cleaned.dt:g} s -> {out}")
    return 0


def _plot(data, names, args) -> Path:
    """Write the fig. 6 (left) and fig. 7 (right) panels into one PNG."""
    from aerosid.preprocess import fourier_smooth
    from aerosid.report.figures import save_figure
    from aerosid.report.regression import plot_smoothing

    values = data.matrix(names)
    res = fourier_smooth(data.time, values, cutoff_hz=args.cutoff, cutoff_rule=args.cutoff_rule)
    return save_figure(plot_smoothing(res, data.time, values, names=names), Path(args.plot))
