"""Rows as a pandas DataFrame, for the ``to_frame()`` of the patient's results (pandas is optional)."""

from __future__ import annotations

from typing import Any

__all__ = ["frame"]


def frame(rows: list[dict[str, Any]]):
    """``rows`` (one dict per row) as a pandas DataFrame; ImportError with the install line without pandas."""
    try:
        import pandas as pd
    except ImportError:
        raise ImportError("DataFrames need pandas: pip install 'mjgait[pandas]' (or pip install pandas)") from None
    return pd.DataFrame(rows)
