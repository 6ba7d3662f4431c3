"""Calibration of IDM / IDM+ / IDMTS on leader-follower trajectories (paper §5-§6)."""
