"""The Quanser SRV02 (high gear) with the ROTPEN rotary pendulum (parameters: :data:`furuta_bench.devices.furuta.params.SRV02_ROTPEN`)."""

import math

from furuta_bench.devices.furuta.device import furuta_device
from furuta_bench.devices.furuta.params import SRV02_ROTPEN

DEVICE = furuta_device(
    name="srv02",
    title=SRV02_ROTPEN.device,
    model_file="srv02_rotpen.xml",
    params=SRV02_ROTPEN,
    # Arm 4096 counts/rev (1024-line quadrature, K_ENC = 2 pi / 4096 in config_srv02.m); ROTPEN
    # pendulum 4096 (seed 000 Table 2).
    encoder_counts=4096,
    arm_trip=math.pi,
    arm_trip_source="the SRV02 arm is stopped at +-pi",
    # The energy swing-up's settings for this plant, found by a grid search (mu, accel_limit,
    # arm stiffness and damping, catch angle, energy margin) on srv02/swingup-v1 from three
    # initial angles: the ones that came up fastest and held with the arm furthest from the trip.
    baseline_tuning={
        "energy_swingup": {"arm_damping": 10.0, "energy_margin": 0.1},
        "swingup_lqr": {"arm_damping": 10.0, "energy_margin": 0.1},
    },
)
