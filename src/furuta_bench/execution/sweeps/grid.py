"""Sweep definitions: a grid of ``--set`` values x scenarios x controllers x seeds -> episodes.

``--grid KEY=START:STOP:COUNT`` is ``numpy.linspace(START, STOP, COUNT)``; ``--grid KEY=A,B,C``
takes the values as given (numbers where they parse, else strings). Several ``--grid`` options
make their Cartesian product, the first varying slowest. ``KEY`` is any ``--set`` key: a plant
parameter (true plant only; the controller keeps its prior), ``prior.X``, ``sensor.X``,
``actuator.X``, ``success.X``, or ``ctrl.X`` (a controller option, given to the controllers that
declare it). The same definition can come from a TOML file (:func:`load_sweep_file`)::

    scenarios = ["qube/balance-v1"]
    controllers = ["lqr", "pid"]
    seeds = [0, 1]
    [grid]
    mp = "0.020:0.028:9"
    Dr = "0.0003,0.0006"
    [set]
    "sensor.angle_noise_std" = 0.001
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import pathlib
import tomllib
from collections.abc import Mapping, Sequence

from furuta_bench.core.caps import COUNT_CAPS, check_count
from furuta_bench.core.errors import ConfigError
from furuta_bench.execution.sweeps.work import SignalPerturbation, SweepEpisode
from furuta_bench.sim.settings import controller_settings

__all__ = ["parse_values", "parse_grid", "grid_points", "SweepDefinition", "load_sweep_file", "build_episodes"]


def _value(text: str) -> float | str:
    text = text.strip()
    try:
        value = float(text)
    except ValueError:
        return text
    if not math.isfinite(value):
        raise ConfigError(f"--grid: value {text!r} must be finite")
    return int(value) if text.lstrip("+-").isdigit() else value


def parse_values(key: str, text: str) -> list[float | str]:
    """``"0.02:0.028:9"`` -> 9 numbers (linspace); ``"a,b"`` -> ``[a, b]``; one value -> ``[value]``."""
    text = str(text).strip()
    if not text:
        raise ConfigError(f"--grid {key}=: no values (expected START:STOP:COUNT or A,B,...)")
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise ConfigError(f"--grid {key}={text}: expected START:STOP:COUNT, e.g. {key}=0.02:0.028:9")
        start, stop, count = (_value(p) for p in parts)
        if isinstance(start, str) or isinstance(stop, str) or not isinstance(count, int) or count < 1:
            raise ConfigError(f"--grid {key}={text}: START and STOP must be numbers and COUNT a whole number >= 1")
        check_count("grid values", count, f"--grid {key}={text}: COUNT")
        if count == 1:
            return [float(start)]
        step = (stop - start) / (count - 1)
        return [float(start + i * step) if i < count - 1 else float(stop) for i in range(count)]
    check_count("grid values", text.count(",") + 1, f"--grid {key}")
    values = [_value(p) for p in text.split(",")]
    if any(v == "" for v in values):
        raise ConfigError(f"--grid {key}={text}: an empty value in the list")
    return values


def parse_grid(items: Sequence[str] | Mapping[str, object]) -> dict[str, list[float | str]]:
    """``["mp=0.02:0.028:9", "Dr=1e-4,2e-4"]`` (or a mapping) -> ``{"mp": [...], "Dr": [...]}``."""
    if isinstance(items, str) or not isinstance(items, (Mapping, Sequence)):
        raise ConfigError(f"grid: expected a table of KEY = values (or a list of KEY=VALUES texts), got {type(items).__name__}")
    if not isinstance(items, Mapping) and not all(isinstance(item, str) for item in items):
        raise ConfigError("grid: expected KEY=START:STOP:COUNT or KEY=A,B,... texts, or a table of KEY = values")
    pairs = items.items() if isinstance(items, Mapping) else [_split(item) for item in items]
    grid: dict[str, list[float | str]] = {}
    for key, text in pairs:
        if not isinstance(key, str) or not key.strip():
            raise ConfigError(f"grid: key {key!r}: expected a settings name such as mp or ctrl.horizon")
        if key in grid:
            raise ConfigError(f"--grid {key}: given twice")
        if isinstance(text, (list, tuple)):
            check_count("grid values", len(text), f"--grid {key}")
            values = [_grid_value(key, v) for v in text]
        elif isinstance(text, str) or (isinstance(text, (int, float)) and not isinstance(text, bool)):
            values = parse_values(key, str(text))
        else:
            raise ConfigError(f"--grid {key}: expected START:STOP:COUNT, A,B,... or a list of values, got {text!r}")
        grid[key] = values
    return grid


def _grid_value(key: str, value: object) -> float | str:
    """One value of a grid list (TOML or Python): a finite number or text."""
    if isinstance(value, str):
        return _value(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"--grid {key}: expected finite numbers or text, got {value!r}")
    return value


def _split(item: str) -> tuple[str, str]:
    key, sep, text = item.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--grid {item!r}: expected KEY=START:STOP:COUNT or KEY=A,B,...")
    return key.strip(), text


def grid_points(grid: Mapping[str, Sequence[object]]) -> list[dict[str, object]]:
    """The Cartesian product as a list of settings (one empty point for an empty grid)."""
    size = math.prod(len(v) for v in grid.values())
    if size > COUNT_CAPS["grid points"]:
        raise ConfigError(f"--grid: {size:,} points; at most {COUNT_CAPS['grid points']:,} in one sweep")
    keys = list(grid)
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*(grid[k] for k in keys))]


@dataclasses.dataclass(frozen=True)
class SweepDefinition:
    """What a sweep runs (validated by :func:`build_episodes`)."""

    scenarios: tuple[str, ...]
    controllers: tuple[str, ...]
    grid: Mapping[str, Sequence[object]] = dataclasses.field(default_factory=dict)
    seeds: tuple[int, ...] = (0,)
    settings: Mapping[str, object] = dataclasses.field(default_factory=dict)
    """Fixed ``--set`` values applied to every point (a grid key overrides its fixed value)."""

    def __post_init__(self) -> None:
        check_count("seeds", len(self.seeds), "seeds")
        for seed in self.seeds:
            if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
                raise ConfigError(f"seeds: expected whole numbers >= 0, got {seed!r}")
        points = math.prod(len(v) for v in self.grid.values())
        total = points * max(1, len(self.scenarios)) * max(1, len(self.controllers)) * len(self.seeds)
        if total > COUNT_CAPS["episodes"]:
            raise ConfigError(f"sweep: {total:,} episodes; at most {COUNT_CAPS['episodes']:,} in one sweep")


def load_sweep_file(path: str | pathlib.Path) -> SweepDefinition:
    """A :class:`SweepDefinition` from TOML (see the module docstring)."""
    path = pathlib.Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise ConfigError(f"--file {path}: cannot read ({error.strerror})") from None
    except UnicodeDecodeError as error:
        raise ConfigError(f"--file {path}: not UTF-8 text (byte {error.start}: {error.reason}); sweep files are UTF-8 TOML") from None
    except (tomllib.TOMLDecodeError, RecursionError) as error:
        raise ConfigError(f"--file {path}: not valid TOML ({'nested too deeply' if isinstance(error, RecursionError) else error})") from None
    unknown = sorted(set(data) - {"scenarios", "controllers", "grid", "seeds", "set"})
    if unknown:
        raise ConfigError(f"--file {path}: unknown key {unknown[0]!r}; expected scenarios, controllers, grid, seeds, set")
    seeds = data.get("seeds", [0])
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        seeds = range(check_count("seeds", seeds, f"--file {path}: seeds"))
    elif not isinstance(seeds, list):
        raise ConfigError(f"--file {path}: seeds: expected a count N (seeds 0..N-1) or a list of whole numbers >= 0, got {seeds!r}")
    for name in ("scenarios", "controllers"):
        if not isinstance(data.get(name), list) or not all(isinstance(v, str) for v in data[name]):
            raise ConfigError(f"--file {path}: {name}: expected a list of names")
    for name in ("grid", "set"):
        if not isinstance(data.get(name, {}), Mapping):
            raise ConfigError(f"--file {path}: {name}: expected a table ([{name}] with KEY = ... lines)")
    try:
        return SweepDefinition(
            scenarios=tuple(data["scenarios"]),
            controllers=tuple(data["controllers"]),
            grid=parse_grid(data.get("grid", {})),
            seeds=tuple(seeds),
            settings=dict(data.get("set", {})),
        )
    except ConfigError as error:
        raise ConfigError(f"--file {path}: {error}") from None


def build_episodes(definition: SweepDefinition) -> list[SweepEpisode]:
    """Every (scenario, grid point, controller, seed) episode, in that nesting order.

    Each (scenario, controller) pair is validated once with the real controller context (a bad
    option is a ConfigError before anything runs); every grid point is validated as a scenario.
    """
    from furuta_bench.execution.declarations import learn_controller
    from furuta_bench.execution.suite import input_digests, prepare_episode
    from furuta_bench.sim.scenarios import get_scenario

    if not definition.scenarios or not definition.controllers:
        raise ConfigError("sweep: give at least one --scenario and one --controller")
    for seed in definition.seeds:
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError(f"--seed: expected whole numbers >= 0, got {seed!r}")
    points = grid_points(definition.grid)
    fixed = controller_settings(definition.settings)
    checks = [(get_scenario(scenario_id).with_settings(definition.settings), fixed) for scenario_id in definition.scenarios]
    specs = {name: learn_controller(name, checks) for name in dict.fromkeys(definition.controllers)}
    option_keys = {k for p in points for k in controller_settings(p)} | set(fixed)
    declared = {name: spec.option_names for name, spec in specs.items()}
    unused = sorted(k for k in option_keys if not any(d is None or k in d for d in declared.values()))
    if unused:
        raise ConfigError(f"--grid/--set ctrl.{unused[0]}: no selected controller declares this option (see furuta-bench list --controller NAME)")
    episodes: list[SweepEpisode] = []
    for scenario_id in definition.scenarios:
        base = get_scenario(scenario_id)
        for name, spec in specs.items():  # validate the pair once, with the fixed settings
            prepare_episode(base.with_settings(definition.settings), spec, 0, options=_mine(fixed, declared[name]))
        for point in points:
            settings = {**dict(definition.settings), **point}
            scenario = base.with_settings(settings)
            options = controller_settings(settings)
            for name, spec in specs.items():
                mine = _mine(options, declared[name])
                digests = input_digests(spec, scenario, mine)
                for seed in definition.seeds:
                    episodes.append(
                        SweepEpisode(scenario, spec.name, seed, mine, settings, spec.source_sha256, digests, perturbation=SignalPerturbation())
                    )
    return episodes


def _mine(options: Mapping[str, object], declared: set[str] | None) -> dict[str, object]:
    return dict(options) if declared is None else {k: v for k, v in options.items() if k in declared}
