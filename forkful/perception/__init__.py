"""Perception (thesis chapter 2): cameras and the table plane, colour segmentation."""
