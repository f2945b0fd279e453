"""furuta_controllers: the controllers being benchmarked (import name ``furuta_controllers``).

They depend only on the small controller protocol of the harness, never on its internals;
the first controllers arrive with the closed-loop harness (issue 3).
"""
