"""Benchmark: HFB-320 output error (FVSysID test case 4), cold and warm, in one process.

Run from the project root::

    python benchmarks/bench_output_error.py

Prints iterations and seconds for (1) the first estimate in a fresh process
(JAX compilation included), (2) repeated warm estimates (median and best of 20), and
(3) the CLI: a cold ``aerosid run --no-report`` of
``examples/hfb320_output_error.toml`` with an empty persistent compilation cache,
again with the cache filled, and once more with the HTML report written.
Peer: FVSysID ``ml_oem2`` (test case 4, Gauss-Newton, RK4) on the same data, measured in the
same run under single-threaded ``octave-cli`` when ``AEROSID_FVSYSID`` names the FVSysID folder
(the one holding ``chapter04``); the benchmark writes its own test-case-4 definition and runs
the peer's main script with ``test_case = 4``, its plots skipped. Otherwise it says why the peer
was not measured. aerosid's CPU seconds (``time.process_time``) are printed next to the peer's.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from peers import run_octave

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


def main() -> int:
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
    warm, warm_cpu = [], []
    for _ in range(20):
        t0, c0 = time.perf_counter(), time.process_time()
        output_error(model, data, x0=X0, progress=False)
        warm.append(time.perf_counter() - t0)
        warm_cpu.append(time.process_time() - c0)
    warm_s, warm_cpu_s = statistics.median(warm), statistics.median(warm_cpu)
    best_cpu_s = min(warm_cpu)
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        cli_cold = _cli_seconds(cache, out, "--no-report")
        cli_cached = _cli_seconds(cache, out, "--no-report")
        cli_report_first = _cli_seconds(cache, out)  # compiles the report's linearisation
        cli_report = _cli_seconds(cache, out)
    print(f"HFB-320 output error: {result.iterations} iterations, det R = {result.cost:.5e}, "
          f"{result.status.value}")
    print(f"  import + read data          {t_import:8.3f} s")
    print(f"  first estimate (compiling)  {cold:8.3f} s")
    print(f"  warm estimate (median/20)   {warm_s * 1e3:8.1f} ms   "
          f"({warm_s / result.iterations * 1e3:.1f} ms per iteration)")
    print(f"  aerosid run --no-report, empty cache    {cli_cold:8.3f} s")
    print(f"  aerosid run --no-report, cache filled   {cli_cached:8.3f} s   "
          f"(cold/cached = {cli_cold / cli_cached:.1f}x)")
    print(f"  aerosid run with HTML report, first     {cli_report_first:8.3f} s")
    print(f"  aerosid run with HTML report, cached    {cli_report:8.3f} s   "
          f"(report adds {cli_report - cli_cached:.1f} s)")
    print(f"  CPU: first estimate {cold_cpu:.3f} s, warm (median/20) {warm_cpu_s * 1e3:.1f} ms, "
          f"best of 20 {best_cpu_s * 1e3:.1f} ms")
    peer, why = run_fvsysid()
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
    print(f"  peer CPU / aerosid CPU: {cpu / warm_cpu_s:,.0f}x warm (median; best "
          f"{cpu / best_cpu_s:,.0f}x), {cpu / cold_cpu:,.1f}x first estimate")
    return 0


if __name__ == "__main__":
    sys.exit(main())
