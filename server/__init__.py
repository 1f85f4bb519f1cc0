"""Forkful's server side: teaching (trajectories, costs, the PSPS engine), perception,
feeding, and the command line. Dependencies point one way: web -> server -> robots.
Imported as ``forkful.server``; the version is ``forkful.__version__``."""
