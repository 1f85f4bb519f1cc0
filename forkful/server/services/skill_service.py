"""Skills in the store: create, read, promote, roll back, transfer; their motions.

A skill is a named task motion of one robot. Its versions are kept for ever and
never changed; ``current`` says which one tasks use. Version 1 is the
demonstration it was made from (or the built-in sample). A promotion adds the
successful proposal of a session as a new version and makes it current; a rollback
makes an earlier version current again. Both are logged with the token and the time.
A task uses the skill in its role (:mod:`forkful.server.services.skill_roles`), so a
skill can be renamed, and deleted once no role holds it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from sqlalchemy import delete, func, select, update
from sqlalchemy.orm import Session

from forkful.errors import ConflictError, NotFoundError
from forkful.robots.models.registry import load_robot
from forkful.server.schemas.skills import (
    PromoteCreate,
    RollbackCreate,
    SkillCreate,
    SkillPublic,
    SkillTransferCreate,
    SkillUpdate,
    SkillVersionPublic,
    SkillVersionSummary,
)
from forkful.server.services import skill_roles
from forkful.server.services.skill_roles import SkillRoles
from forkful.server.services.teaching_service import TeachingService
from forkful.server.storage.models import (
    SessionRow,
    SkillRow,
    SkillVersionRow,
    aware,
    decode_array,
    encode_array,
    utcnow,
)
from forkful.skills.roles import PICKUP, PICKUP_ROBOT, SCOOP, check_role, roles_of_robot
from forkful.skills.samples import (
    sample_pickup,
    sample_robots,
    sample_scoop,
)
from forkful.skills.skill_motion import SkillMotion
from forkful.skills.skill_transfer import transfer_skill
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.teaching.task_frame import TaskFrame

#: (robot, times [s], joints [rad], the arm made it) -> (safe, reason): a simulation check.
Checker = Callable[[str, np.ndarray, np.ndarray, bool], tuple[bool, str]]



class SkillService:
    """The store's skills, over the teaching service's database."""

    def __init__(self, teaching: TeachingService, check: Checker | None = None) -> None:
        self.teaching, self.db = teaching, teaching.db
        self.check = check
        self.roles = SkillRoles(self.db)

    # -- reading ------------------------------------------------------------------------
    def _row(self, s: Session, skill_id: int) -> SkillRow:
        row = s.get(SkillRow, skill_id)
        if row is None:
            raise NotFoundError(f"no skill {skill_id}")
        return row

    @staticmethod
    def _version_rows(s: Session, skill_id: int) -> list[SkillVersionRow]:
        return list(s.scalars(select(SkillVersionRow).where(SkillVersionRow.skill_id == skill_id)
                              .order_by(SkillVersionRow.number)))

    @staticmethod
    def _summary(v: SkillVersionRow, current: int) -> SkillVersionSummary:
        base = v.baseline_roughness
        saved = 0.0 if base <= 0 else max(0.0, 1.0 - v.roughness / base)
        return SkillVersionSummary(
            number=v.number, origin=v.origin, kind=v.kind,  # type: ignore[arg-type]
            frame=list(v.frame), demonstration_id=v.demonstration_id,
            session_id=v.session_id, proposal=v.proposal_n, delta=v.delta,
            roughness=v.roughness, baseline_roughness=base, saved=saved, safety=v.safety,
            safety_reason=v.safety_reason or "", promoted_by=v.token_id, note=v.note or "",
            created_at=aware(v.created_at), current=v.number == current)

    def _public(self, s: Session, row: SkillRow) -> SkillPublic:
        versions = [self._summary(v, row.current) for v in self._version_rows(s, row.id)]
        sessions = list(s.scalars(select(SessionRow.id).where(SessionRow.skill_id == row.id)
                                  .order_by(SessionRow.id)))
        demos = {v.demonstration_id for v in versions if v.demonstration_id is not None}
        demos |= set(s.scalars(select(SessionRow.demonstration_id)
                               .where(SessionRow.skill_id == row.id)))
        return SkillPublic(
            id=row.id, name=row.name, robot=row.robot, kind=row.kind,  # type: ignore[arg-type]
            frame=list(row.frame), current_version=row.current,
            current=next(v for v in versions if v.current), versions=versions,
            source_skill_id=row.source_skill_id, sessions=sessions,
            demonstrations=sorted(demos), log=list(row.log or []),
            roles=skill_roles.roles_of(s, row),
            created_at=aware(row.created_at), updated_at=aware(row.updated_at))

    def list_skills(self, robot: str | None = None) -> list[SkillPublic]:
        with self.db.read() as s:
            query = select(SkillRow).order_by(SkillRow.robot, SkillRow.name)
            if robot is not None:
                query = query.where(SkillRow.robot == robot)
            return [self._public(s, r) for r in s.scalars(query)]

    def get(self, skill_id: int) -> SkillPublic:
        with self.db.read() as s:
            return self._public(s, self._row(s, skill_id))

    def for_role(self, robot: str, role: str) -> SkillPublic | None:
        """The skill ``robot``'s ``role`` uses (what its task runs); None: none yet."""
        skill_id = self.roles.skill_id(robot, role)
        return None if skill_id is None else self.get(skill_id)

    def _version_row(self, s: Session, row: SkillRow, number: int | None) -> SkillVersionRow:
        number = row.current if number is None else number
        v = s.scalar(select(SkillVersionRow).where(SkillVersionRow.skill_id == row.id,
                                                   SkillVersionRow.number == number))
        if v is None:
            last = s.scalar(select(func.max(SkillVersionRow.number))
                            .where(SkillVersionRow.skill_id == row.id))
            raise NotFoundError(f"skill {row.id} has no version {number}; its versions are "
                                f"1..{last}")
        return v

    def motion(self, skill_id: int, number: int | None = None) -> tuple[SkillMotion, int]:
        """A version's motion (default: the current one) and its number."""
        with self.db.read() as s:
            row = self._row(s, skill_id)
            v = self._version_row(s, row, number)
            times = decode_array(v.times, (v.n,))
            samples = decode_array(v.positions, (v.n, v.width))
            frame = TaskFrame.from_list(v.frame)
            name = f"{row.name} v{v.number}"
            if v.kind == "pose":
                return SkillMotion.from_poses(row.robot, frame, times, samples, name), v.number
            return SkillMotion.from_joints(row.robot, frame, times, samples, name), v.number

    def version(self, skill_id: int, number: int) -> SkillVersionPublic:
        motion, _ = self.motion(skill_id, number)
        with self.db.read() as s:
            row = self._row(s, skill_id)
            v = self._version_row(s, row, number)
            summary = self._summary(v, row.current)
        return SkillVersionPublic(**summary.model_dump(), joint_names=list(v.joint_names),
                                  times=motion.times.tolist(),
                                  positions=motion.samples().tolist(),
                                  tool_path=motion.tip_in_frame().tolist())

    def versions(self, skill_id: int) -> list[SkillVersionSummary]:
        return self.get(skill_id).versions

    # -- writing ------------------------------------------------------------------------
    def _safety(self, motion: SkillMotion, performed: bool) -> tuple[str, str]:
        if motion.joints is None or self.check is None:
            return "unchecked", ""
        safe, reason = self.check(motion.robot, motion.times, motion.joints, performed)
        return ("safe" if safe else "unsafe"), reason

    @staticmethod
    def _add_version(s: Session, row: SkillRow, motion: SkillMotion, origin: str,
                     baseline: float, token_id: int | None, safety: tuple[str, str],
                     **source: Any) -> SkillVersionRow:
        number = (s.scalar(select(func.max(SkillVersionRow.number))
                           .where(SkillVersionRow.skill_id == row.id)) or 0) + 1
        samples = motion.samples()
        v = SkillVersionRow(
            skill_id=row.id, number=number, origin=origin, kind=motion.kind,
            frame=motion.frame.to_list(),
            roughness=motion.roughness,
            baseline_roughness=baseline, safety=safety[0], safety_reason=safety[1],
            joint_names=(list(load_robot(row.robot).joint_names) if motion.joints is not None
                         else ["x", "y", "z", "qw", "qx", "qy", "qz"]),
            n=len(motion.times), width=samples.shape[1], times=encode_array(motion.times),
            positions=encode_array(samples), token_id=token_id, created_at=utcnow(), **source)
        s.add(v)
        s.flush()
        return v

    def _log(self, s: Session, row: SkillRow, action: str, to: int, token_id: int | None,
             **extra: Any) -> None:
        """Make version ``to`` current, and log who did it."""
        entry = {"at": utcnow().isoformat(), "action": action, "from": row.current, "to": to,
                 "by": token_id, **extra}
        version = self._version_row(s, row, to)
        row.log = [*(row.log or []), entry]
        row.current, row.updated_at = to, utcnow()
        row.kind, row.frame = version.kind, list(version.frame)

    def _new_skill(self, s: Session, name: str, motion: SkillMotion, origin: str,
                   token_id: int | None, safety: tuple[str, str],
                   source_skill_id: int | None = None, **source: Any) -> SkillRow:
        taken = s.scalar(select(SkillRow.id).where(SkillRow.robot == motion.robot,
                                                   SkillRow.name == name))
        if taken is not None:
            raise ConflictError(f"{motion.robot} already has a skill named {name!r} "
                                f"(skill {taken}); promote into it or choose another name")
        row = SkillRow(name=name, robot=motion.robot, kind=motion.kind,
                       frame=motion.frame.to_list(), current=1, source_skill_id=source_skill_id,
                       log=[], created_at=utcnow(), updated_at=utcnow())
        s.add(row)
        s.flush()
        self._add_version(s, row, motion, origin, motion.roughness, token_id, safety,
                          **source)
        row.log = [{"at": utcnow().isoformat(), "action": "create", "from": None, "to": 1,
                    "by": token_id}]
        return row

    def _demo_motion(self, demonstration_id: int, frame: list[float] | None
                     ) -> tuple[SkillMotion, bool]:
        """The demonstration as a motion at ``frame`` (default: under its deepest point),
        and whether the arm itself made it (kinesthetic)."""
        demo = self.teaching.get_demonstration(demonstration_id)
        if demo.robot is None:
            raise ConflictError(f"demonstration {demonstration_id} is of no robot; a skill "
                                "is a robot's motion")
        q, times = np.array(demo.positions), np.array(demo.times)
        task = (TaskFrame.from_list(frame) if frame is not None else
                TaskFrame.of_joints(demo.robot, q))
        motion = SkillMotion.from_joints(demo.robot, task, times, q, demo.name)
        return motion, demo.source == "kinesthetic"

    def create(self, body: SkillCreate, token_id: int | None = None) -> SkillPublic:
        """A skill whose version 1 is demonstration ``body.demonstration_id``."""
        motion, performed = self._demo_motion(body.demonstration_id, body.frame)
        safety = self._safety(motion, performed)
        with self.db.write() as s:
            row = self._new_skill(s, body.name, motion, "demonstration", token_id, safety,
                                  demonstration_id=body.demonstration_id)
            return self._public(s, row)

    def seed_samples(self) -> int:
        """Give every robot with a teaching scene the sample scoop, if it has no scoop,
        and the Niryo One the sample pickup (plating), if it has none."""
        added = 0
        samples = [(robot, SCOOP, sample_scoop) for robot in sample_robots()]
        samples.append((PICKUP_ROBOT, PICKUP, lambda _robot: sample_pickup()))
        with self.db.write() as s:
            for robot, name, make in samples:
                if s.scalar(select(SkillRow.id).where(SkillRow.robot == robot,
                                                      SkillRow.name == name)) is None:
                    self._new_skill(s, name, make(robot), "sample", None, ("unchecked", ""))
                    added += 1
        self.roles.adopt_named()  # the samples (and skills named like a role) take it
        return added

    def rename(self, skill_id: int, body: SkillUpdate, token_id: int | None = None
               ) -> SkillPublic:
        """Give the skill another name (unique among its robot's skills); logged."""
        with self.db.write() as s:
            row = self._row(s, skill_id)
            if body.name != row.name:
                taken = s.scalar(select(SkillRow.id).where(SkillRow.robot == row.robot,
                                                           SkillRow.name == body.name))
                if taken is not None:
                    raise ConflictError(f"{row.robot} already has a skill named "
                                        f"{body.name!r} (skill {taken}); choose another name")
                row.log = [*(row.log or []), {"at": utcnow().isoformat(), "action": "rename",
                                              "from": row.current, "to": row.current,
                                              "by": token_id, "old_name": row.name,
                                              "name": body.name}]
                row.name, row.updated_at = body.name, utcnow()
            return self._public(s, row)

    def delete(self, skill_id: int) -> None:
        """Delete a skill and its versions; refused (409) while a role holds it. Its
        sessions and the skills transferred from it stay, no longer linked to it."""
        with self.db.write() as s:
            row = self._row(s, skill_id)
            skill_roles.forget(s, row)
            s.execute(update(SessionRow).where(SessionRow.skill_id == row.id)
                      .values(skill_id=None))
            s.execute(update(SkillRow).where(SkillRow.source_skill_id == row.id)
                      .values(source_skill_id=None))
            s.execute(delete(SkillVersionRow).where(SkillVersionRow.skill_id == row.id))
            s.delete(row)

    def promote(self, session_id: int, body: PromoteCreate,
                token_id: int | None = None) -> SkillPublic:
        """Make a session's success (default: its best) the current version of its skill
        (and, with ``body.role``, put the skill in that role of its robot)."""
        if body.role is not None:
            check_role(body.role)
        session = self.teaching.get_session(session_id)
        n = body.proposal if body.proposal is not None else session.best_proposal_id
        if n is None:
            raise ConflictError(f"session {session_id} has no successful proposal yet; "
                                "only a success can be promoted")
        proposal = self.teaching.get_proposal(session_id, n)
        if proposal.label is not True:
            said = "not labelled" if proposal.label is None else "a failure"
            raise ConflictError(f"proposal {n} of session {session_id} is {said}; only a "
                                "success can be promoted")
        skill_id = body.skill_id or session.skill_id
        if skill_id is None and not body.skill_name:
            raise ConflictError(f"session {session_id} improves no skill yet: give skill_id "
                                "(an existing skill) or skill_name (a new one)")
        # Where it was taught: the automatic teacher's food, else the demonstration's
        # deepest point (the default a skill made from it would have).
        taught, performed = self._demo_motion(
            session.demonstration_id, session.teacher["frame"] if session.teacher else None)
        first = None
        if skill_id is None:  # a new skill: its version 1, the demonstration, is checked
            first = self._safety(taught, performed)
        with self.db.write() as s:
            if skill_id is None:
                assert body.skill_name and first is not None
                row = self._new_skill(s, body.skill_name, taught, "demonstration", token_id,
                                      first, demonstration_id=session.demonstration_id)
            else:
                row = self._row(s, skill_id)
            if row.robot != session.robot:
                raise ConflictError(f"skill {row.id} ({row.name!r}) is for {row.robot}; "
                                    f"session {session_id} is for {session.robot}")
            same = s.scalar(select(SkillVersionRow).where(
                SkillVersionRow.skill_id == row.id, SkillVersionRow.session_id == session_id,
                SkillVersionRow.proposal_n == n))
            if same is not None:  # promoted before: use it again, no second copy
                if same.number != row.current:
                    self._log(s, row, "promote", same.number, token_id)
                if body.role is not None:
                    skill_roles.put(s, row, body.role, "promote", token_id)
                return self._public(s, row)
            motion = SkillMotion.from_joints(row.robot, taught.frame, np.array(proposal.times),
                                             np.array(proposal.positions))
            v = self._add_version(s, row, motion, "proposal", session.demo_roughness,
                                  token_id, (proposal.safety if proposal.safety != "skipped"
                                             else "unchecked", proposal.safety_reason),
                                  demonstration_id=session.demonstration_id,
                                  session_id=session_id, proposal_n=n, delta=proposal.delta,
                                  note=body.note)
            self._log(s, row, "promote", v.number, token_id, session=session_id, proposal=n)
            s.execute(update(SessionRow).where(SessionRow.id == session_id,
                                               SessionRow.skill_id.is_(None))
                      .values(skill_id=row.id))
            if body.role is not None:
                skill_roles.put(s, row, body.role, "promote", token_id)
            return self._public(s, row)

    def rollback(self, skill_id: int, body: RollbackCreate,
                 token_id: int | None = None) -> SkillPublic:
        """Use an earlier version again (default: the one before the current)."""
        with self.db.write() as s:
            row = self._row(s, skill_id)
            target = body.version if body.version is not None else row.current - 1
            if target < 1:
                raise ConflictError(f"skill {skill_id} is at version 1, its first; there is "
                                    "nothing to roll back to")
            self._version_row(s, row, target)  # it exists
            if target != row.current:
                self._log(s, row, "rollback", target, token_id)
            return self._public(s, row)

    def tool_path(self, skill_id: int) -> PoseTrajectory:
        """The current version's tool path in its robot's base frame (that arm's spoon
        tip), as workspace maps take it."""
        return self.motion(skill_id)[0].base_path()

    def transfer(self, skill_id: int, body: SkillTransferCreate,
                 token_id: int | None = None) -> SkillPublic:
        """A derived skill for ``body.robot``: the current version's tool path carried to
        that arm by :func:`forkful.skills.skill_transfer.transfer_skill` (place, rotate,
        follow, check, choose, then the simulation check); ConflictError when no candidate
        passes. The version's note names the turn and the place."""
        load_robot(body.robot)  # names the valid robots if unknown
        motion, number = self.motion(skill_id)
        source = self.get(skill_id)
        if motion.joints is None:
            raise ConflictError(f"skill {skill_id}'s current version holds tool poses whose "
                                "turns are relative to how the arm holds its spoon; only a "
                                "joint version (a taught motion) transfers")
        robot = body.robot
        roles = ([r for r in source.roles if r in roles_of_robot(robot)] if body.role is None
                 else [] if body.role == "none" else [check_role(body.role, robot)])
        if robot == source.robot:
            raise ConflictError(f"skill {skill_id} is already {robot}'s; transfer moves a "
                                "skill to another robot")
        moved = transfer_skill(motion, robot, lambda m: self._safety(m, False), body.frame,
                               label=f"skill {skill_id}")
        with self.db.write() as s:
            name = body.name or self._free_name(s, robot, source.name, source.robot)
            row = self._new_skill(s, name, moved.motion, "transfer", token_id,
                                  moved.safety, source_skill_id=skill_id,
                                  note=f"from skill {skill_id} v{number} on {source.robot}, "
                                       f"turned {np.degrees(moved.angle):.0f}° ("
                                       f"{moved.feasible} of {len(moved.result.candidates)} "
                                       f"candidates feasible), at food "
                                       f"{moved.place.describe()}"
                                       + (f", {moved.stretch:.2g}× slower for its joint "
                                          "limits" if moved.stretch > 1.0 else ""))
            for role in roles:  # the task on that robot uses it from now on
                skill_roles.put(s, row, role, "transfer", token_id)
            return self._public(s, row)

    @staticmethod
    def _free_name(s: Session, robot: str, name: str, source_robot: str) -> str:
        """``name``, or ``"NAME from SOURCE"`` (numbered) when ``robot`` has it already."""
        taken = set(s.scalars(select(SkillRow.name).where(SkillRow.robot == robot)))
        candidates = [name, f"{name} from {source_robot}"] + [
            f"{name} from {source_robot} ({k})" for k in range(2, 1000)]
        return next(c for c in candidates if c not in taken)
