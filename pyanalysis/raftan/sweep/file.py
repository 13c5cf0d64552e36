"""The sweep file of ``raftan sweep``: a base INI, a grid of raftbox parameters, fixed
overrides and analysis settings; validated against raftbox's own key table.

A sweep file is TOML::

    base = "quick.ini"                 # raftbox INI, relative to this file
    description = "free text"          # optional
    [grid]                             # every combination of these values is one point
    system.phi_init = [0.2, 0.3, 0.4]
    surfactant.dgamma = [3, 6]
    system.seed = [1, 2]
    [set]                              # optional: the same value for every point
    system.radius = 80
    [analysis]                         # optional: raftan.analysis.Settings fields
    crack_stride = 2
    [reproduce]                        # optional: raftan reproduce's report settings
    phi_init_shown = 0.4               # (raftan.sweep.report_settings.ReportSettings)
    [centre]                           # optional: grid values every variant starts from
    surfactant.dgamma = 3
    system.phi_init = 0.3
    [variants.harmonic]                # optional: named one-factor variants
    forces.attraction_law = "harmonic"
    [variants.big]
    system.radius = 400
    system.seed = 1

A variant is the centre with its own values on top (over [set] and the base INI too); it
runs once per combination of the grid keys neither it nor [centre] gives (above: the seeds,
so "harmonic,seed=1" and "harmonic,seed=2", and "big" once). Variant names are letters,
digits and ``-_.+``, so no folder name of a variant is one of the grid's (which hold "=");
a name with a dot is quoted, ``[variants."friction-0.5"]``, as TOML reads a bare dot as a
subtable.

Keys are raftbox's ``section.key`` names (``raftbox --print-defaults`` lists them); TOML
reads ``system.phi_init`` as a dotted key, and ``[grid.system]`` tables or quoted
``"system.phi_init"`` keys mean the same. Every problem raises :class:`SweepError` with a
one-line message naming the file and the key, before anything is run.
"""

from __future__ import annotations

import configparser
import dataclasses
import itertools
import math
import os
import re
import shutil
import subprocess
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import quote

from ..analysis import Settings
from ..build_info import locate_raftbox, raftbox_candidates
from ..measures.registry import settings_table
from .report_settings import ReportSettings

__all__ = ["SweepError", "KeySpec", "RaftboxKeys", "Point", "Sweep", "find_raftbox",
           "load_sweep", "value_text"]

TOP_LEVEL = ("base", "description", "grid", "set", "analysis", "reproduce", "centre",
             "variants")
# The sweep names every trajectory itself (DIR/points/NAME/run.h5).
RESERVED = ("run.output",)
ANALYSIS_FIELDS = tuple(settings_table())
REPORT_FIELDS = tuple(f.name for f in dataclasses.fields(ReportSettings))


class SweepError(Exception):
    """A sweep that cannot be run as written; the message is one line."""


@dataclass(frozen=True)
class KeySpec:
    """One raftbox parameter as ``raftbox --print-defaults`` describes it.

    ``kind`` is number, integer, bool, choice or text; ``low``/``high`` bound numbers and
    integers (``low_open``: the lower bound is excluded); ``choices`` lists a choice's
    values; ``default`` is the default as raftbox prints it.
    """

    section: str
    key: str
    kind: str
    default: str
    expected: str
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    choices: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return f"{self.section}.{self.key}"

    def check(self, text: str) -> str | None:
        """Why raftbox would refuse ``text`` for this key, or None when it accepts it."""
        if self.kind == "number":
            try:
                x = float(text)
            except ValueError:
                return "not a number"
            if not math.isfinite(x):
                return "not a number"
            if (x <= self.low if self.low_open else x < self.low) or x > self.high:
                return "out of range"
        elif self.kind == "integer":
            if not re.fullmatch(r"[+-]?\d+", text.strip()):
                return "not an integer"
            if not self.low <= int(text) <= self.high:
                return "out of range"
        elif self.kind == "bool":
            if text not in ("true", "false", "1", "0", "yes", "no"):
                return "not a boolean"
        elif self.kind == "choice":
            if text not in self.choices:
                return "unknown choice"
        elif text == "":
            return "empty value"
        return None

    def same(self, text: str, stored: Any) -> bool:
        """Whether the value ``stored`` in a trajectory's /parameters is ``text``."""
        try:
            if self.kind == "number":
                return float(text) == float(stored)
            if self.kind == "integer":
                return int(text) == int(stored)
            if self.kind == "bool":
                return (text in _TRUE) == bool(int(stored))
        except (TypeError, ValueError):
            return False
        return str(text) == str(stored)


    def is_default(self, text: str) -> bool:
        """Whether ``text`` is this key's default value."""
        if self.kind == "bool":
            return (text in _TRUE) == (self.default in _TRUE)
        return self.same(text, self.default)


_TRUE = ("true", "1", "yes")
_RANGE_NUMBER = re.compile(r"a number in ([\[(])([^,]+), ([^\]]+)\]")
_RANGE_INTEGER = re.compile(r"an integer in \[([^,]+), ([^\]]+)\]")


def _spec(section: str, key: str, default: str, expected: str) -> KeySpec:
    if m := _RANGE_NUMBER.fullmatch(expected):
        return KeySpec(section, key, "number", default, expected, float(m[2]), float(m[3]),
                       m[1] == "(")
    if m := _RANGE_INTEGER.fullmatch(expected):
        return KeySpec(section, key, "integer", default, expected, float(m[1]), float(m[2]))
    if expected == "true or false":
        return KeySpec(section, key, "bool", default, expected)
    if expected.startswith("one of "):
        return KeySpec(section, key, "choice", default, expected,
                       choices=tuple(expected[len("one of "):].split("|")))
    return KeySpec(section, key, "text", default, expected)


class RaftboxKeys:
    """raftbox's parameter table, read from ``raftbox --print-defaults``.

    Each key is preceded there by a comment ``; what [unit]; RANGE`` whose last part says
    which values raftbox accepts; a form this reader does not know is kept as free text
    (raftbox itself still checks it when the point runs).
    """

    def __init__(self, specs: list[KeySpec]) -> None:
        self.specs = {s.name: s for s in specs}
        self.sections = sorted({s.section for s in specs})

    @classmethod
    def from_defaults(cls, text: str) -> "RaftboxKeys":
        specs: list[KeySpec] = []
        section = ""
        comment = ""
        for line in text.splitlines():
            line = line.strip()
            if line.startswith(";"):
                comment = line
            elif m := re.fullmatch(r"\[(.+)\]", line):
                section = m[1]
            elif "=" in line and section:
                key, value = (s.strip() for s in line.split("=", 1))
                expected = comment.rsplit("; ", 1)[-1] if "; " in comment else ""
                specs.append(_spec(section, key, value, expected))
                comment = ""
        if not specs:
            raise SweepError("raftbox --print-defaults printed no parameter")
        return cls(specs)

    @classmethod
    def from_raftbox(cls, raftbox: str) -> "RaftboxKeys":
        try:
            out = subprocess.run([raftbox, "--print-defaults"], capture_output=True, text=True,
                                 timeout=60)
        except OSError as exc:
            raise SweepError(f"{raftbox}: cannot run ({exc.strerror or exc})") from None
        if out.returncode != 0:
            raise SweepError(f"{raftbox} --print-defaults failed (exit {out.returncode})")
        return cls.from_defaults(out.stdout)

    def lookup(self, name: str, where: str) -> KeySpec:
        """The spec of ``section.key``; raises SweepError naming ``where`` otherwise."""
        section, _, key = name.partition(".")
        if name in self.specs:
            return self.specs[name]
        if not key or "." in key:
            raise SweepError(f"{where}: {name}: not a section.key name (expected e.g. "
                             f"system.phi_init; see raftbox --print-defaults)")
        if section not in self.sections:
            raise SweepError(f"{where}: {name}: unknown section (got [{section}], expected one "
                             f"of {' '.join('[' + s + ']' for s in self.sections)})")
        keys = ", ".join(s.key for s in self.specs.values() if s.section == section)
        raise SweepError(f"{where}: {name}: unknown key of [{section}] (expected one of {keys})")


def find_raftbox(option: str | None) -> str:
    """The raftbox executable: ``option`` (--raftbox) when given, else the first executable of
    :func:`~raftan.build_info.raftbox_candidates` (this environment's, the checkout's, PATH's;
    docs/install.md#which-raftbox-raftan-runs)."""
    if option:
        path = shutil.which(option) if os.sep not in option else option
        if not path or not os.path.isfile(path) or not os.access(path, os.X_OK):
            raise SweepError(f"--raftbox {option}: not an executable file")
        return os.path.abspath(path)
    found = locate_raftbox()
    if found is not None:
        return os.path.abspath(found[1])
    looked = ", ".join(str(path) for _, path in raftbox_candidates() if path is not None)
    raise SweepError(f"raftbox not found (not at {looked} nor on PATH; pip install the raftbox "
                     f"wheel, build it with make, or give --raftbox PATH)")


def value_text(value: Any) -> str:
    """A TOML value as raftbox reads it on ``--set`` (floats in their shortest exact form)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


@dataclass(frozen=True)
class Point:
    """One run of the sweep: the grid values (``section.key`` -> raftbox text), in grid
    order, and the folder name made from them. A variant's point also holds the variant's
    values (after the grid keys) and its name in ``variant``."""

    values: tuple[tuple[str, str], ...]
    name: str
    variant: str = ""


@dataclass
class Sweep:
    """A validated sweep file.

    ``base``: absolute path of the base INI; ``grid``: (section.key, values as text) in
    file order; ``fixed``: (section.key, text) applied to every point; ``settings``: the
    analysis settings; ``report``: raftan reproduce's settings (they do not touch the
    runs); ``centre``: (section.key, text) of grid keys the variants start from;
    ``variants``: (name, [(section.key, text)]) in file order; ``expected(point)`` gives a
    point's full resolved configuration.
    """

    path: str
    base: str
    description: str
    grid: list[tuple[str, list[str]]]
    fixed: list[tuple[str, str]]
    settings: Settings
    keys: RaftboxKeys
    base_values: dict[str, str]
    report: ReportSettings = ReportSettings()
    centre: list[tuple[str, str]] = dataclasses.field(default_factory=list)
    variants: list[tuple[str, list[tuple[str, str]]]] = dataclasses.field(default_factory=list)

    def _labels(self) -> dict[str, str]:
        names = [k for k, _ in self.grid]
        bare = [k.partition(".")[2] for k in names]
        # Bare key names read better; the full name only where two sections share a key.
        return {k: b if bare.count(b) == 1 else k for k, b in zip(names, bare)}

    def points(self) -> list[Point]:
        """The grid's points, then each variant's."""
        label = self._labels()
        out = []
        for combo in itertools.product(*(v for _, v in self.grid)):
            values = tuple((k, t) for (k, _), t in zip(self.grid, combo))
            name = ",".join(f"{label[k]}={quote(t, safe='-._+')}" for k, t in values)
            out.append(Point(values=values, name=name))
        for variant, own in self.variants:
            pinned = dict(self.centre) | {k: t for k, t in own if k in label}
            free = [(k, v) for k, v in self.grid if k not in pinned]
            extra = [(k, t) for k, t in own if k not in label]
            for combo in itertools.product(*(v for _, v in free)):
                swept = dict(zip((k for k, _ in free), combo))
                grid_values = [(k, pinned.get(k, swept.get(k))) for k, _ in self.grid]
                name = ",".join([variant] + [f"{label[k]}={quote(swept[k], safe='-._+')}"
                                             for k, _ in free])
                out.append(Point(values=tuple(grid_values + extra), name=name,
                                 variant=variant))
        return out

    def variant_keys(self) -> list[str]:
        """The keys the variants set beyond the grid, in file order."""
        grid = {k for k, _ in self.grid}
        out: list[str] = []
        for _, own in self.variants:
            out += [k for k, _ in own if k not in grid and k not in out]
        return out

    def overrides(self, point: Point) -> list[tuple[str, str]]:
        """The ``--set`` values of a point: the fixed ones, then its grid values."""
        return list(self.fixed) + list(point.values)

    def expected(self, point: Point) -> dict[str, str]:
        """Every raftbox key (run.output excepted) -> the value the point runs with, as text:
        raftbox's default, overridden by the base INI, the fixed values and the grid."""
        conf = {name: s.default for name, s in self.keys.specs.items() if name not in RESERVED}
        conf.update({k: v for k, v in self.base_values.items() if k not in RESERVED})
        conf.update(dict(self.overrides(point)))
        return conf


def _flatten(table: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    """Nested TOML tables to (dotted name, value) pairs, in file order."""
    out = []
    for k, v in table.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.extend(_flatten(v, name + "."))
        else:
            out.append((name, v))
    return out


def _scalar(value: Any) -> bool:
    return isinstance(value, (str, int, float, bool))


def _read_base(path: str, keys: RaftboxKeys, where: str) -> dict[str, str]:
    """The base INI's values (section.key -> text), checked as raftbox would."""
    parser = configparser.ConfigParser(interpolation=None, comment_prefixes=(";", "#"),
                                       inline_comment_prefixes=(";", "#"), strict=True)
    parser.optionxform = str  # raftbox keys are case sensitive (surfactant.K)
    try:
        with open(path, encoding="utf-8") as fh:
            parser.read_file(fh)
    except OSError as exc:
        raise SweepError(f"{where}: base: cannot read {path} ({exc.strerror or exc})") from None
    except (configparser.Error, UnicodeDecodeError) as exc:
        raise SweepError(f"{path}: not an INI file raftbox reads "
                         f"({' '.join(str(exc).split())})") from None
    values = {}
    for section in parser.sections():
        for key, text in parser.items(section):
            name = f"{section}.{key}"
            spec = keys.lookup(name, path)
            why = spec.check(text)
            if why:
                raise SweepError(f"{path}: {name}: {why} (got \"{text}\", expected "
                                 f"{spec.expected})")
            values[name] = text
    return values


def _checked(keys: RaftboxKeys, where: str, name: str, value: Any) -> str:
    if name in RESERVED:
        raise SweepError(f"{where}: {name}: set by the sweep (each point writes "
                         f"DIR/points/NAME/run.h5)")
    spec = keys.lookup(name, where)
    if not _scalar(value):
        raise SweepError(f"{where}: {name}: not a single value (got {value!r})")
    text = value_text(value)
    why = spec.check(text)
    if why:
        raise SweepError(f"{where}: {name}: {why} (got {value!r}, expected {spec.expected})")
    return text


def _table_values(path: str, table: str, given: dict[str, Any], defaults: Any,
                  fields: tuple[str, ...]) -> dict[str, Any]:
    """The values of a settings table, each checked against the type of its default."""
    values: dict[str, Any] = {}
    for name, value in _flatten(given):
        if name not in fields:
            raise SweepError(f"{path}: {table}: {name}: unknown setting (expected one of "
                             f"{', '.join(fields)})")
        want = type(getattr(defaults, name))
        if want is str:
            ok = isinstance(value, str) and value != ""
        else:
            ok = not isinstance(value, bool) and isinstance(value, (int, float)) and (
                want is not int or isinstance(value, int))
        if not ok:
            raise SweepError(f"{path}: {table}: {name}: expected {want.__name__} "
                             f"(got {value!r})")
        values[name] = want(value)
    return values


def _read_grid(doc: dict[str, Any], path: str, keys: RaftboxKeys
               ) -> list[tuple[str, list[str]]]:
    """[grid] of a sweep file: each key with its values as raftbox text, checked (a
    value given twice is refused)."""
    grid: list[tuple[str, list[str]]] = []
    where = f"{path}: grid"
    for name, values in _flatten(doc.get("grid", {})):
        if not isinstance(values, list):
            values = [values]
        if not values:
            raise SweepError(f"{where}: {name}: empty list of values")
        texts = [_checked(keys, where, name, v) for v in values]
        spec = keys.specs[name]
        for i, t in enumerate(texts):
            if any(spec.same(t, u) for u in texts[:i]):
                raise SweepError(f"{where}: {name}: value {t} given twice")
        grid.append((name, texts))
    return grid


def load_sweep(path: str | os.PathLike, keys: RaftboxKeys) -> Sweep:
    """Read and validate a sweep file; raises :class:`SweepError` on any problem."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except OSError as exc:
        raise SweepError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise SweepError(f"{path}: not valid TOML ({' '.join(str(exc).split())})") from None

    for k in doc:
        if k not in TOP_LEVEL:
            raise SweepError(f"{path}: {k}: unknown key (expected one of {', '.join(TOP_LEVEL)})")
    base = doc.get("base")
    if not isinstance(base, str) or not base:
        raise SweepError(f"{path}: base: missing (expected the path of a raftbox INI file)")
    base_path = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(path)), base))
    if not os.path.isfile(base_path):
        raise SweepError(f"{path}: base: no such file ({base_path})")
    description = doc.get("description", "")
    if not isinstance(description, str):
        raise SweepError(f"{path}: description: not a string")
    for table in ("grid", "set", "analysis", "reproduce"):
        if table in doc and not isinstance(doc[table], dict):
            raise SweepError(f"{path}: {table}: not a table (expected [{table}])")

    grid = _read_grid(doc, path, keys)
    if not grid:
        raise SweepError(f"{path}: grid: empty (expected [grid] with at least one "
                         f"section.key = [values])")

    fixed: list[tuple[str, str]] = []
    in_grid = {k for k, _ in grid}
    for name, value in _flatten(doc.get("set", {})):
        if name in in_grid:
            raise SweepError(f"{path}: set: {name}: also in [grid] (give it in one place)")
        fixed.append((name, _checked(keys, f"{path}: set", name, value)))

    settings = _table_values(path, "analysis", doc.get("analysis", {}), Settings(),
                             ANALYSIS_FIELDS)
    report = _table_values(path, "reproduce", doc.get("reproduce", {}), ReportSettings(),
                           REPORT_FIELDS)
    centre, variants = _read_variants(doc, path, keys, grid)
    base_values = _read_base(base_path, keys, f"{path}")
    sweep = Sweep(path=path, base=base_path, description=description, grid=grid, fixed=fixed,
                  settings=Settings(**settings), keys=keys, base_values=base_values,
                  report=ReportSettings(**report), centre=centre, variants=variants)
    _refuse_repeats(sweep)
    return sweep


_VARIANT_NAME = re.compile(r"[A-Za-z0-9_.+-]+")


def _read_variants(doc: dict[str, Any], path: str, keys: RaftboxKeys,
                   grid: list[tuple[str, list[str]]]
                   ) -> tuple[list[tuple[str, str]], list[tuple[str, list[tuple[str, str]]]]]:
    """[centre] and [variants.NAME] of a sweep file, checked."""
    in_grid = {k for k, _ in grid}
    for table in ("centre", "variants"):
        if table in doc and not isinstance(doc[table], dict):
            raise SweepError(f"{path}: {table}: not a table (expected [{table}])")
    centre = []
    for name, value in _flatten(doc.get("centre", {})):
        if name not in in_grid:
            raise SweepError(f"{path}: centre: {name}: not a [grid] key (the centre pins grid "
                             f"values; give other values in [set] or a variant)")
        centre.append((name, _checked(keys, f"{path}: centre", name, value)))
    variants = []
    for variant, table in doc.get("variants", {}).items():
        where = f"{path}: variants.{variant}"
        if not _VARIANT_NAME.fullmatch(variant):
            raise SweepError(f"{where}: not a variant name (expected letters, digits and -_.+)")
        if not isinstance(table, dict) or not table:
            raise SweepError(f"{where}: not a table of values (expected [variants.{variant}] "
                             f"with section.key = value lines)")
        variants.append((variant, [(name, _checked(keys, where, name, value))
                                   for name, value in _flatten(table)]))
    if centre and not variants:
        raise SweepError(f"{path}: centre: no [variants.NAME] to start from it")
    return centre, variants


def _refuse_repeats(sweep: Sweep) -> None:
    """Two points with one configuration would run the same simulation twice."""
    seen: dict[tuple, str] = {}
    for point in sweep.points():
        conf = tuple(sorted((k, sweep.keys.specs[k].kind, _canonical(sweep.keys.specs[k], t))
                            for k, t in sweep.expected(point).items()))
        if conf in seen:
            raise SweepError(f"{sweep.path}: {point.name}: the same configuration as "
                             f"{seen[conf]} (a variant must change something)")
        seen[conf] = point.name


def _canonical(spec: KeySpec, text: str) -> Any:
    """A value in a form that compares equal exactly when raftbox reads the same value."""
    if spec.kind == "number":
        return float(text)
    if spec.kind == "integer":
        return int(text)
    if spec.kind == "bool":
        return text in _TRUE
    return text
