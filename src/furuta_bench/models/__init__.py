"""MJCF models of the plants, shipped inside the package as ``furuta_bench.models``.

See README.md in this folder for frames, names, signs and every parameter with its source.
"""
