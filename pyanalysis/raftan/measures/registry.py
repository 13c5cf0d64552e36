"""The registry of measures: what one analysed quantity declares, in one place.

A :class:`Measure` is one stage of the analysis pipeline (after MDAnalysis's analysis
classes and LAMMPS's style table): its name, its :class:`Setting` s (default, type, range,
help and unit: the CLI options and the ``[analysis]`` table of a sweep file are made from
them), its ``compute`` step, its JSON :class:`Block` s (each with the documentation of its
keys: docs/analysis.md's JSON section is generated from them), its rows of the summary
table and of the plot's key numbers, and its :class:`Column` s of the study tables
(results.csv). :func:`register` adds one; every consumer iterates :func:`measures`, so a new
quantity is one estimator and one entry.

This module knows nothing of the stages themselves (:mod:`raftan.measures.builtin`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

__all__ = ["Setting", "Block", "Column", "Row", "Measure", "register", "unregister",
           "measures", "measure", "settings_table", "block_order", "columns",
           "json_keys_markdown", "with_json_keys", "path_value"]

# A summary-table row: (name, value, what it is); ("", "", "") is a blank line.
Row = tuple[str, str, str]


@dataclass(frozen=True)
class Setting:
    """One analysis setting. ``default`` fixes its type (int, float or bool); ``low`` and
    ``high`` bound it (``low_open``/``high_open``: the bound is excluded); ``unit`` is that
    of its value ("d", "deg", "" for a number); ``option`` is False for a setting without a
    CLI option; ``per_frame`` marks the settings that find one frame's band edges and
    cracks on their own (``raftan export``'s options)."""

    name: str
    default: Any
    help: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    option: bool = True
    per_frame: bool = False

    @property
    def kind(self) -> type:
        return type(self.default)

    @property
    def flag(self) -> str:
        """The CLI option, ``--name-with-dashes``."""
        return "--" + self.name.replace("_", "-")


@dataclass(frozen=True)
class Block:
    """One top-level entry of the analysis JSON: ``make(results)`` gives its value;
    ``doc`` is its part of docs/analysis.md's key list (Markdown lines "- `key`: what it
    is", children as dotted keys); ``after`` places it after another block (the order of
    the document as it has been), else it follows the blocks before it."""

    key: str
    make: Callable[[Any], Any]
    doc: str
    after: str | None = None


@dataclass(frozen=True)
class Column:
    """One column of a study table: ``path`` is the dotted key of its value in the
    analysis JSON (:func:`path_value`; an index such as ``series.time.-1`` picks a list
    entry); ``unit`` that of the value; ``sweep`` False keeps it out of a sweep's
    results.csv (a column only other tables select by name); ``after`` places it after
    another column."""

    name: str
    path: str
    unit: str = ""
    sweep: bool = True
    after: str | None = None


@dataclass(frozen=True)
class Measure:
    """One stage of the analysis. ``compute(context)`` measures on the trajectory and
    stores its output as ``context.results.detail[name]``; ``restore(results)`` rebuilds
    that output from the JSON blocks of a stored analysis (None: it cannot be); ``summary``
    and ``key_numbers`` give its rows of the summary table and of the plot's key numbers
    (``key_numbers(results, length_scale, time_scale)``). ``applies(trajectory)``, when
    given, limits the measure to the trajectories it is True for (the band's stress to the
    files with ``run.stress``): on the others it does not run, its output is None and its
    blocks are left out of the JSON, which is then what it would be without the measure.
    Such a measure has no settings: they would be in every file's ``settings``."""

    name: str
    compute: Callable[[Any], None] | None = None
    settings: tuple[Setting, ...] = ()
    blocks: tuple[Block, ...] = ()
    summary: Callable[[Any], list[Row]] | None = None
    key_numbers: Callable[[Any, Any, Any], list[tuple[str, str]]] | None = None
    columns: tuple[Column, ...] = ()
    restore: Callable[[Any], Any] | None = None
    applies: Callable[[Any], bool] | None = None


_REGISTRY: list[Measure] = []


def register(m: Measure) -> Measure:
    """Append ``m`` to the pipeline (it runs after, and sees the output of, every measure
    registered before it); ValueError when its name, a setting, a block or a column is
    already taken, or when it applies to some trajectories only and has settings."""
    if m.applies is not None and m.settings:
        raise ValueError(f"measure {m.name}: a measure for some trajectories only (applies) "
                         "has no settings")
    taken = {
        "measure": {x.name for x in _REGISTRY},
        "setting": {s.name for x in _REGISTRY for s in x.settings},
        "block": {b.key for x in _REGISTRY for b in x.blocks},
        "column": {c.name for x in _REGISTRY for c in x.columns},
    }
    mine = {"measure": [m.name], "setting": [s.name for s in m.settings],
            "block": [b.key for b in m.blocks], "column": [c.name for c in m.columns]}
    for what, names in mine.items():
        clash = [n for n in names if n in taken[what]]
        if clash:
            raise ValueError(f"measure {m.name}: {what} {', '.join(clash)} already registered")
    _REGISTRY.append(m)
    return m


def unregister(name: str) -> None:
    """Remove the measure ``name`` (a test's toy measure); KeyError if there is none."""
    _REGISTRY.remove(measure(name))


def measures() -> tuple[Measure, ...]:
    """The registered measures, in pipeline order."""
    return tuple(_REGISTRY)


def measure(name: str) -> Measure:
    """The registered measure ``name``; KeyError if there is none."""
    for m in _REGISTRY:
        if m.name == name:
            return m
    raise KeyError(name)


def settings_table() -> dict[str, Setting]:
    """Every measure's settings by name, in pipeline order."""
    return {s.name: s for m in _REGISTRY for s in m.settings}


def _placed(items: list[Any], key: Callable[[Any], str]) -> list[Any]:
    """``items`` in order, each with an ``after`` moved to just after the item it names."""
    out = [x for x in items if not x.after]
    for x in (x for x in items if x.after):
        at = [key(y) for y in out].index(x.after)
        out.insert(at + 1, x)
    return out


def block_order(leave_out: tuple[str, ...] = ()) -> list[Block]:
    """Every block in the order of the JSON document, but those of the measures named in
    ``leave_out`` (measures that did not apply: :attr:`Measure.applies`; no other block may
    be placed after theirs)."""
    return _placed([b for m in _REGISTRY if m.name not in leave_out for b in m.blocks],
                   lambda b: b.key)


def columns(sweep_only: bool = False) -> list[Column]:
    """Every column in table order (``sweep_only``: those of a sweep's results.csv)."""
    cols = _placed([c for m in _REGISTRY for c in m.columns], lambda c: c.name)
    return [c for c in cols if c.sweep or not sweep_only]


def json_keys_markdown() -> str:
    """The key list of docs/analysis.md's "JSON keys" section, block by block."""
    return "\n".join(b.doc.strip("\n") for b in block_order()) + "\n"


def path_value(doc: dict[str, Any], path: str) -> Any:
    """The value at dotted ``path`` in a JSON document (a part that is an integer indexes
    a list, -1 the last entry); None where a part is missing or null."""
    node: Any = doc
    for part in path.split("."):
        if isinstance(node, dict):
            node = node.get(part)
        elif isinstance(node, list) and node and part.lstrip("-").isdigit():
            node = node[int(part)] if -len(node) <= int(part) < len(node) else None
        else:
            return None
        if node is None:
            return None
    return node


def with_json_keys(text: str) -> str:
    """docs/analysis.md's ``text`` with the key list of its "JSON keys" section (its first
    run of "- " lines up to a blank line) replaced by :func:`json_keys_markdown`."""
    head, sep, rest = text.partition("\n## JSON keys\n")
    if not sep:
        raise ValueError('no "## JSON keys" section')
    start = rest.index("\n- `") + 1
    end = rest.find("\n\n", start)
    end = len(rest) if end < 0 else end + 1
    return head + sep + rest[:start] + json_keys_markdown() + rest[end:]
