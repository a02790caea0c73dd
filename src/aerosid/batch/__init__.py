"""Many flights at once: one case over many data files or segments, on Dask.

:func:`run_batch` runs resumable, isolated items (:mod:`aerosid.batch.run`);
:mod:`aerosid.batch.fleet` turns their outcomes into the fleet table, trends
against flight condition and outliers.
"""

from aerosid.batch.fleet import CONDITIONS, FleetTrend, ItemOutcome, fleet_rows, fleet_trend
from aerosid.batch.run import BatchItem, BatchResult, item_key, run_batch

__all__ = ["CONDITIONS", "BatchItem", "BatchResult", "FleetTrend", "ItemOutcome",
           "fleet_rows", "fleet_trend", "item_key", "run_batch"]
