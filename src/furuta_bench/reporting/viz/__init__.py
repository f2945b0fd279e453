"""Outputs made from finished results: rerun recordings (and, later, videos and plots).

Nothing here runs inside a simulation loop; everything is made afterwards from arrays.
"""
