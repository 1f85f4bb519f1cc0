"""Plating (thesis chapter 5): the caprese salad task, its scene, camera, pickup and
evaluation over layouts."""
