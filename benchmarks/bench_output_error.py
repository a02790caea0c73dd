"""Benchmark: HFB-320 output error (FVSysID test case 4), cold and warm, in one process.

Run from the project root::

    python benchmarks/bench_output_error.py [--threads 1] [--repeat 60] [--no-cli]

Prints iterations and seconds for (1) the first estimate in a fresh process
(JAX compilation included), (2) repeated warm estimates (median and best CPU time of
``--repeat``, half of them before and half after the peer's run so that both see the same
machine), and (3) unless ``--no-cli``, the CLI: a cold ``aerosid run --no-report`` of
``examples/hfb320_output_error.toml`` with an empty persistent compilation cache,
again with the cache filled, and once more with the HTML report written.
aerosid runs on ``--threads`` CPU threads (default 1, as the peer: XLA and numpy's BLAS
limited and the process pinned to as many cores by ``peers.limit_threads`` before JAX is
imported; the CLI runs inherit the limit); the warm runs are timed as ``timeit`` times, with
the garbage collector paused.
Peer: FVSysID ``ml_oem2`` (test case 4, Gauss-Newton, RK4) on the same data, measured in the
same run under single-threaded ``octave-cli`` when ``AEROSID_FVSYSID`` names the FVSysID folder
(the one holding ``chapter04``); the benchmark writes its own test-case-4 definition and runs
the peer's main script with ``test_case = 4``, its plots skipped. Otherwise it says why the peer
was not measured. aerosid's CPU seconds (``time.process_time``) are printed next to the peer's.
"""

from __future__ import annotations

import argparse
import gc
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from peers import limit_threads, run_octave

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "fvsysid" / "hfb320_1_10.asc"
CASE = ROOT / "examples" / "hfb320_output_error.toml"
X0 = [106.023, 0.111685, 0.104887, -0.00332659]
PEER_CASE = r"""function [state_eq, obser_eq, Nx, Ny, Nu, NparSys, Nparam, NparID, Nminmax, ...
          dt, Ndata, Nzi, izhf, t, Z, Uinp, param, parFlag, param_min, param_max, x0, ...
          iArtifStab, StabMat, LineSrch, parFlagX0, NX0ID, bXpar, parFlagBX, NbX, ...
          NBXID] = mDefCase04(~)
data = load(getenv('AEROSID_DATA'));
state_eq = 'xdot_TC04_hfb_lon'; obser_eq = 'obs_TC04_hfb_lon';
Nx = 4; Ny = 7; Nu = 2; NparSys = 11; Nparam = 11; dt = 0.1;
Ndata = size(data, 1); Nzi = 1; izhf = Ndata; t = (0:Ndata-1)'*dt;
Z = data(:, 5:11); Uinp = data(:, [2 4]);
param = [5.67516e-3; 7.72612e-3; 0.674256; -0.318267; 0.260317; 5.37576; ...
         4.98218e-2; 1.89182e-2; -0.498586; -25.8439; -0.990687];
parFlag = ones(11, 1); NparID = 11;
param_min = -Inf(11, 1); param_max = Inf(11, 1); Nminmax = 0;
x0 = [106.023; 0.111685; 0.104887; -0.00332659]; parFlagX0 = zeros(4, 1); NX0ID = 0;
iArtifStab = 0; StabMat = []; LineSrch = 0;
bXpar = []; parFlagBX = []; NbX = 0; NBXID = 0;
end
"""
PEER_DRIVER = r"""peer = fullfile(getenv('AEROSID_PEER_DIR'), 'chapter04');
src = fileread(fullfile(peer, 'ml_oem2.m'));
src = regexprep(src, '(?m)^\s*test_case\s*=\s*\d+\s*;', 'test_case = 4;');
src = regexprep(src, '(?m)^\s*(clear|close) all\s*;', '');
src = regexprep(src, '(?m)^(\s{8,})% break;', '$1break;');
fid = fopen('ml_oem2_tc4.m', 'w'); fputs(fid, src); fclose(fid);
addpath(peer);
ml_oem2_tc4;
printf('AEROSID_PEER cpu %.6f\n', cputime - tMLIni);
printf('AEROSID_PEER iterations %d\n', iter);
printf('AEROSID_PEER p %s\n', sprintf('%.9g ', params(:, end)));
printf('AEROSID_PEER std %s\n', sprintf('%.9g ', par_std(:, end)));
printf('AEROSID_PEER octave %s\n', version());
"""


def _cli_seconds(cache_dir: str, out_dir: str, *extra: str) -> float:
    env = dict(os.environ, AEROSID_CACHE_DIR=cache_dir)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "aerosid", "run", str(CASE), "--json", "--output",
                    out_dir, *extra], check=True, env=env, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def run_fvsysid():
    """FVSysID ``ml_oem2`` on HFB-320 test case 4 under Octave: ``(PeerRun, None)``, or
    ``(None, why)`` when the peer is not available."""
    return run_octave("AEROSID_FVSYSID", {"mDefCase04.m": PEER_CASE,
                                        "plots_TC04_oem_hfb.m": "function T = "
                                        "plots_TC04_oem_hfb(T, varargin)\nend\n",
                                        "driver.m": PEER_DRIVER}, "driver.m",
                      env={"AEROSID_DATA": str(DATA)})


def _warm_cpu(estimate, repeat: int) -> list[float]:
    """CPU seconds of ``repeat`` warm estimates, the garbage collector paused (as ``timeit``)."""
    times = []
    enabled = gc.isenabled()
    gc.disable()
    try:
        for _ in range(repeat):
            c0 = time.process_time()
            estimate()
            times.append(time.process_time() - c0)
    finally:
        if enabled:
            gc.enable()
    return times


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1,
                    help="CPU threads for aerosid's XLA and BLAS (default 1, as the peer)")
    ap.add_argument("--repeat", type=int, default=60, help="warm estimates timed (default 60)")
    ap.add_argument("--no-cli", action="store_true", help="skip the command-line runs")
    args = ap.parse_args()
    limit_threads(args.threads)                             # before JAX or numpy is imported
    if not DATA.is_file():
        print(f"skipped: {DATA} not found")
        return 0
    t0 = time.perf_counter()
    from aerosid import output_error
    from aerosid.io import read
    from aerosid.models.library import hfb320_longitudinal

    data = read(DATA, preset="fvsysid-hfb320")
    model = hfb320_longitudinal()
    t_import = time.perf_counter() - t0
    t0, c0 = time.perf_counter(), time.process_time()
    result = output_error(model, data, x0=X0, progress=False)
    cold, cold_cpu = time.perf_counter() - t0, time.process_time() - c0

    def estimate():
        output_error(model, data, x0=X0, progress=False)

    _warm_cpu(estimate, 3)                                  # first warm calls settle
    warm_cpu = _warm_cpu(estimate, args.repeat - args.repeat // 2)
    print(f"HFB-320 output error: {result.iterations} iterations, det R = {result.cost:.5e}, "
          f"{result.status.value}; aerosid on {args.threads} CPU thread(s)")
    print(f"  import + read data          {t_import:8.3f} s")
    print(f"  first estimate (compiling)  {cold:8.3f} s wall, {cold_cpu:.3f} s CPU")
    if not args.no_cli:
        with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
            cli_cold = _cli_seconds(cache, out, "--no-report")
            cli_cached = _cli_seconds(cache, out, "--no-report")
            cli_report_first = _cli_seconds(cache, out)  # compiles the report's linearisation
            cli_report = _cli_seconds(cache, out)
        print(f"  aerosid run --no-report, empty cache    {cli_cold:8.3f} s")
        print(f"  aerosid run --no-report, cache filled   {cli_cached:8.3f} s   "
              f"(cold/cached = {cli_cold / cli_cached:.1f}x)")
        print(f"  aerosid run with HTML report, first     {cli_report_first:8.3f} s")
        print(f"  aerosid run with HTML report, cached    {cli_report:8.3f} s   "
              f"(report adds {cli_report - cli_cached:.1f} s)")
    peer, why = run_fvsysid()
    warm_cpu += _warm_cpu(estimate, args.repeat // 2)      # the other half after the peer
    warm_s, best_s = statistics.median(warm_cpu), min(warm_cpu)
    print(f"  warm estimate CPU (median of {len(warm_cpu)})  {warm_s * 1e3:8.2f} ms   "
          f"(best {best_s * 1e3:.2f} ms; {warm_s / result.iterations * 1e3:.2f} ms per "
          "iteration)")
    if peer is None:
        print(f"  peer FVSysID ml_oem2 not measured: {why}")
        return 0
    cpu = peer.values["cpu"][0]
    z = [abs(v - result.values[n]) / s for n, v, s in
         zip(model.parameter_names, peer.values["p"], peer.values["std"], strict=True)]
    print(f"  peer FVSysID ml_oem2 (octave-cli {peer.octave}, side by side): "
          f"{peer.values['iterations'][0]:.0f} iterations, {cpu:.2f} s CPU "
          f"({peer.process_cpu_s:.1f} s CPU for the whole Octave process); max |aerosid - "
          f"FVSysID| = {max(z):.2g} std")
    print(f"  peer CPU / aerosid CPU: {cpu / warm_s:,.0f}x warm (median of {len(warm_cpu)}; "
          f"best {cpu / best_s:,.0f}x), {cpu / cold_cpu:,.1f}x first estimate")
    return 0


if __name__ == "__main__":
    sys.exit(main())
