"""Simulation: plants behind one protocol (MuJoCo and the analytic models), the fixed-rate episode loop,
scenarios and their references, the trajectory record and the metrics computed from it.

Takes devices and core below it; knows nothing of result folders, executors, pages or commands.
"""
