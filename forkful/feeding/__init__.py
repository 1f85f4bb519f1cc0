"""Feeding (thesis chapter 3): the feeding state machine, the spoon camera, the ablation."""
