"""raftan's measures: the registry (:mod:`.registry`), the settings, the Results, and the
built-in stages, registered in pipeline order on import (:mod:`.band`, then
:mod:`.cracking`, then :mod:`.mechanics`)."""

from . import band, cracking, mechanics  # noqa: F401  (registers the built-in measures, in order)
from .registry import Block, Column, Measure, Setting, measures, register, unregister
from .results import Results
from .settings import Settings, settings_of

__all__ = ["Block", "Column", "Measure", "Setting", "measures", "register", "unregister",
           "Results", "Settings", "settings_of"]
