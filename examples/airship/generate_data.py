"""Write the simulated Lotte flights of chapter 6 that the case files of this folder read.

Run from the project root: ``.venv/bin/python examples/airship/generate_data.py [FOLDER]``
(default ``examples/airship/data``). Each flight is seeded (:data:`flight.FLIGHTS`), so
the files are the same on every run.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from flight import write_flights  # noqa: E402

if __name__ == "__main__":
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent / "data"
    for name, fl in write_flights(folder).items():
        print(f"{folder / name}.csv  {fl.data.n_samples} samples, 3-2-1-1 step "
              f"{fl.step_time:.2f} s")
