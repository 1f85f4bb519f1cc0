"""The utensil each arm holds for a task: ``T_tool_tip`` from its model's tool frame.

Tool poses in Forkful are the utensil tip's, with the utensil along the tip frame's +x
axis (as in the Niryo recordings). A task names the utensil it needs: feeding scoops
with a **spoon**, plating picks slices up with a **fork**. Where a model's tool frame
is already the tip (the thesis's Niryo One ends in its spoon), there is no extra
utensil: its ``spoon_link`` holds the spoon or the fork (thesis, appendix A).

| arm | spoon | fork |
|---|---|---|
| ``ur5`` | the thesis's spoon out of the flange | 16 cm straight out of the flange |
| ``kinova_mico`` | the thesis's spoon across the fingers (tool +x) | 10 cm along the approach |
| ``pepper_left_arm`` | a 10 cm spoon across the hand (tool -z) | 8 cm across it |
| ``niryo_one`` | none: ``spoon_link`` is the tip | the same |
| ``niryo_one_v2`` | the v1's spoon, where v1 holds it on the hand | the same |

Sizes: the spoon is the thesis's own, measured on its Niryo One
(``../shared/reference/robots.md``: the tip 12.5 cm out along the holder and 3.1 cm to
the side of it, a 10.5 cm handle of 5 mm radius in the model); the UR5's fork is
chapter 5's. The MICO's gripper holds the spoon's handle across its fingers, so that
the spoon is level, its bowl up, when the hand points down over the table (held along
the approach axis it would point down, and the 60° wrist meets a singularity on the
way to the mouth). Pepper's hand is small and its arm short: a 10 cm spoon and an 8 cm fork
(assumed, not measured). Pepper's wrist turns about its forearm (the hand's +x), so a
utensil along that axis could not be aimed by it: Pepper holds both across the hand,
as a fist holds a dagger.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from forkful.errors import ForkfulError

#: The utensils a task may ask for.
UTENSILS = ("spoon", "fork")
#: What a taught motion's tool is, from the demonstration to the skill a task uses:
#: feeding scoops with the spoon. (The Niryo One's pickups too: its ``spoon_link``
#: holds the spoon or the fork, at the same tip.)
SKILL_UTENSIL = "spoon"
#: The axis of a spoon's tip frame its bowl opens toward: +y. Measured on the real Niryo
#: One recordings, where every scoop starts and ends with the tip's y within 8-21° of
#: vertical (and dips with the tip's x pointing down into the food).
BOWL_AXIS = 1
#: The thesis's spoon on its Niryo One [m]: along the holder, and to its side.
SPOON_REACH, SPOON_OFFSET = 0.125, 0.031
#: The handle's collision radius [m] (the Niryo One model's ``spoon_link`` cylinder).
HANDLE_RADIUS = 0.005

_ALONG_Z = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # tip x = tool z
_FLIP = np.diag([1.0, -1.0, -1.0, 1.0])  # a half turn about x: +z <-> -z


@dataclass(frozen=True)
class ToolBox:
    """A straight tool out of the tool frame: ``T_tool_tip`` (4x4, the tip's +x along
    the tool), its cross-section ``width`` × ``thickness`` [m], and ``free_tip`` [m] at
    the tip left out (what touches the food: a fork's prongs, a spoon's bowl). The
    transfer's collision check (coal) and the simulation check (PyBullet) both collide
    this box."""

    T_tool_tip: np.ndarray
    width: float = 0.022
    thickness: float = 0.004
    free_tip: float = 0.02

    def placement(self) -> tuple[np.ndarray, np.ndarray]:
        """The box's centre pose in the tool frame (4x4) and its full size (3,) [m]."""
        length = float(np.linalg.norm(self.T_tool_tip[:3, 3])) - self.free_tip
        T = self.T_tool_tip.copy()
        T[:3, 3] = T[:3, 3] - T[:3, 0] * (self.free_tip + length / 2)
        return T, np.array([length, self.width, self.thickness])


class UnknownUtensilError(ForkfulError):
    """A utensil Forkful does not know; the message names the ones it does."""


def fork_on_flange(length: float = 0.16) -> np.ndarray:
    """``T_tool_tip`` of a fork ``length`` [m] along the tool frame's +z (tip x = tool z)."""
    T = np.eye(4)
    T[:3, :3] = _ALONG_Z
    T[2, 3] = length
    return T


def spoon_on_flange(reach: float = SPOON_REACH, offset: float = SPOON_OFFSET) -> np.ndarray:
    """``T_tool_tip`` of a spoon whose tip is ``reach`` [m] along the tool frame's +z and
    ``offset`` [m] beside it (the tip's +z), as the thesis's spoon sits beside its
    holder; its bowl opens toward the tip's +y (``BOWL_AXIS``), the tool frame's +y."""
    T = fork_on_flange(reach)
    T[:3, 3] += offset * T[:3, 2]
    return T


def spoon_across_hand(reach: float = SPOON_REACH, offset: float = SPOON_OFFSET
                      ) -> np.ndarray:
    """``T_tool_tip`` of a spoon held across a gripper's fingers: along the tool frame's
    +x, its bowl opening away from the approach axis (tip y = tool -z), the tip
    ``reach`` [m] out and ``offset`` [m] beside it (tip z = tool +y)."""
    T = np.eye(4)
    T[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    T[:3, 3] = (reach, offset, 0.0)
    return T


def _rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's rotation of ``rpy`` [rad]: Rz(yaw) · Ry(pitch) · Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (np.cos, np.sin))
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def niryo_v2_spoon() -> np.ndarray:
    """``T_tool_tip`` of the thesis's spoon on a v2 Niryo One: where v1's ``spoon_link``
    is in ``hand_link`` (tip x along the hand's x), from v2's ``tool_link`` (7.3 mm over
    the hand, turned rpy (-π/2, -π/2, 0); ``forkful.robots.models.niryo_one.V2``)."""
    T_hand_tool = np.eye(4)
    T_hand_tool[:3, :3] = _rpy(-np.pi / 2, -np.pi / 2, 0.0)
    T_hand_tool[2, 3] = 0.0073
    T_hand_tip = np.eye(4)
    T_hand_tip[:3, 3] = (SPOON_REACH, 0.0, SPOON_OFFSET)
    return np.linalg.inv(T_hand_tool) @ T_hand_tip


def utensil(robot: str, kind: str) -> np.ndarray | None:
    """``robot``'s ``kind`` of utensil (4x4 ``T_tool_tip``), or None when the model's
    tool frame is that utensil's tip."""
    if kind not in UTENSILS:
        raise UnknownUtensilError(f"no utensil {kind!r}; choose one of: {', '.join(UTENSILS)}")
    spoon = kind == "spoon"
    if robot == "ur5":
        return spoon_on_flange() if spoon else fork_on_flange(0.16)
    if robot == "kinova_mico":  # the spoon lies across its fingers, its bowl up
        return spoon_across_hand() if spoon else fork_on_flange(0.10)
    if robot == "pepper_left_arm":  # along the hand's -z: the palm's side of the fist
        return _FLIP @ (spoon_on_flange(0.10, 0.0) if spoon else fork_on_flange(0.08))
    if robot == "niryo_one_v2":  # the v1's spoon holder, on the v2's hand
        return niryo_v2_spoon()
    return None


def tool_box(robot: str, kind: str) -> ToolBox | None:
    """The collision box of ``robot``'s ``kind`` of utensil (None where the model's own
    links hold it): a fork's flat shaft with its prongs free, or a spoon's handle
    (the model's 5 mm radius as a 1 cm square) with its bowl free."""
    T = utensil(robot, kind)
    if T is None:
        return None
    if kind == "spoon":
        return ToolBox(T, width=2 * HANDLE_RADIUS, thickness=2 * HANDLE_RADIUS, free_tip=0.03)
    return ToolBox(T)


def default_utensil(robot: str) -> np.ndarray | None:
    """The arm's fork (4x4 ``T_tool_tip``) for a pickup, or None when its tool frame is
    the tip."""
    return utensil(robot, "fork")


def utensil_length(T_tool_tip: np.ndarray | None) -> float:
    """How far [m] the tip stands from the tool frame (0 without a utensil)."""
    return 0.0 if T_tool_tip is None else float(np.linalg.norm(T_tool_tip[:3, 3]))
