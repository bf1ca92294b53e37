"""Studies made of many runs: the MuJoCo-vs-analytic comparison, the paper's claims reproduced,
sweeps.
"""
