"""SIDPAC ``tfest_demo``: roll-rate to aileron transfer function p/δa = b0 / (s + a0).

Frequency-domain equation error at 0.1-1.5 Hz every 0.05 Hz on the simulated
F-16-like record ``tfest_demo_data.mat`` (aileron in deg, roll rate in rad/s, as
SIDPAC's demo uses them), the time-domain check (R²) and the Bode figure of the
measured and identified responses, written to out/frequency/.

Run: ``python examples/frequency/tfest_demo.py``
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.io as sio

from aerosid.data import FlightData
from aerosid.estimation import frequency_response, tfest
from aerosid.report.figures import save_figure
from aerosid.report.frequency import plot_bode, plot_transfer_check

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT.parent / "shared" / "data" / "sidpac" / "tfest_demo_data.mat"


def main() -> None:
    mat = sio.loadmat(DATA, squeeze_me=True, struct_as_record=False)
    fd = mat["fdata"]
    data = FlightData.from_arrays(mat["t"], {"da": fd[:, 14], "p": np.deg2rad(fd[:, 4])},
                                  units={"p": "rad/s"})
    tf = tfest(data, "da", "p", numerator_order=0, denominator_order=1,
               frequency=np.arange(0.1, 1.5 + 1e-9, 0.05))
    print(tf.summary())
    fr = frequency_response(data, ["da"], ["p"], band=(0.1, 1.5), points=40, window_s=7.5)
    out = ROOT / "out" / "frequency"
    out.mkdir(parents=True, exist_ok=True)
    save_figure(plot_bode(fr, model=tf, title="tfest_demo: p / da"), out / "tfest_demo_bode.png")
    print("->", save_figure(plot_transfer_check(tf), out / "tfest_demo_time_check.png"))


if __name__ == "__main__":
    main()
