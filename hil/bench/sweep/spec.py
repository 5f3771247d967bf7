"""Sweep files: a base scenario and the axes to vary, validated and expanded into points.

::

    [sweep]
    name = "robustness_francis"                      # optional, default: the file's stem
    description = "..."                              # optional
    scenario = "../scenarios/isolated_load_steps.toml"   # the base scenario, relative to this file
    seed = 1                                         # random axes: numpy Generator seed (default 0)
    samples = 20                                     # random draws per grid point (default 1)
    mode = "lockstep"                                # `hil-bench run --mode` of every point
    wall_timeout = 600.0                             # s, optional: `hil-bench run --wall-timeout` of every
    ready_timeout = 60.0                             #   point, `--ready-timeout` (slow or loaded workers)

    [axes]
    plant.penstock.static_head = [0.8, 0.9, 1.0, 1.1]        # grid: a list of values
    plant.penstock.T_w = {dist = "uniform", low = 1.0, high = 1.6}   # random: a distribution
    param.GOV_ALGO = [0, 1, 2]

Axis keys: ``scenario.<field>`` (a [scenario] field: duration, period, seed, speedup,
initial, plant, params; plant/params paths relative to the sweep file),
``event.<N>.<field>`` (a field of the N-th [[event]], 1-based as in scenario errors),
``param.<NAME>`` (a firmware parameter of the [param] table), ``plant.<section>.<key>``
(a plant-file key, dotted as in plant-file errors: ``plant.penstock.T_w``,
``plant.io.head.noise_std``).

Points: the Cartesian product of the grid axes (the first axis varies slowest), each
taken ``samples`` times; every random axis draws one value per point, in axis order,
from one ``numpy.random.default_rng(seed)`` (so the same file always gives the same
points). Distributions (scipy.stats): ``uniform`` (low, high), ``loguniform`` (low, high),
``normal`` (mean, std, optional low/high: truncated), ``triangular`` (low, mode, high),
``choice`` (values, optional weights).

Every problem is a ``SweepError`` whose message starts with ``file:line:``.
"""
from __future__ import annotations

import itertools
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

MODES = ("lockstep", "realtime")
SWEEP_KEYS = ("name", "description", "scenario", "seed", "samples", "mode", "wall_timeout", "ready_timeout")
SCENARIO_FIELDS = ("duration", "period", "seed", "speedup", "initial", "plant", "params")
PATH_FIELDS = ("plant", "params")
# distribution -> (required keys, optional keys)
DISTRIBUTIONS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "uniform": (("low", "high"), ()),
    "loguniform": (("low", "high"), ()),
    "normal": (("mean", "std"), ("low", "high")),
    "triangular": (("low", "mode", "high"), ()),
    "choice": (("values",), ("weights",)),
}
PARAM_NAME = re.compile(r"^[A-Z][A-Z0-9_]{0,15}$")  # firmware parameter names: <= 16 upper-case characters


class SweepError(ValueError):
    """A sweep file that cannot be run; the message starts with file:line."""


@dataclass(frozen=True)
class Distribution:
    """A seeded random axis: `draw(rng, n)` gives n values (Python floats, or the choice's values)."""

    name: str
    args: dict[str, Any]

    def draw(self, rng: np.random.Generator, n: int) -> list[Any]:
        from scipy import stats
        a = self.args
        if self.name == "choice":
            values = list(a["values"])
            p = None
            if "weights" in a:
                w = np.asarray(a["weights"], dtype=float)
                p = w / w.sum()
            picks = rng.choice(len(values), size=n, p=p)
            return [values[int(i)] for i in picks]
        if self.name == "uniform":
            dist = stats.uniform(loc=a["low"], scale=a["high"] - a["low"])
        elif self.name == "loguniform":
            dist = stats.loguniform(a["low"], a["high"])
        elif self.name == "normal":
            lo, hi = a.get("low", -math.inf), a.get("high", math.inf)
            if math.isinf(lo) and math.isinf(hi):
                dist = stats.norm(loc=a["mean"], scale=a["std"])
            else:
                dist = stats.truncnorm((lo - a["mean"]) / a["std"], (hi - a["mean"]) / a["std"],
                                       loc=a["mean"], scale=a["std"])
        else:  # triangular
            width = a["high"] - a["low"]
            dist = stats.triang((a["mode"] - a["low"]) / width, loc=a["low"], scale=width)
        return [float(v) for v in dist.rvs(size=n, random_state=rng)]

    def describe(self) -> str:
        return f"{self.name}(" + ", ".join(f"{k}={v!r}" for k, v in self.args.items()) + ")"


@dataclass(frozen=True)
class Axis:
    """One swept input. `target`: scenario (field,), event (index0, field), param (NAME,),
    plant (dotted section, key)."""

    key: str
    kind: str
    target: tuple
    line: int
    values: tuple[Any, ...] | None = None
    dist: Distribution | None = None

    @property
    def is_random(self) -> bool:
        return self.dist is not None

    def describe(self) -> str:
        if self.dist is not None:
            return self.dist.describe()
        return "[" + ", ".join(repr(v) for v in self.values) + "]"


@dataclass(frozen=True)
class Point:
    """One bench run of the sweep: `index` (the `point` column), its axis values."""

    index: int
    sample: int
    inputs: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Sweep:
    path: Path
    text: str
    name: str
    description: str
    scenario: Path
    seed: int
    samples: int
    mode: str
    axes: tuple[Axis, ...]
    line_of_scenario: int
    line_of_axes: int
    wall_timeout: float | None = None   # s, None: the bench's own budget
    ready_timeout: float | None = None  # s, None: the bench's default

    def run_options(self) -> list[str]:
        """The options of `hil-bench run` every point gets from the [sweep] table."""
        opts = ["--mode", self.mode]
        if self.wall_timeout is not None:
            opts += ["--wall-timeout", f"{self.wall_timeout:g}"]
        if self.ready_timeout is not None:
            opts += ["--ready-timeout", f"{self.ready_timeout:g}"]
        return opts

    @property
    def grid_axes(self) -> tuple[Axis, ...]:
        return tuple(a for a in self.axes if not a.is_random)

    @property
    def random_axes(self) -> tuple[Axis, ...]:
        return tuple(a for a in self.axes if a.is_random)

    def axis(self, key: str) -> Axis:
        return next(a for a in self.axes if a.key == key)

    def points(self) -> list[Point]:
        """Every point, in the order of the `point` column (see the module docstring)."""
        grid = list(itertools.product(*[a.values for a in self.grid_axes]))
        n = len(grid) * self.samples
        rng = np.random.default_rng(self.seed)
        draws = {a.key: a.dist.draw(rng, n) for a in self.random_axes}
        out = []
        for i in range(n):
            combo = grid[i // self.samples]
            inputs: dict[str, Any] = {}
            for a in self.axes:
                inputs[a.key] = draws[a.key][i] if a.is_random else combo[self.grid_axes.index(a)]
            out.append(Point(index=i, sample=i % self.samples, inputs=inputs))
        return out


# -- line numbers -----------------------------------------------------------------
_SEGMENT = re.compile(r"""\s*(?:"((?:[^"\\]|\\.)*)"|'([^']*)'|([A-Za-z0-9_-]+))\s*""")


def _key_path(text: str) -> tuple[list[str], str] | None:
    """Split `a.b."c" = rest` or a header body into (segments, rest after the key)."""
    segs: list[str] = []
    pos = 0
    while True:
        m = _SEGMENT.match(text, pos)
        if not m:
            return None
        segs.append(next(g for g in m.groups() if g is not None))
        pos = m.end()
        if pos < len(text) and text[pos] == ".":
            pos += 1
            continue
        return segs, text[pos:]


def key_lines(text: str) -> dict[tuple[str, ...], int]:
    """1-based line of every `key = value` and `[table]` of a TOML text, by full dotted path."""
    lines: dict[tuple[str, ...], int] = {}
    table: tuple[str, ...] = ()
    for number, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if not s or s.startswith("#"):
            continue
        if s.startswith("["):
            body = s[2:].split("]]")[0] if s.startswith("[[") else s[1:].split("]")[0]
            parsed = _key_path(body)
            if parsed:
                table = tuple(parsed[0])
                lines.setdefault(table, number)
            continue
        parsed = _key_path(raw)
        if parsed and parsed[1].lstrip().startswith("=") and not parsed[1].lstrip().startswith("=="):
            lines.setdefault(table + tuple(parsed[0]), number)
    return lines


# -- parsing ----------------------------------------------------------------------
def _finite(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


def _flatten(tree: dict[str, Any], prefix: tuple[str, ...] = ()) -> list[tuple[tuple[str, ...], Any]]:
    """Leaves of the [axes] table: a list (grid) or a table with `dist` (random); other tables nest."""
    out = []
    for k, v in tree.items():
        path = prefix + (k,)
        if isinstance(v, dict) and "dist" not in v:
            out += _flatten(v, path)
        else:
            out.append((path, v))
    return out


def _plant_target(parts: list[str], at: str) -> tuple[str, str]:
    """(section, key) of a plant-file axis, checked against the plant schema."""
    from hil.plant.config import SCHEMA
    for cut in range(len(parts) - 1, 0, -1):
        section = ".".join(parts[:cut])
        if section in SCHEMA:
            key = ".".join(parts[cut:])
            if key not in SCHEMA[section]:
                raise SweepError(f"{at}: the plant file's [{section}] has no key '{key}' "
                                 f"(known: {', '.join(sorted(SCHEMA[section]))})")
            return section, key
    raise SweepError(f"{at}: no plant-file section in {'.'.join(parts)!r} "
                     f"(known: {', '.join(sorted(SCHEMA))}; e.g. plant.penstock.T_w)")


def _target(key: str, at: str) -> tuple[str, tuple]:
    parts = key.split(".")
    kind = parts[0]
    if kind == "scenario":
        if len(parts) != 2 or parts[1] not in SCENARIO_FIELDS:
            raise SweepError(f"{at}: scenario axes are scenario.<field> with a field among "
                             f"{', '.join(SCENARIO_FIELDS)}, got {key!r}")
        return kind, (parts[1],)
    if kind == "event":
        if len(parts) != 3 or not parts[1].isdigit() or int(parts[1]) < 1 or parts[2] in ("", "action"):
            raise SweepError(f"{at}: event axes are event.<N>.<field> (N = 1 for the first [[event]], "
                             f"field e.g. t or value; not action), got {key!r}")
        return kind, (int(parts[1]) - 1, parts[2])
    if kind == "param":
        if len(parts) != 2 or not PARAM_NAME.match(parts[1]):
            raise SweepError(f"{at}: parameter axes are param.<NAME> (an upper-case firmware parameter "
                             f"name of <= 16 characters, e.g. param.GOV_ALGO), got {key!r}")
        return kind, (parts[1],)
    if kind == "plant":
        if len(parts) < 3:
            raise SweepError(f"{at}: plant axes are plant.<section>.<key>, e.g. plant.penstock.T_w, got {key!r}")
        return kind, _plant_target(parts[1:], at)
    raise SweepError(f"{at}: unknown axis {key!r}: an axis is scenario.<field>, event.<N>.<field>, "
                     "param.<NAME> or plant.<section>.<key>")


def _distribution(raw: dict[str, Any], at: str) -> Distribution:
    name = raw.get("dist")
    if name not in DISTRIBUTIONS:
        raise SweepError(f"{at}: dist must be one of {', '.join(DISTRIBUTIONS)}, got {name!r}")
    required, optional = DISTRIBUTIONS[name]
    for k in required:
        if k not in raw:
            raise SweepError(f"{at}: dist = {name!r} needs '{k}'")
    for k in raw:
        if k != "dist" and k not in required + optional:
            raise SweepError(f"{at}: dist = {name!r} has no field '{k}' (fields: {', '.join(required + optional)})")
    args = {k: raw[k] for k in required + optional if k in raw}
    if name == "choice":
        values = args["values"]
        if not isinstance(values, list) or not values:
            raise SweepError(f"{at}: choice needs a non-empty list 'values'")
        _check_values(values, at)
        if "weights" in args:
            w = args["weights"]
            if (not isinstance(w, list) or len(w) != len(values) or not all(_finite(x) and x >= 0 for x in w)
                    or sum(w) <= 0):
                raise SweepError(f"{at}: 'weights' must be {len(values)} non-negative numbers, not all 0")
        return Distribution(name, args)
    for k, v in args.items():
        if not _finite(v):
            raise SweepError(f"{at}: '{k}' must be a finite number, got {v!r}")
        args[k] = float(v)
    if name in ("uniform", "loguniform", "triangular") and not args["low"] < args["high"]:
        raise SweepError(f"{at}: needs low < high, got low = {args['low']:g}, high = {args['high']:g}")
    if name == "loguniform" and args["low"] <= 0:
        raise SweepError(f"{at}: loguniform needs low > 0, got {args['low']:g}")
    if name == "triangular" and not args["low"] <= args["mode"] <= args["high"]:
        raise SweepError(f"{at}: needs low <= mode <= high, got {args['low']:g}, {args['mode']:g}, {args['high']:g}")
    if name == "normal":
        if args["std"] <= 0:
            raise SweepError(f"{at}: std must be > 0, got {args['std']:g}")
        if args.get("low", -math.inf) >= args.get("high", math.inf):
            raise SweepError(f"{at}: needs low < high for a truncated normal")
    return Distribution(name, args)


def _check_values(values: list[Any], at: str) -> None:
    for v in values:
        if isinstance(v, str):
            continue
        if not _finite(v):
            raise SweepError(f"{at}: every value must be a finite number or a string, got {v!r}")
    if len({(type(v) is str, v) for v in values}) != len(values):
        raise SweepError(f"{at}: a value is listed twice: the same point would run twice")


def load_sweep(path: str | Path) -> Sweep:
    """Parse and validate the sweep file itself (the points are checked by check.py). Raises SweepError."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SweepError(f"{path}: cannot read sweep file: {exc.strerror or exc}") from exc
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{path}: not valid TOML: {exc}") from exc
    lines = key_lines(text)

    def at(*key: str) -> str:
        return f"{path}:{lines.get(tuple(key), lines.get(key[:1], 1))}"

    unknown = set(doc) - {"sweep", "axes"}
    if unknown:
        name = sorted(unknown)[0]
        raise SweepError(f"{at(name)}: unknown table [{name}]; a sweep file has [sweep] and [axes]")
    head = doc.get("sweep")
    if not isinstance(head, dict):
        raise SweepError(f"{path}:1: missing the [sweep] table (with scenario = the base scenario file)")
    for key in head:
        if key not in SWEEP_KEYS:
            raise SweepError(f"{at('sweep', key)}: [sweep] has an unknown field '{key}' (fields: {', '.join(SWEEP_KEYS)})")
    if "scenario" not in head or not isinstance(head["scenario"], str) or not head["scenario"]:
        raise SweepError(f"{at('sweep', 'scenario')}: [sweep] needs scenario = \"path/to/base.toml\" (relative to this file)")
    scenario = (path.parent / head["scenario"]).resolve()
    if not scenario.is_file():
        raise SweepError(f"{at('sweep', 'scenario')}: base scenario {scenario} does not exist")
    name = head.get("name", path.stem)
    if not isinstance(name, str) or not name:
        raise SweepError(f"{at('sweep', 'name')}: name must be a non-empty string")
    description = head.get("description", "")
    if not isinstance(description, str):
        raise SweepError(f"{at('sweep', 'description')}: description must be a string")
    seed = head.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SweepError(f"{at('sweep', 'seed')}: seed must be a non-negative integer, got {seed!r}")
    samples = head.get("samples", 1)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise SweepError(f"{at('sweep', 'samples')}: samples must be an integer >= 1, got {samples!r}")
    mode = head.get("mode", "lockstep")
    if mode not in MODES:
        raise SweepError(f"{at('sweep', 'mode')}: mode must be one of {', '.join(MODES)}, got {mode!r}")

    timeouts = {}
    for key in ("wall_timeout", "ready_timeout"):
        if key in head:
            v = head[key]
            if not _finite(v) or v <= 0:
                raise SweepError(f"{at('sweep', key)}: {key} must be a number of seconds > 0, got {v!r}")
            timeouts[key] = float(v)

    raw_axes = doc.get("axes")
    if not isinstance(raw_axes, dict) or not raw_axes:
        raise SweepError(f"{at('axes')}: missing or empty [axes] table: nothing to sweep")
    axes: list[Axis] = []
    for key_path, value in _flatten(raw_axes):
        key = ".".join(key_path)
        line = lines.get(("axes",) + key_path) or lines.get(("axes",) + tuple(key.split("."))) or lines.get(("axes",), 1)
        where = f"{path}:{line}: axis {key}"
        kind, target = _target(key, where)
        if isinstance(value, list):
            if not value:
                raise SweepError(f"{where}: an empty list of values")
            _check_values(value, where)
            if kind == "scenario" and target[0] in PATH_FIELDS:
                for v in value:
                    if not isinstance(v, str) or not (path.parent / v).resolve().is_file():
                        raise SweepError(f"{where}: {v!r} is not a file (paths are relative to the sweep file)")
            axes.append(Axis(key=key, kind=kind, target=target, line=line, values=tuple(value)))
        elif isinstance(value, dict):
            axes.append(Axis(key=key, kind=kind, target=target, line=line, dist=_distribution(value, where)))
        else:
            raise SweepError(f"{where}: expected a list of values (grid) or a table {{dist = ...}} (random), got {value!r}")
    axes.sort(key=lambda a: a.line)  # file order (TOML nests dotted keys by their first part)
    keys = [a.key for a in axes]
    for a in axes:
        if keys.count(a.key) > 1:
            raise SweepError(f"{path}:{a.line}: axis {a.key} is given twice")
    if samples > 1 and not any(a.is_random for a in axes):
        raise SweepError(f"{at('sweep', 'samples')}: samples = {samples} needs a random axis ({{dist = ...}}): "
                         "without one every sample would repeat the same run")
    return Sweep(path=path, text=text, name=name, description=description, scenario=scenario, seed=seed,
                 samples=samples, mode=mode, axes=tuple(axes),
                 line_of_scenario=lines.get(("sweep", "scenario"), 1), line_of_axes=lines.get(("axes",), 1),
                 **timeouts)
