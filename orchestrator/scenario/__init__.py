"""Scenario files, their units and waypoint files."""
