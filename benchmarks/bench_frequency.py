"""Frequency-domain output error on SIDPAC example 7.1 (Twin Otter, 13 lateral derivatives).

Run: ``.venv/bin/python benchmarks/bench_frequency.py [--threads 1] [--repeat 20]``. aerosid
runs single-threaded by default, as the peer does: XLA on one thread and core
(``limit_threads``), and numpy's BLAS on one thread (``OPENBLAS_NUM_THREADS`` etc. set before
numpy is imported). Cold includes the Fourier transforms, JAX tracing and compilation of the
whole Gauss–Newton loop with its exact sensitivities; warm repeats the estimation with the
compiled loop (start values from the frequency-domain equation error, also timed); both
minimum and median of the warm runs are printed. Targets: warm < 50 ms wall and at least
100x less CPU than the peer. Peer: SIDPAC ``fdoe`` on the same data (Fourier transforms by
SIDPAC ``fint``, start values by ``lesq``, aerosid's lateral model written as an Octave model
file), measured in the same run under single-threaded ``octave-cli`` when ``AEROSID_SIDPAC``
names a SIDPAC folder (with the Octave ``signal`` package for ``czt``); otherwise the
benchmark says why it was not measured.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

from peers import limit_threads, run_octave

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "sidpac" / "totter_f1_017_data.mat"
PEER_MODEL = r"""function Y = aerosid_lat_fd(p, U, w, x0, c)
A = [c.k1*p(1), c.sa, -c.ca + c.k1*c.b2v*p(2), c.gv;
     c.ci*[p(4), c.b2v*p(5), c.b2v*p(6), 0; p(9), c.b2v*p(10), c.b2v*p(11), 0];
     0, 1, c.tt, 0];
B = [0, c.k1*p(3); c.ci*[p(7), p(8); p(12), p(13)]; 0, 0];
C = [eye(4); c.k2*p(1), 0, c.k2*c.b2v*p(2), 0];
D = [zeros(4, 2); 0, c.k2*p(3)];
Y = zeros(numel(w), 5);
for k = 1:numel(w)
  Y(k, :) = (C*((1i*w(k)*eye(4) - A)\(B*U(k, :).')) + D*U(k, :).').';
end
end
"""
PEER_DRIVER = r"""addpath(getenv('AEROSID_PEER_DIR'));
if isempty(which('czt')), pkg load signal; end
load(getenv('AEROSID_DATA'));
d = pi/180; f = (0.1:0.02:1.5)'; w = 2*pi*f; g = 32.174;
X = [fint(zep([fdata(:,3)*d, fdata(:,71), fdata(:,73), fdata(:,15:16)*d]), t, w), ...
     ones(numel(w), 1)];
[~, pY] = lesq(X(:, [1 3 5 6]), fint(zep(fdata(:,62)), t, w));
[~, pl] = lesq(X, fint(zep(fdata(:,64)), t, w));
[~, pn] = lesq(X, fint(zep(fdata(:,66)), t, w));
Z = fint(zep([fdata(:, [3 5 7 8])*d, fdata(:,12)]), t, w);
U = fint(zep(fdata(:, 15:16)*d), t, w);
m = mean(fdata); qs = m(27)*sarea; V = m(2);
c.k1 = qs/(m(48)*V); c.k2 = qs/(m(48)*g); c.b2v = bspan/(2*V);
c.sa = sin(m(4)*d); c.ca = cos(m(4)*d); c.gv = g*cos(m(9)*d)/V; c.tt = tan(m(9)*d);
c.ci = qs*bspan*[m(51), m(52); m(52), m(49)]/(m(49)*m(51) - m(52)^2);
p0 = real([pY(1:3); pl(1:5); pn(1:5)]);
t0 = cputime;
[Y, p, crb] = fdoe('aerosid_lat_fd', p0, U, t, w, c, Z, 1);
printf('AEROSID_PEER cpu %.6f\n', cputime - t0);
printf('AEROSID_PEER p %s\n', sprintf('%.9g ', p));
printf('AEROSID_PEER std %s\n', sprintf('%.9g ', sqrt(diag(crb))));
printf('AEROSID_PEER octave %s\n', version());
"""
TERMS = {"Cn": ["beta", "phat", "rhat", "da", "dr"], "CY": ["beta", "rhat", "dr"],
         "Cl": ["beta", "phat", "rhat", "da", "dr"]}


def _timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1,
                    help="CPU threads for XLA and numpy's BLAS (default 1, as the peer)")
    ap.add_argument("--repeat", type=int, default=20, help="warm repetitions (min, median)")
    args = ap.parse_args()
    limit_threads(args.threads)                             # before numpy is imported
    if not DATA.is_file():
        print(f"reference data {DATA} not found; nothing to benchmark", file=sys.stderr)
        return 0
    import numpy as np

    from aerosid.estimation import fd_output_error, fd_regression
    from aerosid.io import read
    from aerosid.models.nondimensional import LATERAL_PARAMETERS as NAMES
    from aerosid.models.nondimensional import lateral_nondimensional, mean_condition

    data = read(DATA, preset="sidpac-standard")
    f = np.arange(0.1, 1.5 + 1e-9, 0.02)

    def equation_error():
        return {c: fd_regression(data, c, t, frequency=f) for c, t in TERMS.items()}

    ee, ee_wall, _ = _timed(equation_error)
    start = {"CY_beta": ee["CY"]["beta"], "CY_r": ee["CY"]["rhat"], "CY_dr": ee["CY"]["dr"]}
    for c in ("Cl", "Cn"):
        for name, term in zip(("beta", "p", "r", "da", "dr"), TERMS[c], strict=True):
            start[f"{c}_{name}"] = ee[c][term]
    model = lateral_nondimensional(**mean_condition(data))

    def run():
        return fd_output_error(model, data, frequency=f, parameters=start)

    res, cold_wall, cold_cpu = _timed(run)
    warm = [_timed(run)[1:] for _ in range(args.repeat)]
    wall = (min(w for w, _ in warm), statistics.median(w for w, _ in warm))
    cpu = (min(c for _, c in warm), statistics.median(c for _, c in warm))
    print(f"SIDPAC example 7.1, frequency-domain output error: {len(res.names)} parameters, "
          f"{f.size} frequencies, {res.iterations} iterations, {res.status.value}; aerosid on "
          f"{args.threads} thread(s) (XLA and BLAS), {os.cpu_count()} CPUs in the machine")
    print(f"  equation error (3 regressions, cold)   {1e3 * ee_wall:8.1f} ms wall")
    print(f"  output error cold (with compilation)   {1e3 * cold_wall:8.1f} ms wall "
          f"{1e3 * cold_cpu:8.1f} ms CPU")
    print(f"  output error warm, min / median of {args.repeat:2d}  "
          f"{1e3 * wall[0]:6.1f} / {1e3 * wall[1]:6.1f} ms wall "
          f"{1e3 * cpu[0]:6.1f} / {1e3 * cpu[1]:6.1f} ms CPU   target < 50 ms wall: "
          f"{'met' if wall[1] < 0.05 else 'NOT met'}")
    peer, why = run_octave("AEROSID_SIDPAC", {"aerosid_lat_fd.m": PEER_MODEL,
                                              "driver.m": PEER_DRIVER}, "driver.m",
                           env={"AEROSID_DATA": str(DATA)})
    if peer is None:
        print(f"  peer SIDPAC fdoe not measured: {why}")
        return 0
    peer_cpu = peer.values["cpu"][0]
    z = [abs(v - res.estimates[res.names.index(n)]) / s for n, v, s in
         zip(NAMES, peer.values["p"], peer.values["std"], strict=True)]
    print(f"  peer SIDPAC fdoe (octave-cli {peer.octave}, side by side)  {peer_cpu:8.3f} s CPU "
          f"({peer.process_cpu_s:.1f} s CPU for the whole Octave process); max |aerosid - "
          f"SIDPAC| = {max(z):.2g} std")
    ratio = peer_cpu / cpu[1]
    print(f"  peer CPU / aerosid CPU: {peer_cpu / cpu[0]:,.0f}x warm (min), {ratio:,.0f}x warm "
          f"(median), {peer_cpu / cold_cpu:,.1f}x cold   target >= 100x: "
          f"{'met' if ratio >= 100 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
