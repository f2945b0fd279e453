"""The judge's vocabulary, below every other layer: errors, frozen records, typed options, result-file I/O,
episode statuses and events, the numeric environment, and small parsing helpers.

Nothing here imports a device, a plant, the runner or anything above them (``tests/test_layering.py``).
"""
