"""Fault datasets from sweeps: ``hil dataset export SWEEP_DIR --format parquet|hdf5|csv``.

A finished sweep (its ``index.parquet`` and one bag per run) becomes a labelled data set a fault
detector is trained and tested on, loadable with pandas / pyarrow / h5py and no project code:

- :mod:`~hil_campaigns.dataset.columns`: one table per sensor instance, a row per sample (case id,
  split, time, the per-sample fault labels, the faulted channels, truth and DUT estimate aligned
  previous-in-time), every column's type, unit, frame and meaning;
- :mod:`~hil_campaigns.dataset.cases`: the case index (fault type, flight status, magnitude, onset,
  seed, outcome, the sweep's parameters and run summary) and the seeded, stratified split by case;
- :mod:`~hil_campaigns.dataset.sinks`: Parquet, CSV and HDF5 writers, case by case;
- :mod:`~hil_campaigns.dataset.card`: the dataset card (JSON and markdown);
- :mod:`~hil_campaigns.dataset.export`: :func:`export_dataset`, the whole export.
"""

from hil_campaigns.dataset.cases import SPLITS, assign_splits, fault_type
from hil_campaigns.dataset.columns import Column, sensor_columns
from hil_campaigns.dataset.export import CASE_TABLE, ExportResult, export_dataset
from hil_campaigns.dataset.sinks import FORMATS

__all__ = ["CASE_TABLE", "FORMATS", "SPLITS", "Column", "ExportResult", "assign_splits", "export_dataset",
           "fault_type", "sensor_columns"]
