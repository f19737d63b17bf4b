"""Table sinks of the export, one per format, written case by case (a sweep never has to fit in memory).

Every table is handed over as pyarrow tables of one schema, one per case:

* ``parquet``: ``<table>.parquet``, one row group per case (pyarrow ``ParquetWriter``; string columns
  dictionary-encoded, so pandas reads them as categoricals);
* ``csv``: ``<table>.csv`` with a header line (pyarrow ``CSVWriter``);
* ``hdf5``: one file ``dataset.h5``, a group per table, a chunked, growing 1-D dataset per column
  (h5py; chunks of 16384 rows, gzip level 1 with shuffle, the filter every HDF5 reader has; strings
  variable-length UTF-8), each dataset's ``unit``, ``frame`` and ``description`` as attributes.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from hil_campaigns.dataset.columns import Column
from hil_campaigns.errors import CampaignError

__all__ = ["FORMATS", "Sinks", "arrow_schema"]

FORMATS = ("parquet", "hdf5", "csv")
_ARROW = {"str": pa.string(), "bool": pa.bool_(), "int64": pa.int64(), "float64": pa.float64()}


def arrow_schema(columns: Sequence[Column], dictionary: bool = True) -> pa.Schema:
    """The pyarrow schema of ``columns`` (strings dictionary-encoded unless ``dictionary`` is False),
    each field's unit, frame and description in its metadata."""
    fields = []
    for c in columns:
        typ = pa.dictionary(pa.int32(), pa.string()) if c.dtype == "str" and dictionary else _ARROW.get(c.dtype)
        if typ is None:
            raise CampaignError(f"column {c.name}: type {c.dtype!r} has no Arrow type")
        fields.append(pa.field(c.name, typ, metadata={"unit": c.unit, "frame": c.frame, "description": c.description}))
    return pa.schema(fields)


class Sinks:
    """The open writers of one export (``fmt`` one of :data:`FORMATS`) in ``out``."""

    H5_BLOCK_ROWS = 1 << 18

    def __init__(self, out: Path, fmt: str) -> None:
        if fmt not in FORMATS:
            raise CampaignError(f"--format: {fmt!r}; allowed: {', '.join(FORMATS)}", field="format")
        self.out, self.fmt = out, fmt
        self._writers: dict[str, Any] = {}
        self._columns: dict[str, Sequence[Column]] = {}
        self.rows: dict[str, int] = {}
        self._h5: Any = None
        self._pending: dict[str, list[pa.Table]] = {}
        if fmt == "hdf5":
            import h5py

            self._h5 = h5py.File(out / "dataset.h5", "w")

    def files(self) -> list[Path]:
        if self.fmt == "hdf5":
            return [self.out / "dataset.h5"]
        return [self.out / f"{name}.{self.fmt}" for name in self._writers]

    def write(self, name: str, columns: Sequence[Column], table: pa.Table) -> None:
        """Append ``table`` (of :func:`arrow_schema` of ``columns``) to table ``name``."""
        if name not in self._writers:
            self._open(name, columns, table.schema)
        self.rows[name] = self.rows.get(name, 0) + table.num_rows
        if self.fmt == "parquet":
            self._writers[name].write_table(table)
        elif self.fmt == "csv":
            self._writers[name].write_table(table.cast(arrow_schema(columns, dictionary=False)))
        else:  # HDF5: cases are gathered into blocks of H5_BLOCK_ROWS rows (few, large writes)
            pend = self._pending.setdefault(name, [])
            pend.append(table)
            if sum(t.num_rows for t in pend) >= self.H5_BLOCK_ROWS:
                self._write_h5(name)

    def _write_h5(self, name: str) -> None:
        pend = self._pending.pop(name, [])
        if not pend:
            return
        table = pa.concat_tables(pend, promote_options="permissive")
        group = self._writers[name]
        n0 = int(group.attrs["rows"])
        for c in self._columns[name]:
            ds = group[c.name]
            col = table.column(c.name)
            if c.dtype == "str":
                values: Any = np.asarray(col.cast(pa.string()).to_pylist(), dtype=object)
            else:
                values = col.to_numpy()
            ds.resize((n0 + table.num_rows,))
            ds[n0:] = values
        group.attrs["rows"] = n0 + table.num_rows

    def _open(self, name: str, columns: Sequence[Column], schema: pa.Schema) -> None:
        self._columns[name] = columns
        if self.fmt == "parquet":
            import pyarrow.parquet as pq

            self._writers[name] = pq.ParquetWriter(self.out / f"{name}.parquet", schema)
        elif self.fmt == "csv":
            import pyarrow.csv as pacsv

            self._writers[name] = pacsv.CSVWriter(self.out / f"{name}.csv", arrow_schema(columns, dictionary=False))
        else:
            import h5py

            group = self._h5.create_group(name)
            group.attrs["rows"] = 0
            for c in columns:
                dtype = h5py.string_dtype("utf-8") if c.dtype == "str" else np.dtype(c.dtype)
                ds = group.create_dataset(c.name, shape=(0,), maxshape=(None,), dtype=dtype, chunks=(16384,),
                                          compression="gzip", compression_opts=1, shuffle=c.dtype != "str")
                ds.attrs.update({"unit": c.unit, "frame": c.frame, "description": c.description})
            self._writers[name] = group

    def close(self) -> None:
        if self.fmt == "hdf5":
            if self._h5 is not None:
                for name in list(self._pending):
                    self._write_h5(name)
                self._h5.close()
                self._h5 = None
            return
        for w in self._writers.values():
            w.close()
