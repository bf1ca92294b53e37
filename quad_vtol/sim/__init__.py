"""The simulation layer: the plant protocol and the one closed loop, the MuJoCo, batch and
analytic plants, references, disturbances, the run table and its metrics.
"""
