"""Stored reference trajectories of the closed loop (see trajectories.py)."""
