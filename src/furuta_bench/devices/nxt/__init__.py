"""The Lego NXT two-wheeled balancing robot (``nxt``, NXTway-GS; seed 003 part A): parameters, analytic
models, the MJCF writer, sensors and actuator, fidelity, and the ``DEVICE`` record (``device``).
"""
