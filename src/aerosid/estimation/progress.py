"""Console progress of iterative estimators (rich), on stderr.

Library functions take ``progress=None|bool``: None shows the display only when
stderr is a terminal, so scripts and tests stay silent; the CLI's ``--quiet``
passes False.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager


@contextmanager
def iteration_progress(method: str, enabled: bool | None):
    """Yield ``report(iteration, cost)``; shows a rich status line while enabled."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        yield lambda it, cost: None
        return
    from rich.console import Console

    console = Console(stderr=True)
    with console.status(f"{method}: starting") as status:
        def report(it: int, cost: float) -> None:
            status.update(f"{method}: iteration {it}, cost {cost:.6e}")
            console.print(f"{method}: iteration {it:3d}  cost {cost:.6e}", highlight=False)
        yield report
