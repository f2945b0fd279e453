"""The environment's observation: the sensor reading a controller gets, encoded for a policy.

The layout is read from the device and the scenario, never hard-coded per plant:

- every measurement entry that is an *angle* state channel (``Channel.angle``: the Furuta
  arm and pendulum) becomes the pair ``cos(name), sin(name)``, so a policy never sees the
  jump of a wrapped angle (Armandpl/furuta, SimuRLacra: next-wave-anchors E.1);
- every other entry is passed as it is (velocities, the disk angle, the NXT's encoders
  and gyro);
- when the scenario's reference is not the constant 0, one more entry tells the policy what
  to track: ``name - ref`` (the tracked channel's measurement minus ``ref(t)``) when the
  tracked channel is measured, else ``ref`` itself.

So the QUBE's balance and swing-up give ``[cos theta, sin theta, cos alpha, sin alpha,
dtheta, dalpha]`` and ``qube/step-v1`` adds ``theta - ref``. Values are the *sensor model's*
(encoder-quantised angles, filtered velocities, noise), never the true state, which the
environment puts in ``info["state"]``.

Each entry has a label (``cos(theta)``, ``dalpha``, ``theta - ref``, ``ref``); a saved policy
stores the labels, and :mod:`furuta_controllers.learned` rebuilds the same float32 vector
from ``step(y, t)`` with the same numpy operations (tests/test_gym.py checks the bits).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from furuta_bench.sim.references import Constant
from furuta_bench.sim.scenarios import Scenario

__all__ = ["ObservationLayout", "observation_layout"]


@dataclasses.dataclass(frozen=True)
class ObservationLayout:
    """How one scenario's measurement ``y`` (and time) becomes the observation vector.

    Attributes:
        labels: one label per observation entry (see the module docstring).
        measurement_labels: the device's measurement names, the layout of ``y``.
        trig_index: positions in ``y`` of the angles encoded as cos/sin.
        raw_index: positions in ``y`` passed as they are.
        tracked_index: position in ``y`` of the tracked channel for ``name - ref``, or None.
        with_reference: whether an entry for the reference is appended.
    """

    labels: tuple[str, ...]
    measurement_labels: tuple[str, ...]
    trig_index: np.ndarray
    raw_index: np.ndarray
    tracked_index: int | None
    with_reference: bool

    @property
    def size(self) -> int:
        return len(self.labels)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Box limits: [-1, 1] for the cos/sin entries, unbounded for the others (float32)."""
        n_trig = 2 * len(self.trig_index)
        high = np.full(self.size, np.inf, dtype=np.float32)
        high[:n_trig] = 1.0
        return -high, high

    def encode(self, y: np.ndarray, reference_value: float) -> np.ndarray:
        """The observation (float32) for measurement ``y`` and the reference's value now.

        Entries: the cos of every trig angle, then their sin (interleaved per angle), the raw
        entries, then the reference entry. Computed in float64 and rounded once to float32.
        """
        angles = y[self.trig_index]
        cosines, sines = np.cos(angles), np.sin(angles)
        trig = np.empty(2 * len(angles))
        trig[0::2], trig[1::2] = cosines, sines
        parts = [trig, y[self.raw_index]]
        if self.with_reference:
            tracked = 0.0 if self.tracked_index is None else y[self.tracked_index]
            parts.append(np.array([tracked - reference_value]))
        return np.concatenate(parts).astype(np.float32)


def _zero_reference(scenario: Scenario) -> bool:
    reference = scenario.reference()
    return isinstance(reference, Constant) and reference.value == 0.0


def observation_layout(scenario: Scenario) -> ObservationLayout:
    """The observation layout of ``scenario`` (its device's measurement and its reference)."""
    device = scenario.device
    measured = tuple(device.measurement_labels)
    angle_channels = {c.name for c in device.state if c.angle}
    trig = [i for i, name in enumerate(measured) if name in angle_channels]
    raw = [i for i, name in enumerate(measured) if name not in angle_channels]
    labels = [label for i in trig for label in (f"cos({measured[i]})", f"sin({measured[i]})")]
    labels += [measured[i] for i in raw]
    with_reference = device.tracked is not None and not _zero_reference(scenario)
    tracked_index = measured.index(device.tracked) if with_reference and device.tracked in measured else None
    if with_reference:
        labels.append(f"{device.tracked} - ref" if tracked_index is not None else "-ref")
    return ObservationLayout(
        labels=tuple(labels),
        measurement_labels=measured,
        trig_index=np.array(trig, dtype=int),
        raw_index=np.array(raw, dtype=int),
        tracked_index=tracked_index,
        with_reference=with_reference,
    )
