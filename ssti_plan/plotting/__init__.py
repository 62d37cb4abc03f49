"""Matplotlib figures (maps, routes, maneuvers, runs); one module per figure kind."""
