"""`skitter report`: a run folder's plots (`plots.py`) and its report page (`page.py`)."""

from skitter.report.write import write_report

__all__ = ["write_report"]
