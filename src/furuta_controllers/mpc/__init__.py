"""The MPC family: seed 001's lifted MPC (plain, integral, uncertainty-compensated) and seed
002's constrained MPC with terminal cost and terminal set, on DAQP or OSQP."""
