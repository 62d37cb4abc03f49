"""The closed-loop simulator: plant, scripted traffic, scenarios, recording."""
