"""Visualisation: Meshcat scenes (live and static HTML) and matplotlib figures."""
