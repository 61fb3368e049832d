"""Results: time series (:class:`Result`), the measured-data CSV, metrics, files and plots."""

from .result import Result, as_result
from .csvio import read_csv, write_csv, result_channels
from .atomic import atomic_open, atomic_write_bytes, atomic_write_text

__all__ = ["Result", "as_result", "read_csv", "write_csv", "result_channels", "atomic_open",
           "atomic_write_bytes", "atomic_write_text"]
