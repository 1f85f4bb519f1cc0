"""Trajectory file formats: plain files in and out (``trajectory_io``), ROS bags and MCAP in
(``bag_import``), LeRobot v3.0, MCAP, JSON and CSV datasets out (``dataset_export``)."""
