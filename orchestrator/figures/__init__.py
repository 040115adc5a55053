"""Figures and animations of a run, drawn from its folder alone."""
