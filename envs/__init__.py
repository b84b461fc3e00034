"""Simulator and environments (numpy/scipy only: no torch, no SB3)."""
