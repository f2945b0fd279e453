"""The Furuta pendulum devices: QUBE-Servo 2 (``qube``) and SRV02 + ROTPEN (``srv02``).

Their parameters (``params``), analytic models (``dynamics``, the seeds' ``paper_models``), state conventions,
sensor model and the MuJoCo-versus-analytic ``fidelity`` study; ``device`` holds what the two share, and
``qube``/``srv02`` each define one ``DEVICE`` record.
"""
