"""The QUBE-Servo 2 with its inertia disk (``qube_disk``; seed 003 part B): parameters, analytic models,
the MJCF writer, open-loop fidelity, and the ``DEVICE`` record (``device``).
"""
