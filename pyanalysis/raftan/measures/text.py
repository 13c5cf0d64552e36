"""Number formatting shared by the measures' table rows and key numbers."""

from __future__ import annotations

import math
from typing import Any

__all__ = ["fmt", "nan_if_none", "BLANK", "with_scale"]

BLANK = ("", "", "")


def fmt(x: Any, spec: str = ".4g", unit: str = "") -> str:
    """``x`` formatted by ``spec`` with its unit, "-" for None."""
    if x is None:
        return "-"
    return f"{x:{spec}}{(' ' + unit) if unit else ''}"


def nan_if_none(x: float | None) -> float:
    """A JSON number back as a float: null (NaN when measured) as NaN."""
    return math.nan if x is None else x


def with_scale(x: float | None, scale: Any, natural: str) -> str:
    """``x`` in natural units, and in the scale's unit beside when it is not natural."""
    if x is None:
        return "-"
    return f"{x:.4g} {natural}" + ("" if scale.natural else f" = {scale(x):.4g} {scale.unit}")
