"""Plots (optional: needs matplotlib, imported lazily)."""
