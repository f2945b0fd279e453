"""``furuta-bench gp-train``: seed 004's data experiment (eq. 25) and the GP models of eq. (13), for ``gp_mpc``."""

from __future__ import annotations

from furuta_bench.studies import gp_data  # imports no contestant code until it runs

__all__ = ["NAME", "ADD_PARSER", "build_parser", "command"]

NAME = "gp-train"
ADD_PARSER = dict(
    help="seed 004's data experiment (eq. 25) and the GP models of eq. (13), for the gp_mpc controller",
    description="Excite the QUBE in the +-pi/3 band at 100 Hz, differentiate the encoder angles, fit the two GP "
    "models; writes gp_data.npz and gp_model.npz (use it with --controller gp_mpc --set ctrl.model=OUT/gp_model.npz).",
)
build_parser, command = gp_data.build_parser, gp_data.command
