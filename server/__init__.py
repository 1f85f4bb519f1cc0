"""Forkful's server side: teaching (trajectories, costs, the PSPS engine), perception,
feeding, and the command line. Dependencies point one way: web -> server -> robots."""

__version__ = "0.1.0"
