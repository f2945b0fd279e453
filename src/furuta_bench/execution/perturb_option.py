"""``furuta-bench run --perturb KEY=VALUE``: one episode with a robustness signal perturbation.

A robustness study's noise and actuator-response episodes perturb the signals around the
controller (:class:`furuta_bench.execution.sweeps.work.SignalPerturbation`: ``velocity_noise_std`` in rad/s
on the measured velocities, ``voltage_noise_std`` in V on the command, ``actuator_response`` the
first-order gain ``k_resp``), which no ``--set`` key expresses. With this option ``run`` builds the
same :class:`~furuta_bench.execution.sweeps.work.SweepEpisode` (so the same key and folder name),
run as the study's workers run it, so the reproducing command of such an episode
(:func:`furuta_bench.reporting.episodes.reproduction`) runs it exactly.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from furuta_bench.core.errors import ConfigError

__all__ = ["PERTURB_HELP", "parse_perturbation", "with_perturbation"]

PERTURB_HELP = (
    "a robustness signal perturbation (repeatable): velocity_noise_std=SIGMA (rad/s, on the measured velocities), "
    "voltage_noise_std=SIGMA (V, on the command), actuator_response=K (first-order lag gain, 1 = ideal)"
)


def parse_perturbation(items: Sequence[str]):
    """``["actuator_response=0.1"]`` -> ``SignalPerturbation(actuator_response=0.1)``; a bad item is a ConfigError."""
    from furuta_bench.execution.sweeps.work import SignalPerturbation

    names = [f.name for f in dataclasses.fields(SignalPerturbation)]
    values: dict[str, float] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or key not in names:
            raise ConfigError(f"--perturb {item!r}: expected KEY=VALUE with KEY one of {', '.join(names)}")
        if key in values:
            raise ConfigError(f"--perturb {key}: given twice")
        try:
            values[key] = float(text)
        except ValueError:
            raise ConfigError(f"--perturb {item!r}: {text.strip()!r} is not a number") from None
    return SignalPerturbation(**values)


def with_perturbation(episode, items: Sequence[str]):
    """The ``SweepEpisode`` of ``run --perturb ITEMS``: the study's episode with that perturbation (its
    key holds it; the worker wraps the controller, :func:`~furuta_bench.execution.sweeps.work.perturbed_factory`),
    or without items the nominal one (the same key and folder as ``episode``)."""
    from furuta_bench.execution.suite import Episode
    from furuta_bench.execution.sweeps.work import SweepEpisode

    perturbation = parse_perturbation(items)
    fields = {f.name: getattr(episode, f.name) for f in dataclasses.fields(Episode)}
    return SweepEpisode(**fields, perturbation=perturbation)
