"""Pictures of runs: the paper's figures (matplotlib) and EGL video.
"""
