"""Case files: one identification described in a TOML file, run end to end.

This layer owns everything about case files; the estimators below it know no
files. :func:`load_case` parses and validates a case (:mod:`.schema`),
:func:`run_case` builds its model safely (:mod:`.models`), reads its data and
applies the data pipeline (:mod:`.data`, :mod:`.pipeline`), calls its method or
its stages through the registry (:mod:`.registry`, adapters in :mod:`.methods`)
and predicts its validation sets (:mod:`.run`); :func:`write_outputs` writes
result.json and report.html so they are replaced together (:mod:`.output`).

Registering a method (one line; the adapter turns a :class:`Job` into one call
of a pure estimator and is imported only when a case uses it)::

    from aerosid.cases.registry import register_method

    register_method("my_method", "mypackage.adapters:run_my_method",
                    needs_model=True, tables=("my_table",))

Registering a data-pipeline step (a public function ``step(data, **options)``
returning FlightData or a list of them; see :mod:`.pipeline`)::

    from aerosid.cases.pipeline import register_step

    register_step("px4_segments", "mypackage.steps:select_segments")

A model factory for case files is declared with :func:`aerosid.model_factory`
(see :mod:`.models` for what ``[model] source`` may name).
"""

from __future__ import annotations

from aerosid.cases.job import Job
from aerosid.cases.models import load_model
from aerosid.cases.output import write_outputs
from aerosid.cases.registry import register_method
from aerosid.cases.run import CaseRun, prepare, run_case
from aerosid.cases.schema import Case, load_case

__all__ = ["Case", "CaseRun", "Job", "load_case", "load_model", "prepare", "register_method",
           "run_case", "write_outputs"]
