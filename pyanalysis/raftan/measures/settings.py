"""The analysis settings: one value per :class:`~raftan.measures.registry.Setting` of the
registered measures (lengths in d, angles in degrees), and ``progress``."""

from __future__ import annotations

from typing import Any

from .registry import settings_table

__all__ = ["Settings", "settings_of"]


class Settings:
    """Analysis parameters, one attribute per registered setting (its default unless
    given), in pipeline order, then ``progress`` (progress bars on stderr; not a measure's
    setting, so no CLI option of the analysis options). TypeError for a name no measure
    declares."""

    def __init__(self, **values: Any) -> None:
        names = [*settings_table(), "progress"]
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise TypeError(f"Settings: no setting {', '.join(unknown)} (expected one of "
                            f"{', '.join(names)})")
        table = settings_table()
        vals = {k: values.get(k, table[k].default) for k in table}
        vals["progress"] = bool(values.get("progress", False))
        object.__setattr__(self, "_values", vals)

    def __getattr__(self, name: str) -> Any:
        try:
            return self.__dict__["_values"][name]
        except KeyError:
            raise AttributeError(f"Settings has no setting {name!r}") from None

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("Settings are read-only: make new ones, Settings(**values)")

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Settings) and self._values == other._values

    def __repr__(self) -> str:
        return "Settings(" + ", ".join(f"{k}={v!r}" for k, v in self._values.items()) + ")"

    def as_dict(self) -> dict[str, Any]:
        """Every setting by name (the JSON's ``settings``), ``progress`` last."""
        return dict(self._values)


def settings_of(doc: dict[str, Any]) -> Settings:
    """The :class:`Settings` an analysis JSON was made with (keys it lacks at their
    defaults, keys this raftan no longer knows left out)."""
    known = {*settings_table(), "progress"}
    return Settings(**{k: v for k, v in (doc.get("settings") or {}).items() if k in known})
