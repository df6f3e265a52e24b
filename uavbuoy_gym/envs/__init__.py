"""The Gymnasium environment layer over the simulation core."""
