"""Simulated worlds and teachers: generated demonstrations (``synthetic``), the 2D
rice-serving world of Fig. 4.3 (``rice_world``) and the automatic scoop teacher that weighs a
joint trajectory's scoop in simulated food (``scoop_teacher``)."""
