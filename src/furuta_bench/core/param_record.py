"""What every device's parameter record shares: overrides by name, and plain data out.

The three presets' dataclasses (:class:`~furuta_bench.devices.furuta.params.FurutaParams`,
``DiskParams``, ``NXTParams``) inherit this mixin: ``replace`` names an unknown field (and
says when it is a derived quantity) in a ConfigError, ``as_dict`` gives the stored fields, and
``check_ranges`` checks every physical parameter against the range its declaration states
(:func:`furuta_bench.core.options.quantity`): ``--set mp=1e30`` or ``mp=1e-320`` is refused with
one line naming the parameter and its range, before anything is built.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import check_declared_fields

__all__ = ["ParamsRecord", "DC_MOTOR_RANGES"]

DC_MOTOR_RANGES = {
    "Rm": {"low": 0.01, "high": 1000.0},
    "kt": {"low": 1e-4, "high": 10.0},
    "km": {"low": 0.0, "high": 10.0, "low_exclusive": True},
    "Lm": {"low": 0.0, "high": 1.0},
    "Jm": {"low": 0.0, "high": 1e-2},
    "V_max": {"low": 0.1, "high": 100.0},
}
"""Stated ranges of a DC motor and its amplifier, shared by every device driven by one (the Furuta
plants, the inertia disk): ohm, N m / A, V s / rad (km may be tiny: seed 003 drops the back-EMF), H,
kg m^2, V."""


class ParamsRecord:
    """Mixin for frozen parameter dataclasses (each ``__post_init__`` calls :meth:`check_ranges`,
    then checks what relates several fields)."""

    def check_ranges(self) -> None:
        """ConfigError unless ``device`` is a non-empty name and every declared parameter is a real
        number in its stated range (ints become floats)."""
        name = type(self).__name__
        device = getattr(self, "device", None)
        if not isinstance(device, str) or not device:
            raise ConfigError(f"{name}.device: expected a non-empty string")
        check_declared_fields(self, f"{name}.")

    def replace(self, overrides: Mapping[str, object]):
        """A copy with some fields changed; unknown names and bad values raise ConfigError.

        Derived quantities (properties) cannot be overridden: change the physical parameters
        they are computed from.
        """
        names = {f.name for f in dataclasses.fields(self)}
        for key in overrides:
            if key not in names:
                derived = [n for n in dir(type(self)) if isinstance(getattr(type(self), n), property)]
                hint = " (a derived quantity; set the parameters it is computed from)" if key in derived else ""
                raise ConfigError(f"unknown parameter {key!r}{hint}; known parameters: {', '.join(sorted(names - {'device'}))}")
        return dataclasses.replace(self, **overrides)

    def as_dict(self) -> dict[str, float | str]:
        """All stored fields, for metadata and JSON output."""
        return dataclasses.asdict(self)
