"""nmrl: reinforcement learning with non-Markovian rewards."""
__version__ = "0.1.0"
