"""Units for figures and movie captions: natural (d, tau) or SI (m, s with a prefix).

A :class:`Scale` multiplies a natural-unit value into the unit it names. With physical
units in the file (:attr:`raftan.io.Units.physical`) lengths and times are shown in metres
and seconds, with the SI prefix (m, mm, um; s, ms, us) that puts the run's largest value
between 1 and 1000; otherwise in d and tau.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

__all__ = ["Scale", "length_scale", "time_scale"]

_PREFIXES = ((1.0, ""), (1e-3, "m"), (1e-6, "\u00b5"), (1e-9, "n"))


@dataclass(frozen=True)
class Scale:
    """``value_in_unit = factor * natural_value``; ``unit`` as printed ("d", "mm", ...)."""

    factor: float
    unit: str
    natural: bool

    def __call__(self, x: Any) -> Any:
        return None if x is None else x * self.factor

    @property
    def ascii(self) -> str:
        """The unit in ASCII ("tau", "um"), for fonts without Greek letters."""
        return self.unit.replace("\u03c4", "tau").replace("\u00b5", "u")

    def label(self, quantity: str) -> str:
        """Axis label: ``quantity [unit]``."""
        return f"{quantity} [{self.unit}]"


def _si(factor: float, largest: float, base: str) -> Scale:
    top = abs(largest * factor)
    for scale, prefix in _PREFIXES:
        if top >= scale or scale == _PREFIXES[-1][0]:
            return Scale(factor / scale, prefix + base, False)
    raise AssertionError("unreachable")


def _physical(units: Mapping[str, Any] | Any, key: str) -> float | None:
    get = units.get if isinstance(units, Mapping) else (lambda k: getattr(units, k, None))
    physical = get("physical")
    value = get(key)
    return float(value) if physical and value else None


def length_scale(units: Mapping[str, Any] | Any, largest: float) -> Scale:
    """Scale for lengths; ``units`` is a :class:`raftan.io.Units` or its ``as_dict()``;
    ``largest`` the largest length to be shown, in d."""
    f = _physical(units, "length_m")
    return Scale(1.0, "d", True) if f is None else _si(f, largest, "m")


def time_scale(units: Mapping[str, Any] | Any, largest: float) -> Scale:
    """Scale for times (natural unit tau), as :func:`length_scale`."""
    f = _physical(units, "time_s")
    return Scale(1.0, "\u03c4", True) if f is None else _si(f, largest, "s")
