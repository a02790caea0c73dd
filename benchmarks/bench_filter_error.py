"""HFB-320 filter error (FVSysID ml_fem test case 4): cold and warm CPU and wall time, iterations.

Run: ``.venv/bin/python benchmarks/bench_filter_error.py [--threads 2] [--repeat 5]``. Cold
includes JAX tracing and compilation of the linearisation, the innovation filter and its exact
sensitivities (the persistent compilation cache is not used here); warm repeats the same
estimation with the compiled functions (median of ``--repeat``). Output error on the same data
runs side by side for the ratio.

Peer: with ``AEROSID_FVSYSID`` naming the FVSysID folder, FVSysID's ``ml_fem2`` on test case 4
runs under single-threaded ``octave-cli`` in the same run (a case definition of our own reads
the same data file; about 70-80 s CPU) and the ratios are printed; without it the peer's CPU
recorded in ../shared/data/README.md (about 77 s) stands in, marked as such.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from peers import limit_threads, run_octave

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "fvsysid" / "hfb320_1_10.asc"
X0 = [106.023, 0.111685, 0.104887, -0.00332659]
F0 = {"V": 0.02, "alpha": 0.002, "theta": 0.02, "q": 0.02}
PEER_FE_S = 77.0  # FVSysID ml_fem2 CPU seconds recorded in ../shared/data/README.md
PEER_CASE = r"""function [state_eq, obser_eq, Nx, Ny, Nu, NparSys, Nparam, NparID, dt, Ndata, ...
          t, Z, Uinp, param, parFlag, x0, iSD, SDyError] = mDefCase04(~)
data = load(getenv('AEROSID_DATA'));
state_eq = 'xdot_TC04_hfb_lon'; obser_eq = 'obs_TC04_hfb_lon';
Nx = 4; Ny = 7; Nu = 2; NparSys = 11; Nparam = NparSys + Nx; dt = 0.1; iSD = 0;
SDyError = [];
Ndata = size(data, 1); t = (0:Ndata-1)'*dt;
Z = data(:, 5:11); Uinp = data(:, [2 4]);
param = [5.67516e-3; 7.72612e-3; 0.674256; -0.318267; 0.260317; 5.37576; ...
         4.98218e-2; 1.89182e-2; -0.498586; -25.8439; -0.990687; 0.02; 0.002; 0.02; 0.02];
parFlag = ones(15, 1); NparID = 15;
x0 = [106.023; 0.111685; 0.104887; -0.00332659];
end
"""
PEER_DRIVER = r"""peer = fullfile(getenv('AEROSID_PEER_DIR'), 'chapter05');
src = fileread(fullfile(peer, 'ml_fem2.m'));
src = regexprep(src, '(?m)^\s*test_case\s*=\s*\d+\s*;', 'test_case = 4;');
src = regexprep(src, '(?m)^\s*(clear|close) all\s*;', '');
src = regexprep(src, '(?m)^(\s*)break;', '$1return;', 'once');  % outside a loop: Octave refuses
fid = fopen('ml_fem2_tc4.m', 'w'); fputs(fid, src); fclose(fid);
addpath(peer);
t0 = cputime;
ml_fem2_tc4;
printf('AEROSID_PEER cpu %.6f\n', cputime - t0);
printf('AEROSID_PEER iterations %d\n', iter);
printf('AEROSID_PEER p %s\n', sprintf('%.9g ', param));
printf('AEROSID_PEER octave %s\n', version());
"""


def run_fvsysid():
    """FVSysID ``ml_fem2`` on HFB-320 test case 4 under Octave: ``(PeerRun, '')``, or
    ``(None, why)`` when the peer is not available."""
    stub = "function T = plots_TC04_oem_hfb(T, varargin)\nend\n"
    return run_octave("AEROSID_FVSYSID", {"mDefCase04.m": PEER_CASE,
                                        "plots_TC04_oem_hfb.m": stub,
                                        "driver.m": PEER_DRIVER}, "driver.m",
                      env={"AEROSID_DATA": str(DATA)})


def _timed(run, model, repeat):
    """(cold wall, cold CPU, warm wall median, warm CPU median, result)."""
    t0, c0 = time.perf_counter(), time.process_time()
    res = run(model)
    cold, cold_cpu = time.perf_counter() - t0, time.process_time() - c0
    warm, warm_cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        res = run(model)
        warm.append(time.perf_counter() - t0)
        warm_cpu.append(time.process_time() - c0)
    return cold, cold_cpu, statistics.median(warm), statistics.median(warm_cpu), res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2, help="CPU threads for XLA (default 2)")
    ap.add_argument("--repeat", type=int, default=5, help="warm repetitions (median of)")
    args = ap.parse_args()
    limit_threads(args.threads)
    if not DATA.is_file():
        print(f"reference data {DATA} not found; nothing to benchmark", file=sys.stderr)
        return 0
    from aerosid.estimation.filter_error import filter_error
    from aerosid.estimation.output_error import output_error
    from aerosid.io import read
    from aerosid.models.library import hfb320_longitudinal

    data = read(DATA, preset="fvsysid-hfb320")
    rows = []
    for label, run in (
        ("filter error", lambda m: filter_error(m, data, x0=X0, process_noise=F0, max_iter=15,
                                                progress=False)),
        ("output error", lambda m: output_error(m, data, x0=X0, progress=False)),
    ):
        rows.append((label, *_timed(run, hfb320_longitudinal(), args.repeat)))
    print(f"HFB-320 longitudinal, {args.threads} CPU thread(s); warm: median of {args.repeat}")
    print(f"{'method':<14}{'cold CPU/wall [s]':>19}{'warm CPU/wall [ms]':>20}{'iter':>6}"
          f"{'det R':>13}")
    for label, cold, cold_cpu, warm, warm_cpu, res in rows:
        print(f"{label:<14}{cold_cpu:>9.2f} / {cold:<7.2f}{warm_cpu * 1e3:>10.1f} / "
              f"{warm * 1e3:<8.1f}{res.iterations:>6d}{res.cost:>13.4e}")
    fe, oe = rows[0], rows[1]
    print(f"filter error / output error (warm CPU): {fe[4] / oe[4]:.1f}x")
    peer, why = run_fvsysid()
    if peer is None:
        cpu, where = PEER_FE_S, f"recorded in the data README; not measured here: {why}"
    else:
        cpu = peer.values["cpu"][0]
        names = list(fe[5].free_names)
        est = [fe[5].values[n] for n in names]
        diff = max(abs(a - b) / max(abs(b), 1e-300)
                   for a, b in zip(est, peer.values["p"], strict=True))
        where = (f"measured side by side, octave-cli {peer.octave}: "
                 f"{peer.values['iterations'][0]:.0f} iterations, largest relative "
                 f"difference of the estimates {diff:.1e}")
    print(f"FVSysID ml_fem2: {cpu:.1f} s CPU ({where})")
    print(f"peer CPU / aerosid CPU: {cpu / fe[4]:,.0f}x warm, {cpu / fe[2]:,.1f}x cold")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
