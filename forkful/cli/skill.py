"""``forkful skill ...``: skills from the command line, on the store, no server needed.

    forkful skill list [--robot R] [--json]
    forkful skill show ID [--json]
    forkful skill create --name NAME --demonstration ID [--frame X Y Z QW QX QY QZ]
    forkful skill teach --demonstration ID [--skill ID] [--food rice] [--promote]
    forkful skill promote --session ID [--proposal N] [--skill ID | --name NAME]
    forkful skill rollback ID [--version V]
    forkful skill transfer ID --robot R [--food X Y] [--name NAME] [--role ROLE|none]
    forkful skill rename ID NAME
    forkful skill delete ID
    forkful skill roles ROBOT
    forkful skill assign ID ROLE
    forkful skill feed --robot R [--bites 3] [--version V] [--food rice]

A task uses the skill in its robot's role: ``scoop`` (feeding), ``pickup`` (plating).
``assign`` puts a skill in a role; the one there before stays in the role's history.

``teach`` runs a session unattended: the automatic teacher in simulation answers
every proposal (simulated food), and ``--promote`` makes its best success current.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any


@contextmanager
def _services(args: argparse.Namespace) -> Iterator[tuple[Any, Any, Any]]:
    """The store's teaching, safety and skill services, the safety worker closed after."""
    from forkful.cli.common import settings_from
    from forkful.server.bootstrap import open_database
    from forkful.server.services.safety_service import SafetyService
    from forkful.server.services.skill_service import SkillService
    from forkful.server.services.teaching_service import TeachingService

    settings = settings_from(args)
    teaching = TeachingService(open_database(settings))
    safety = SafetyService(teaching, settings.safety_config())
    skills = SkillService(teaching, check=safety.check_now)
    skills.seed_samples()
    try:
        yield teaching, safety, skills
    finally:
        safety.close()


def _print_skill(skill: Any, as_json: bool) -> None:
    if as_json:
        print(skill.model_dump_json())
        return
    roles = f"; role {', '.join(skill.roles)}" if skill.roles else ""
    print(f"skill {skill.id} {skill.name!r} on {skill.robot}: version {skill.current_version} "
          f"of {len(skill.versions)} in use{roles}; frame {[round(v, 3) for v in skill.frame]}")
    print(f"{'ver':>3}  {'origin':<13} {'kind':<5} {'from':<16} {'roughness':>11} "
          f"{'saved':>6}  {'safety':<9} note")
    for v in skill.versions:
        where = (f"session {v.session_id} #{v.proposal}" if v.session_id is not None
                 else f"demo {v.demonstration_id}" if v.demonstration_id else "")
        mark = "*" if v.current else " "
        print(f"{v.number:>3}{mark} {v.origin:<13} {v.kind:<5} {where:<16} {v.roughness:>11.4g} "
              f"{v.saved:>6.0%}  {v.safety:<9} {v.note}")


def _list(args: argparse.Namespace) -> int:
    with _services(args) as (_, _, skills):
        found = skills.list_skills(args.robot)
        if args.json:
            print(json.dumps([s.model_dump(mode="json") for s in found]))
            return 0
        for s in found:
            print(f"{s.id:>4}  {s.robot:<16} {s.name:<24} v{s.current_version}/"
                  f"{len(s.versions)}  {s.current.origin:<13} roughness "
                  f"{s.current.roughness:.4g}")
        return 0


def _show(args: argparse.Namespace) -> int:
    with _services(args) as (_, _, skills):
        _print_skill(skills.get(args.id), args.json)
        return 0


def _create(args: argparse.Namespace) -> int:
    from forkful.server.schemas.skills import SkillCreate

    with _services(args) as (_, _, skills):
        _print_skill(skills.create(SkillCreate(name=args.name,
                                               demonstration_id=args.demonstration,
                                               frame=args.frame)), args.json)
        return 0


def _teach(args: argparse.Namespace) -> int:
    from forkful.server.schemas.core import SessionCreate, TeacherCreate
    from forkful.server.schemas.skills import PromoteCreate

    with _services(args) as (teaching, safety, skills):
        session, _ = teaching.create_session(SessionCreate(
            demonstration_id=args.demonstration, delta0=args.delta0,
            max_iterations=args.iterations, skill_id=args.skill,
            teacher=TeacherCreate(food=args.food)))
        teacher = session.teacher or {}
        if not args.json:
            print(f"session {session.id}: the simulated {args.food} teaches; the demonstration "
                  f"scoops {teacher.get('demonstration_grams', 0):.2f} g, each proposal needs "
                  f"{teacher.get('required_grams', 0):.2f} g")
        shown = 0
        while True:
            view = teaching.get_session(session.id)
            for p in view.history[shown:]:
                if p.label is None:
                    break
                shown += 1
                if not args.json:
                    said = "success" if p.label else "failure"
                    print(f"{p.n:>4}  δ {p.delta:<10.5g} {said:<8} roughness {p.roughness:<10.4g}"
                          f" {p.note}")
            if view.state == "done":
                break
            safety.wait_idle(timeout=1.0)
            time.sleep(0.01)
        out: dict[str, Any] = {"session": view.id, "demo_roughness": view.demo_roughness,
                               "best_roughness": view.best_roughness,
                               "best_proposal": view.best_proposal_id}
        if args.promote:
            skill = skills.promote(view.id, PromoteCreate(skill_id=args.skill,
                                                          skill_name=args.name))
            out["skill"] = skill.id
            out["version"] = skill.current_version
        if args.json:
            print(json.dumps(out))
        else:
            print(f"done: roughness {view.demo_roughness:.4g} -> {view.best_roughness:.4g}"
                  + (f"; skill {out['skill']} is at version {out['version']}"
                     if args.promote else ""))
        return 0


def _promote(args: argparse.Namespace) -> int:
    from forkful.server.schemas.skills import PromoteCreate

    with _services(args) as (_, _, skills):
        _print_skill(skills.promote(args.session, PromoteCreate(
            proposal=args.proposal, skill_id=args.skill, skill_name=args.name,
            note=args.note)), args.json)
        return 0


def _rollback(args: argparse.Namespace) -> int:
    from forkful.server.schemas.skills import RollbackCreate

    with _services(args) as (_, _, skills):
        _print_skill(skills.rollback(args.id, RollbackCreate(version=args.version)), args.json)
        return 0


def _transfer(args: argparse.Namespace) -> int:
    from forkful.server.schemas.skills import SkillTransferCreate
    from forkful.skills.samples import plate_frame

    with _services(args) as (_, _, skills):
        # The food's surface at the height of the robot's own dish (its plate's top).
        top = float(plate_frame(args.robot).position[2]) if args.food is not None else 0.0
        frame = None if args.food is None else [*args.food, top, 1.0, 0.0, 0.0, 0.0]
        _print_skill(skills.transfer(args.id, SkillTransferCreate(
            robot=args.robot, frame=frame, name=args.name, role=args.role)), args.json)
        return 0


def _rename(args: argparse.Namespace) -> int:
    from forkful.server.schemas.skills import SkillUpdate

    with _services(args) as (_, _, skills):
        _print_skill(skills.rename(args.id, SkillUpdate(name=args.name)), args.json)
        return 0


def _delete(args: argparse.Namespace) -> int:
    with _services(args) as (_, _, skills):
        name = skills.get(args.id).name
        skills.delete(args.id)
        print(json.dumps({"deleted": args.id}) if args.json
              else f"skill {args.id} ({name!r}) deleted, with its versions")
        return 0


def _print_roles(roles: list[Any], as_json: bool) -> None:
    if as_json:
        print(json.dumps([r.model_dump(mode="json") for r in roles]))
        return
    for r in roles:
        now = (f"skill {r.skill_id} {r.skill_name!r} v{r.version}" if r.skill_id is not None
               else "none (the task's built-in sample)")
        before = ", ".join(f"{h.skill_id} ({h.action})" for h in r.history[1:])
        print(f"{r.robot} {r.role:<7} {now}" + (f"; before: {before}" if before else "")
              + f"  [{r.task}]")


def _roles(args: argparse.Namespace) -> int:
    with _services(args) as (_, _, skills):
        _print_roles(skills.roles.of_robot(args.robot), args.json)
        return 0


def _assign(args: argparse.Namespace) -> int:
    with _services(args) as (_, _, skills):
        robot = skills.get(args.id).robot
        _print_roles([skills.roles.assign(robot, args.role, args.id)], args.json)
        return 0


def _feed(args: argparse.Namespace) -> int:
    from forkful.feeding.feeding_loop import FeedingConfig, FeedingLoop
    from forkful.robots.robot import make_robot
    from forkful.robots.simulation.sim_robot import SimRobotConfig
    from forkful.server.services.feeding_service import CONTROL_RATE_HZ, FeedingService

    with _services(args) as (_, _, skills):
        scoop, label = FeedingService(skills=skills).scoop(args.robot, args.version)
        sim = make_robot(SimRobotConfig(model=args.robot, control_period=1 / CONTROL_RATE_HZ,
                                        velocity_scale=1.0))
        with sim:
            status = FeedingLoop(sim, FeedingConfig(food=args.food, bites=args.bites,
                                                    seed=args.seed),
                                 scoop=scoop, scoop_label=label).run()
        if args.json:
            print(json.dumps({"state": status.state, "skill": status.skill,
                              "grams_fed": status.grams_fed, "scoops": status.scoop_log}))
        else:
            scoops: dict[int, int] = {}  # a bite may take more than one scoop
            for s in status.scoop_log:
                k = scoops[s["bite"]] = scoops.get(s["bite"], 0) + 1
                print(f"bite {s['bite']}, scoop {k}: {s['grams']:.2f} g with {s['skill']} at "
                      f"{s['place']} m")
            print(f"{status.state}: {status.grams_fed:.1f} g fed"
                  + ("" if status.state == "done" else f" ({status.log[-1].note})"))
        return 0 if status.state == "done" else 1


def add_commands(sub: Any, common: argparse.ArgumentParser) -> None:
    """``forkful skill ACTION``: the subcommands above."""
    skill = sub.add_parser("skill", help="skills: what was taught, improved and is used")
    actions = skill.add_subparsers(dest="skill_command", metavar="ACTION", required=True)
    out = argparse.ArgumentParser(add_help=False)
    out.add_argument("--json", action="store_true", help="print JSON")
    ls = actions.add_parser("list", parents=[common, out], help="every skill")
    ls.add_argument("--robot", default=None)
    ls.set_defaults(func=_list)
    show = actions.add_parser("show", parents=[common, out], help="a skill and its versions")
    show.add_argument("id", type=int)
    show.set_defaults(func=_show)
    create = actions.add_parser("create", parents=[common, out],
                                help="a skill from a demonstration (its version 1)")
    create.add_argument("--name", required=True)
    create.add_argument("--demonstration", type=int, required=True)
    create.add_argument("--frame", type=float, nargs=7, default=None,
                        metavar=("X", "Y", "Z", "QW", "QX", "QY", "QZ"),
                        help="the food's pose [m] (default: under the deepest tool point)")
    create.set_defaults(func=_create)
    teach = actions.add_parser("teach", parents=[common, out],
                               help="improve a demonstration unattended (simulated food)")
    teach.add_argument("--demonstration", type=int, required=True)
    teach.add_argument("--skill", type=int, default=None, help="the skill it improves")
    teach.add_argument("--name", default=None, help="a new skill's name, with --promote")
    teach.add_argument("--food", default="rice", choices=["rice", "nuts"])
    teach.add_argument("--delta0", type=float, default=0.05, help="first δ [rad] (0.05)")
    teach.add_argument("--iterations", type=int, default=8, help="labels (8)")
    teach.add_argument("--promote", action="store_true", help="promote the best success")
    teach.set_defaults(func=_teach)
    promote = actions.add_parser("promote", parents=[common, out],
                                 help="a session's success becomes its skill's version")
    promote.add_argument("--session", type=int, required=True)
    promote.add_argument("--proposal", type=int, default=None, help="default: the best")
    which = promote.add_mutually_exclusive_group()
    which.add_argument("--skill", type=int, default=None)
    which.add_argument("--name", default=None, help="make a new skill of this name")
    promote.add_argument("--note", default="")
    promote.set_defaults(func=_promote)
    rollback = actions.add_parser("rollback", parents=[common, out],
                                  help="use an earlier version again")
    rollback.add_argument("id", type=int)
    rollback.add_argument("--version", type=int, default=None, help="default: the one before")
    rollback.set_defaults(func=_rollback)
    transfer = actions.add_parser("transfer", parents=[common, out],
                                  help="a derived skill for another robot (chapter 5)")
    transfer.add_argument("id", type=int)
    transfer.add_argument("--robot", required=True)
    transfer.add_argument("--food", type=float, nargs=2, default=None, metavar=("X", "Y"),
                          help="where the food is [m] in that robot's base frame, at its "
                          "dish's height; default: its dish (its plate, or first bowl)")
    transfer.add_argument("--name", default=None,
                          help="default: the same, or 'NAME from ROBOT' when it is taken")
    transfer.add_argument("--role", default=None, help="the role it takes there (scoop, "
                          "pickup) or none; default: the roles it has on its own robot")
    transfer.set_defaults(func=_transfer)
    rename = actions.add_parser("rename", parents=[common, out], help="rename a skill")
    rename.add_argument("id", type=int)
    rename.add_argument("name")
    rename.set_defaults(func=_rename)
    remove = actions.add_parser("delete", parents=[common, out],
                                help="delete a skill no role holds, with its versions")
    remove.add_argument("id", type=int)
    remove.set_defaults(func=_delete)
    roles = actions.add_parser("roles", parents=[common, out],
                               help="which skill each task uses on a robot, and before")
    roles.add_argument("robot")
    roles.set_defaults(func=_roles)
    assign = actions.add_parser("assign", parents=[common, out],
                                help="put a skill in a role of its robot (scoop, pickup)")
    assign.add_argument("id", type=int)
    assign.add_argument("role")
    assign.set_defaults(func=_assign)
    feed = actions.add_parser("feed", parents=[common, out],
                              help="feed in simulation with the skill in the robot's "
                                   "scoop role")
    feed.add_argument("--robot", required=True)
    feed.add_argument("--version", type=int, default=None, help="default: the current")
    feed.add_argument("--bites", type=int, default=3)
    feed.add_argument("--food", default="rice", choices=["rice", "nuts"])
    feed.add_argument("--seed", type=int, default=0)
    feed.set_defaults(func=_feed)
