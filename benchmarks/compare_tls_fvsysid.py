"""Side by side: FVSysID's total least squares (chapter 6) and aerosid's, on ATTAS data.

Run from the project root (the peer is measured when ``AEROSID_FVSYSID`` names the FVSysID
folder, the one holding ``chapter06``; otherwise the script says why and stops)::

    AEROSID_FVSYSID=/tmp/peers/fvsysid python benchmarks/compare_tls_fvsysid.py

FVSysID's chapter-6 TLS scripts (``attasLon_mV_TLS``) regress CD, CL, Cm on
``[1, alpha, qhat, de]``: the data preparation of the peer's ``umr_reg_attas`` (test case 23:
smoothed, differentiated rates, in-flight coefficients), then one SVD of ``[X Y]`` for all
three outputs at once (multivariate TLS) and one per output, with standard deviations from
the peer's ``LS_Stat`` (the OLS formula s²(XᵀX)⁻¹ at the TLS estimate). The peer's scripts
concatenate the elevator, aileron and rudder maneuvers; only ``fAttasElv1.mat`` is in
../shared/data, so this script's own Octave driver runs the peer's functions on that
maneuver alone (Nzi = 1) and reports X, Y, the estimates and the std. aerosid's
``total_least_squares`` then runs on the peer's X and Y with ``exact=[]`` (every column
noisy, as the peer's SVD treats them) and ``tls_std="fvsysid"`` (must reproduce the peer's
std) and with the default ``tls_std="asymptotic"`` (the first-order TLS covariance, which
includes the errors in the regressors). Printed: estimates and std of both, their largest
relative differences, and the asymptotic/FVSysID std ratio per term.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from peers import run_octave

from aerosid.estimation.regression import total_least_squares

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "fvsysid" / "fAttasElv1.mat"
NAMES = ("const", "alpha", "qhat", "de")
OUTPUTS = ("CD", "CL", "Cm")

DRIVER = r"""
addpath(fullfile(getenv('AEROSID_PEER_DIR'), 'chapter06'));
s = load(getenv('AEROSID_DATA'));  data = s.fAttasElv1;
d2r = pi/180;  dt = 0.04;  Ndata = size(data, 1);  Nzi = 1;  izhf = Ndata;
ZAccel = [data(:,2) data(:,3) data(:,4) data(:,7)*d2r data(:,8)*d2r data(:,9)*d2r];
Uinp = [data(:,22)*d2r (data(:,29)-data(:,28))*0.5*d2r data(:,30)*d2r ...
        data(:,7)*d2r data(:,8)*d2r data(:,9)*d2r data(:,13)*d2r data(:,14)*d2r ...
        data(:,15) data(:,34) data(:,37) data(:,38)];
[Z, Uinp] = umr_reg_attas(ZAccel, Uinp, Nzi, izhf, dt, 23);
Uinp(:,5) = Uinp(:,5)*3.159./Uinp(:,9);                 % qhat = q lRef / V
X = [ones(Ndata,1) Uinp(:,7) Uinp(:,5) Uinp(:,1)];  Y = Z(:,1:3);
nq = size(X, 2);
[~, ~, V] = svd([X Y], 0);
P = -(inv(V(nq+1:end, nq+1:end))' * V(1:nq, nq+1:end)')';
function say(key, v)
  printf('AEROSID_PEER %s', key);  printf(' %.17g', v);  printf('\n');
end
say('octave', 0);
for j = 1:nq, say(sprintf('X%d', j), X(:,j)); end
for j = 1:3
  say(sprintf('Y%d', j), Y(:,j));
  [~, sd] = evalc_free(X, Y(:,j), P(:,j));
  say(sprintf('mv_est%d', j), P(:,j));  say(sprintf('mv_std%d', j), sd);
  [~, ~, V1] = svd([X Y(:,j)], 0);
  p1 = -(V1(1:nq, nq+1) / V1(nq+1, nq+1));
  [~, sd1] = evalc_free(X, Y(:,j), p1);
  say(sprintf('uv_est%d', j), p1);  say(sprintf('uv_std%d', j), sd1);
end
"""
# LS_Stat prints its table; run it with the printing captured (its own output is discarded)
HELPER = r"""
function [yhat, sd] = evalc_free(X, y, p)
  [out, yhat, sd] = evalc_wrap(X, y, p);
end
function [out, yhat, sd] = evalc_wrap(X, y, p)
  yhat = []; sd = [];
  out = evalc('[yhat, sd] = LS_Stat(X, y, p);');
end
"""


def main() -> int:
    if not DATA.is_file():
        print(f"{DATA} is not there: nothing to compare")
        return 0
    peer, why = run_octave("AEROSID_FVSYSID", {"driver.m": DRIVER, "evalc_free.m": HELPER},
                           "driver.m", env={"AEROSID_DATA": str(DATA)}, timeout_s=300)
    if peer is None:
        print(f"FVSysID not measured: {why}")
        return 0
    v = peer.values
    X = np.column_stack([v[f"X{j + 1}"] for j in range(len(NAMES))])
    Y = np.column_stack([v[f"Y{j + 1}"] for j in range(len(OUTPUTS))])
    print(f"ATTAS fAttasElv1, N = {X.shape[0]}; regressors {list(NAMES)}; outputs "
          f"{list(OUTPUTS)} from FVSysID's umr_reg_attas (test case 23)\n")
    worst = {"est": 0.0, "std": 0.0}
    for kind, label in (("mv", "multivariate TLS (one SVD of [X CD CL Cm])"),
                        ("uv", "univariate TLS (one SVD per output)")):
        print(label)
        print(f"  {'output':<4} {'term':<6} {'FVSysID est':>13} {'aerosid est':>13} "
              f"{'FVSysID std':>12} {'aerosid std':>12} {'asymptotic':>12} {'ratio':>6}")
        for j, out in enumerate(OUTPUTS):
            z = Y if kind == "mv" else Y[:, [j]]
            k = j if kind == "mv" else 0
            fv = total_least_squares(X, z, NAMES, exact=[], tls_std="fvsysid",
                                     colored=False)[k]
            asym = total_least_squares(X, z, NAMES, exact=[], colored=False)[k]
            pe, ps = np.array(v[f"{kind}_est{j + 1}"]), np.array(v[f"{kind}_std{j + 1}"])
            worst["est"] = max(worst["est"], float(np.max(np.abs(fv.estimates - pe) / np.abs(pe))))
            worst["std"] = max(worst["std"], float(np.max(np.abs(fv.std - ps) / ps)))
            for i, name in enumerate(NAMES):
                print(f"  {out:<4}   {name:<6} {pe[i]:>13.6g} {fv.estimates[i]:>13.6g} "
                      f"{ps[i]:>12.4g} {fv.std[i]:>12.4g} {asym.std[i]:>12.4g} "
                      f"{asym.std[i] / ps[i]:>6.2f}")
        print()
    print(f"largest relative difference aerosid vs FVSysID: estimates {worst['est']:.2g}, "
          f"std (tls_std='fvsysid') {worst['std']:.2g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
