"""The roles a task gives a robot's skills: which skill feeding scoops with, which one
plating picks a slice with.

A robot has at most one skill in each role at a time; a task asks for the role, never
for a skill's name, so a skill can be renamed, and a transferred or newly taught one
put in the role while the old one stays in the role's history (and can be put back).
"""

from __future__ import annotations

from forkful.errors import ForkfulError

#: role -> the task that uses it.
ROLES: dict[str, str] = {
    "scoop": "feeding scoops the food with it (thesis chapter 3)",
    "pickup": "plating picks up each slice with it (thesis chapter 5)",
}
SCOOP, PICKUP = "scoop", "pickup"
PICKUP_ROBOT = "niryo_one"  # where the pickup is taught (thesis §5.1), the one plating uses


class UnknownRoleError(ForkfulError, KeyError):
    """A role no task has (HTTP 422); the message lists the roles."""

    def __str__(self) -> str:
        return str(self.args[0])


def check_role(role: str, robot: str | None = None) -> str:
    """``role`` if a task uses it (on ``robot``, when given), else
    :class:`UnknownRoleError` naming the roles."""
    if role not in ROLES:
        choices = "; ".join(f"{name}: {task}" for name, task in ROLES.items())
        raise UnknownRoleError(f"no role {role!r}; the roles are {choices}")
    if robot is not None and role not in roles_of_robot(robot):
        raise UnknownRoleError(f"{robot} has no {role!r} role: plating picks with "
                               f"{PICKUP_ROBOT}'s pickup, carried to the UR5 as it plates; "
                               f"{robot}'s roles: {', '.join(roles_of_robot(robot))}")
    return role


def roles_of_robot(robot: str) -> list[str]:
    """The roles a task uses on ``robot``: every arm scoops; the pickup is the Niryo
    One's, which plating carries to the UR5 itself."""
    return [SCOOP, PICKUP] if robot == PICKUP_ROBOT else [SCOOP]
