"""The utensil each arm holds in a transfer: ``T_tool_tip`` from its model's tool frame.

Tool poses in Forkful are the utensil tip's, with the utensil along the tip frame's +x
axis (as in the Niryo recordings). Where a model's tool frame is already the tip (the
thesis's Niryo One ends in its spoon), there is no extra utensil.

| arm | utensil |
|---|---|
| ``ur5`` | a 16 cm fork straight out of the flange (thesis ch. 5) |
| ``kinova_mico`` | a 10 cm fork held along the hand's approach axis (the tool frame's +z) |
| ``pepper_left_arm`` | an 8 cm fork across the hand (along the tool frame's -z) |
| ``niryo_one`` | none: the model's ``spoon_link`` is the tip |
| ``niryo_one_v2`` | none: its ``tool_link`` is the tip |

Pepper's wrist turns about its forearm (the hand's +x), so a fork along that axis could
not be aimed by it: Pepper holds its fork across the hand, as a fist holds a dagger.
"""

from __future__ import annotations

import numpy as np


def fork_on_flange(length: float = 0.16) -> np.ndarray:
    """``T_tool_tip`` of a fork ``length`` [m] along the tool frame's +z (tip x = tool z)."""
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    T[2, 3] = length
    return T


def default_utensil(robot: str) -> np.ndarray | None:
    """The arm's utensil (4x4 ``T_tool_tip``), or None when its tool frame is the tip."""
    if robot == "ur5":
        return fork_on_flange(0.16)
    if robot == "kinova_mico":
        return fork_on_flange(0.10)
    if robot == "pepper_left_arm":  # along the hand's -z: the palm's side of the fist
        flip = np.diag([1.0, -1.0, -1.0, 1.0])  # a half turn about x: +z <-> -z
        return flip @ fork_on_flange(0.08)
    return None

