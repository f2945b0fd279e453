"""Gymnasium environments for every built-in scenario (extra ``furuta-bench[gym]``).

Importing this package registers one id per built-in scenario, ``FurutaBench/<Name>-v<N>``
(:func:`make_id`: ``qube/balance-v1`` -> ``FurutaBench/QubeBalance-v1``, ``srv02/swingup-v1``
-> ``FurutaBench/Srv02Swingup-v1``), so::

    import gymnasium
    import furuta_bench.gym  # noqa: F401  (registers the ids)

    env = gymnasium.make("FurutaBench/QubeBalance-v1", overrides={"mp": 0.03})

or, without the import, ``gymnasium.make("furuta_bench.gym:FurutaBench/QubeBalance-v1")``.
A scenario file's scenario needs no id: ``FurutaBenchEnv(scenario="mine.toml:NAME")``.
Ids follow Gymnasium's ``namespace/name-vN`` rule (``gymnasium.envs.registration.ENV_ID_RE``):
the namespace is ``FurutaBench``, the name the scenario's device and name in CamelCase, the
version the scenario's. Every version-1 balance scenario of a device that balances a channel
(the QUBE, the SRV02, the NXT) also has a ``-v2`` id (:func:`env_ids_v2`, ``FurutaBench/QubeBalance-v2``):
the same scenario with a random start, termination when the pendulum leaves the balance band
and the ``"alive"`` reward. The environments' spec sheets are :mod:`furuta_bench.gym.env`.
"""

from __future__ import annotations

import gymnasium

from furuta_bench.gym.env import FurutaBenchEnv
from furuta_bench.gym.observation import ObservationLayout, observation_layout
from furuta_bench.gym.reward import REWARDS
from furuta_bench.sim.scenarios import builtin_scenarios, get_scenario

__all__ = [
    "NAMESPACE",
    "REWARDS",
    "FurutaBenchEnv",
    "ObservationLayout",
    "env_ids",
    "env_ids_v2",
    "make_id",
    "make_id_v2",
    "observation_layout",
    "register_envs",
]

NAMESPACE = "FurutaBench"
ENTRY_POINT = "furuta_bench.gym.env:FurutaBenchEnv"


def _camel(text: str) -> str:
    parts = text.replace("_", "-").split("-")
    return "".join(part[:1].upper() + part[1:] for part in parts if part)


def make_id(scenario_id: str) -> str:
    """The Gymnasium id of a scenario id: ``qube_disk/disk-step-v1`` -> ``FurutaBench/QubeDiskDiskStep-v1``."""
    device, _, name = scenario_id.partition("/")
    stem, _, version = name.rpartition("-v")
    if not stem or not version.isdigit():
        stem, version = name, "0"
    return f"{NAMESPACE}/{_camel(device)}{_camel(stem)}-v{version}"


def env_ids() -> dict[str, str]:
    """Gymnasium id -> scenario id, for every built-in scenario."""
    return {make_id(scenario_id): scenario_id for scenario_id in builtin_scenarios()}


def make_id_v2(scenario_id: str) -> str:
    """The ``-v2`` Gymnasium id of a version-1 balance scenario: ``qube/balance-v1`` -> ``FurutaBench/QubeBalance-v2``."""
    v1 = make_id(scenario_id)
    if not v1.endswith("-v1"):
        raise ValueError(f"{scenario_id}: only version-1 scenarios have a -v2 environment id")
    return v1[: -len("-v1")] + "-v2"


def env_ids_v2() -> dict[str, str]:
    """``-v2`` Gymnasium id -> scenario id, for every built-in version-1 *balance* scenario whose device
    balances a channel (the QUBE, the SRV02, the NXT; not the inertia disk, which has nothing to keep
    upright, and not the swing-ups: see :mod:`furuta_bench.gym.env`)."""
    v1 = env_ids()
    ids = {}
    for scenario_id in builtin_scenarios():
        scenario = get_scenario(scenario_id)
        if scenario.task == "balance" and scenario.device.balanced is not None and scenario.version == 1:
            env_id = make_id_v2(scenario_id)
            if env_id not in v1:  # never shadow a scenario's own id
                ids[env_id] = scenario_id
    return ids


def register_envs() -> dict[str, str]:
    """Register every built-in scenario with Gymnasium (again: harmless): its ``-v1`` id and, for the
    balance scenarios, its ``-v2`` id (:func:`env_ids_v2`); returns :func:`env_ids` (the ``-v1`` ids)."""
    ids = env_ids()
    for env_id, scenario_id in ids.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=ENTRY_POINT, kwargs={"scenario": scenario_id}, nondeterministic=False)
    for env_id, scenario_id in env_ids_v2().items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=ENTRY_POINT, kwargs={"scenario": scenario_id, "spec_version": 2}, nondeterministic=False)
    return ids


register_envs()
