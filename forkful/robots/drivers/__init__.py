"""Drivers for real arms, each behind :class:`forkful.robots.robot.Robot` and registered by type.

Importing this package registers them all: ``niryo_serial``, ``ur_rtde``,
``pepper_naoqi`` and ``ros_bridge``. Their optional libraries are imported only on
``connect``, so a missing extra is a clear error then, not an import failure now.
"""

from forkful.robots.drivers import niryo_serial, pepper_naoqi, ros_bridge, ur_rtde_driver

__all__ = ["niryo_serial", "pepper_naoqi", "ros_bridge", "ur_rtde_driver"]
