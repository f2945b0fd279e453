"""The Quanser QUBE-Servo 2 with its rotary pendulum module (parameters: :data:`furuta_bench.devices.furuta.params.QUBE_SERVO2`)."""

from furuta_bench.devices.furuta.device import furuta_device
from furuta_bench.devices.furuta.params import QUBE_SERVO2

DEVICE = furuta_device(
    name="qube",
    title=QUBE_SERVO2.device,
    model_file="qube_servo2.xml",
    params=QUBE_SERVO2,
    # 2048 counts/rev on both axes (Quanser PAL qube.py).
    encoder_counts=2048,
    # The pendulum cable limits the arm to about +-2 rad (literature convention; sensor range 2.3 rad).
    arm_trip=2.0,
    arm_trip_source="the pendulum cable limits the QUBE's arm to about +-2 rad",
)
