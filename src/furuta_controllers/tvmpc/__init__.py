"""Seed 000's continuous-time TV-MPC: dynamics decomposition, Laguerre functions, exponential
data weighting (``sdc``, ``laguerre``, ``prediction``, ``controller``)."""
