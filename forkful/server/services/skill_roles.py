"""Which of a robot's skills each task uses: its roles (:mod:`forkful.skills.roles`).

Each assignment is a row, never changed: the newest row of a (robot, role) is the
skill in the role, the older ones its history, so a role can always be put back to a
skill it had. Feeding asks for the ``scoop`` role, plating for the ``pickup`` role.
Transferring, promoting (with a role) and assigning write rows; a skill that holds a
role cannot be deleted; one that held one drops out of the role's history when it is.
"""

from __future__ import annotations

from sqlalchemy import delete, func, select
from sqlalchemy.orm import Session

from forkful.errors import ConflictError, NotFoundError
from forkful.robots.models.registry import load_robot
from forkful.server.schemas.skills import RoleEntry, RolePublic
from forkful.server.storage.database import Database
from forkful.server.storage.models import SkillRoleRow, SkillRow, aware, utcnow
from forkful.skills.roles import ROLES, check_role, roles_of_robot


def holders(s: Session, robot: str | None = None) -> dict[tuple[str, str], int]:
    """(robot, role) -> the skill id in that role now, for one robot or all."""
    newest = select(func.max(SkillRoleRow.id)).group_by(SkillRoleRow.robot, SkillRoleRow.role)
    if robot is not None:
        newest = newest.where(SkillRoleRow.robot == robot)
    rows = s.scalars(select(SkillRoleRow).where(SkillRoleRow.id.in_(newest)))
    return {(r.robot, r.role): r.skill_id for r in rows}


def roles_of(s: Session, row: SkillRow) -> list[str]:
    """The roles ``row`` holds on its robot now."""
    return sorted(role for (_, role), skill_id in holders(s, row.robot).items()
                  if skill_id == row.id)


def put(s: Session, row: SkillRow, role: str, action: str, token_id: int | None) -> None:
    """Put ``row`` in ``role`` of its robot (a no-op if it holds it already)."""
    check_role(role, row.robot)
    if holders(s, row.robot).get((row.robot, role)) == row.id:
        return
    s.add(SkillRoleRow(robot=row.robot, role=role, skill_id=row.id, action=action,
                       token_id=token_id, created_at=utcnow()))
    s.flush()


def forget(s: Session, row: SkillRow) -> None:
    """Before ``row`` is deleted: refused if it holds a role, else out of the history."""
    held = roles_of(s, row)
    if held:
        raise ConflictError(
            f"skill {row.id} ({row.name!r}) is {row.robot}'s {' and '.join(held)} skill, which "
            f"{'these tasks use' if len(held) > 1 else 'a task uses'}; put another skill in "
            f"the role first (PUT /api/robots/{row.robot}/roles/{held[0]})")
    s.execute(delete(SkillRoleRow).where(SkillRoleRow.skill_id == row.id))


class SkillRoles:
    """The roles of every robot, read and assigned."""

    def __init__(self, db: Database) -> None:
        self.db = db

    def skill_id(self, robot: str, role: str) -> int | None:
        """The skill ``robot``'s ``role`` uses now; None when it has none yet."""
        check_role(role, robot)
        with self.db.read() as s:
            return holders(s, robot).get((robot, role))

    def of_robot(self, robot: str) -> list[RolePublic]:
        """Every role of ``robot``: its skill now and its history, newest first."""
        load_robot(robot)  # names the valid robots if unknown
        with self.db.read() as s:
            rows = list(s.scalars(select(SkillRoleRow).where(SkillRoleRow.robot == robot)
                                  .order_by(SkillRoleRow.id.desc())))
            skills = {k.id: k for k in s.scalars(select(SkillRow).where(
                SkillRow.id.in_({r.skill_id for r in rows})))}
            out = []
            for role in roles_of_robot(robot):
                task = ROLES[role]
                history = [r for r in rows if r.role == role]
                now = skills.get(history[0].skill_id) if history else None
                out.append(RolePublic(
                    robot=robot, role=role, task=task,
                    skill_id=None if now is None else now.id,
                    skill_name=None if now is None else now.name,
                    version=None if now is None else now.current,
                    history=[RoleEntry(skill_id=r.skill_id,
                                       skill_name=getattr(skills.get(r.skill_id), "name", None),
                                       action=r.action, by=r.token_id,
                                       at=aware(r.created_at)) for r in history]))
            return out

    def assign(self, robot: str, role: str, skill_id: int, token_id: int | None = None
               ) -> RolePublic:
        """Put skill ``skill_id`` (one of ``robot``'s) in ``robot``'s ``role``."""
        load_robot(robot)
        check_role(role, robot)
        with self.db.write() as s:
            row = s.get(SkillRow, skill_id)
            if row is None:
                raise NotFoundError(f"no skill {skill_id}")
            if row.robot != robot:
                raise ConflictError(f"skill {skill_id} ({row.name!r}) is {row.robot}'s; a "
                                    f"role of {robot} takes one of {robot}'s skills (transfer "
                                    "it first: POST /api/skills/{id}/transfer)")
            put(s, row, role, "assign", token_id)
        return next(r for r in self.of_robot(robot) if r.role == role)

    def adopt_named(self) -> int:
        """Every robot with no skill in a role but a skill named like it (a store made
        before roles existed, the seeded samples) gets that skill in the role."""
        adopted = 0
        with self.db.write() as s:
            held = holders(s)
            for row in s.scalars(select(SkillRow).where(SkillRow.name.in_(list(ROLES)))):
                if (row.robot, row.name) not in held and row.name in roles_of_robot(row.robot):
                    put(s, row, row.name, "adopt", None)
                    adopted += 1
        return adopted
