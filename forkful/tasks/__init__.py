"""Tasks: what every task loop (feeding, plating) shares, in ``arm_loop.py``."""
