"""The ``forkful`` command line. Every command takes ``--data-dir`` and ``--database-url``
and needs no running server.

    forkful serve [--host 127.0.0.1] [--port 8000]
    forkful worker --database-url postgresql://...   (the queue's safety checks and jobs)
    forkful studio --database-url postgresql://... [--viser-host H] [--viser-port 8080]
    forkful token create [--role admin|labeler] [--session ID] [--expires 8h]
    forkful psps-demo [--iterations 6] [--delta0 5] [--json] [--plot PATH]
    forkful workspace --robot ur5 [--trajectory FILE] [--rotations 16] [--resolution 0.02]
    forkful transfer --robot ur5 --food X Y [--trajectory FILE] [--out FILE]
    forkful detect IMAGE --sample tomato=PATH --background PATH [--roi x,y;...] [--overlay OUT]
    forkful spoon IMAGE... --empty PATH... [--threshold T]
    forkful proxy-classes FILE.json
    forkful mouth CLOUD --guess X Y Z YAW --viewpoint X Y Z
    forkful ablation [--food rice|nuts|both] [--bites 20] [--trials 3] [--json] [--plot OUT]
    forkful skill list|show|create|teach|promote|rollback|transfer|feed ...  (skill_cli.py)
    forkful plate [--slices 6] [--layouts K] [--no-rotation] [--json] ...  (plate_cli.py)
    forkful import FILE [--list] --robot R [--topic T] [--start S --end E]  (import_cli.py)
    forkful export SESSION|--skill ID --format lerobot|mcap|json|csv --out PATH  (export_cli.py)
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

import numpy as np

from forkful.robots.errors import ForkfulError
from forkful.server.export_cli import add_export_command
from forkful.server.import_cli import add_import_command
from forkful.server.plate_cli import add_plate_command
from forkful.server.skill_cli import add_skill_commands


def _psps_demo(args: argparse.Namespace) -> int:
    from forkful.server.plots import plot_rice_run
    from forkful.server.teaching.psps import PSPS
    from forkful.server.teaching.rice_world import RiceTeacher, demonstration

    if args.iterations < 1:
        raise ForkfulError(f"--iterations must be at least 1, got {args.iterations}")
    demo = demonstration()
    teacher = RiceTeacher()
    run = PSPS(demo, args.delta0)

    def ask(trajectory):  # the automatic teacher standing in for a person
        verdict = teacher.judge(trajectory)
        intervals = verdict.failure_intervals if args.failure_feedback else []
        return verdict.success, intervals, "; ".join(verdict.reasons)

    if not args.json:
        print(f"PSPS on the 2D rice-serving task: {demo.n}-point demonstration, "
              f"δ0 = {args.delta0:g} px, {args.iterations} iterations")
        print(f"{'iter':>4}  {'δ [px]':>10}  {'result':<8} {'roughness [px²/s³]':>20} "
              f"{'distance [px]':>14}  note")

    def show(p):
        if not args.json:
            print(f"{p.n + 1:>4}  {p.delta:>10.6g}  {'success' if p.label else 'failure':<8} "
                  f"{p.cost:>20.6g} {p.distance:>14.6g}  {p.reason}")

    best = run.run(ask, args.iterations, on_iteration=show)
    plot = plot_rice_run(demo, run.proposals, best, args.plot)
    lo, hi = run.search.bounds
    best_cost = best.cost if best else run.demo_cost
    if args.json:
        print(json.dumps({
            "iterations": [{"delta": p.delta, "success": p.label, "roughness": p.cost,
                            "distance": p.distance} for p in run.proposals],
            "demo_roughness": run.demo_cost,
            "best_roughness": best_cost,
            "bounds": [lo, hi],
            "plot": str(plot),
        }))
    else:
        print(f"demonstration roughness {run.demo_cost:.6g}, best {best_cost:.6g} "
              f"({run.demo_cost / best_cost:.0f}x smoother); δ bounds [{lo:g}, "
              f"{'unknown' if hi is None else f'{hi:g}'}]")
        print(f"plot written to {plot}")
    return 0


def _settings(args: argparse.Namespace, **extra: object):
    from forkful.server.config import Settings

    given = {"data_dir": args.data_dir, "database_url": args.database_url, **extra}
    return Settings(**{k: v for k, v in given.items() if v is not None})


def _serve(args: argparse.Namespace) -> int:
    import uvicorn

    from forkful.server.app import create_app
    from forkful.server.bootstrap import bootstrap, open_database

    studio_port = None if args.viser_port == 0 else args.viser_port
    settings = _settings(args, host=args.host, port=args.port, studio_port=studio_port,
                         studio_upstream=args.studio_upstream)
    db = open_database(settings)
    _check_workers(args.workers, db.is_sqlite, studio_port, settings.studio_upstream)
    with db.exclusive():  # replicas starting together: one seeds, the others see it done
        first = bootstrap(db, settings)
        app = create_app(settings, db) if args.workers == 1 else None
    base = settings.base_url()
    print(f"Forkful {'(new store) ' if first.admin_token else ''}serving at {base}"
          + (f" ({args.workers} processes)" if args.workers > 1 else ""))
    print(f"  tablet page {base}/   API docs {base}/docs   store {db.safe_url}")
    if first.sample_session_id is not None:
        print(f"  sample teaching session {first.sample_session_id}: {base}/?session="
              f"{first.sample_session_id}")
    if first.admin_token and not first.admin_token_from_settings:
        print("  admin token (shown only this once; `forkful token create` makes more):")
        print(f"  {first.admin_token}")
    if settings.studio_upstream:  # a `forkful studio` process elsewhere, behind /studio
        print(f"  3D studio {settings.studio_url()} (relayed to {settings.studio_upstream})")
    # proxy_headers off: uvicorn would believe X-Forwarded-For from any loopback peer;
    # Forkful believes it only from settings.trusted_proxies (api/client_address.py).
    if app is None:  # N processes on one port, each its own app over the shared store
        db.dispose()
        _export(settings)
        sys.stdout.flush()
        uvicorn.run("forkful.server.app:app_from_environment", factory=True,
                    workers=args.workers, host=settings.host, port=settings.port,
                    log_level=args.log_level, proxy_headers=False)
        return 0
    studio = viser_server = None
    if studio_port and not settings.studio_upstream:
        import viser

        from forkful.web.studio.studio import Studio

        # Loopback only, whatever --host is: browsers come in through the API's /studio,
        # which checks their origin and token (forkful.server.api.routes.studio).
        viser_server = viser.ViserServer(host="127.0.0.1", port=studio_port, verbose=False)
        studio = Studio(viser_server, app.state.service, feeding=app.state.feeding,
                        drivers=app.state.drivers, skills=app.state.skills,
                        plating=app.state.plating, jobs=app.state.jobs)
        app.state.studio_gate = studio.access
        print(f"  3D studio {settings.studio_url()}")
    sys.stdout.flush()
    try:
        uvicorn.run(app, host=settings.host, port=settings.port, log_level=args.log_level,
                    proxy_headers=False)
    finally:
        if studio is not None:
            studio.close()
        if viser_server is not None:
            viser_server.stop()
    return 0


def _check_workers(workers: int, sqlite: bool, studio_port: int | None,
                   upstream: str | None) -> None:
    """``--workers N``: processes that share events, locks and jobs through PostgreSQL."""
    if not 1 <= workers <= 64:
        raise ForkfulError(f"--workers must be 1 to 64, got {workers}")
    if workers == 1:
        return
    if sqlite:
        raise ForkfulError("--workers > 1 needs a PostgreSQL store (--database-url "
                           "postgresql://...): the processes share events, session order "
                           "and jobs through it; with SQLite one process does everything")
    if studio_port and not upstream:
        raise ForkfulError("with --workers > 1 the studio runs as its own process: start "
                           "`forkful studio` and pass --studio-upstream ws://HOST:PORT, or "
                           "--viser-port 0 for none")


def _export(settings) -> None:
    """Hand ``settings`` to the server processes uvicorn starts, as FORKFUL_* variables."""
    import os

    for name, value in settings.model_dump(exclude_defaults=True).items():
        if value is not None:
            os.environ[f"FORKFUL_{name.upper()}"] = (
                json.dumps(value) if isinstance(value, list) else str(value))
    os.environ["FORKFUL_SEED"] = "false"  # seeded once, above


def _worker(args: argparse.Namespace) -> int:
    from pathlib import Path

    from forkful.server.jobs.worker import run_worker

    return run_worker(_settings(args), Path(args.heartbeat_file) if args.heartbeat_file else None)


def _studio(args: argparse.Namespace) -> int:
    from forkful.web.studio.studio_process import run_studio

    return run_studio(_settings(args), args.viser_host, args.viser_port)


def _token_create(args: argparse.Namespace) -> int:
    from forkful.server.auth import create_token, parse_duration
    from forkful.server.bootstrap import open_database

    settings = _settings(args)
    expires = None if args.expires in (None, "never") else parse_duration(args.expires)
    db = open_database(settings)
    token, row = create_token(db, args.role, args.session, expires, note=args.note)
    scope = f"session {row.session_id}" if row.session_id is not None else "all sessions"
    until = row.expires_at.isoformat(timespec="seconds") if row.expires_at else "never"
    print(f"{row.role} token for {scope}, expires {until}")
    print(token)
    return 0


def _tool_path(args: argparse.Namespace):
    """The pickup to transfer: a file (poses, or joints of --source-robot), or a sample."""
    from forkful.server.teaching.pose_trajectory import PoseTrajectory
    from forkful.server.teaching.synthetic import fork_pickup
    from forkful.server.teaching.trajectory_io import load_trajectory

    if not args.trajectory:
        return fork_pickup()
    if args.source_robot:
        from forkful.robots.models.registry import load_robot

        joints = load_trajectory(args.trajectory, robot=args.source_robot)
        robot = load_robot(args.source_robot)
        return PoseTrajectory.from_matrices(joints.times, [robot.fk(q) for q in joints.positions],
                                            frame=robot.tool_frame, robot=args.source_robot,
                                            name=joints.name)
    poses = load_trajectory(args.trajectory, kind="pose", arm=args.arm)
    if not isinstance(poses, PoseTrajectory):
        raise ForkfulError(f"{args.trajectory} holds joints; say which robot recorded it with "
                           "--source-robot")
    return poses


def _transfer_config(args: argparse.Namespace):
    from forkful.server.teaching.retarget import TransferConfig

    if args.rotations < 1:
        raise ForkfulError(f"--rotations must be at least 1, got {args.rotations}")
    return TransferConfig(rotations=args.rotations, duration_scale=args.slowdown)


def _workspace(args: argparse.Namespace) -> int:
    from forkful.server.teaching.retarget import Transfer
    from forkful.server.teaching.workspace import compute_maps, plot_maps, reachable_extent

    extent = args.extent
    if extent is None:  # the thesis's 1.6 m for the UR5, else the arm's reachable square
        extent = 1.6 if args.robot == "ur5" else reachable_extent(Transfer(args.robot))
    if not 0 < args.resolution <= extent:
        raise ForkfulError(f"--resolution must be in (0, {extent}] m")
    poses = _tool_path(args)
    maps = compute_maps(args.robot, poses, extent=extent, resolution=args.resolution,
                        config=_transfer_config(args), workers=args.workers,
                        progress=not args.quiet)
    stats = maps.stats()
    if args.plot:
        plot_maps(maps, args.plot, title=f"{args.robot}: {poses.name or 'pickup'}")
        stats["plot"] = str(args.plot)
    if args.json:
        print(json.dumps(stats))
        return 0
    w, r = stats["without_rotation"], stats["with_rotation"]
    print(f"{args.robot}, {maps.xs.size} x {maps.ys.size} cells of {args.resolution:g} m, "
          f"{args.rotations} rotations, {stats['seconds']:.1f} s")
    print(f"{'':18} {'feasible m²':>12} {'mean cost rad':>14}")
    for label, row in (("as recorded", w), ("with rotation", r)):
        cost = float("nan") if row["mean_cost"] is None else row["mean_cost"]
        print(f"{label:18} {row['feasible_area_m2']:>12.3f} {cost:>14.3f}")
    print(f"rotation rescues {stats['rescued_fraction']:.0%} of the unreachable cells and saves "
          f"{stats['mean_saving'] or 0:.3f} rad where both work; symmetry CV "
          f"{r['symmetry_cv']:.3f}")
    if args.plot:
        print(f"plot written to {args.plot}")
    return 0


def _transfer(args: argparse.Namespace) -> int:
    from forkful.server.teaching.retarget import Transfer
    from forkful.server.teaching.trajectory_io import save_trajectory

    transfer = Transfer(args.robot, _transfer_config(args))
    if args.as_recorded:
        result = transfer.identity(_tool_path(args))
        food = result.food.tolist()
    else:
        food = list(args.food)
        result = transfer.transfer(_tool_path(args), food, rotate=not args.no_rotation)
    summary = result.summary()
    if result.trajectory is not None and args.out:
        save_trajectory(result.trajectory, args.out)
        summary["out"] = str(args.out)
    if args.json:
        print(json.dumps(summary))
    else:
        if result.best is None:
            print(f"no feasible replay at {food}: " + ", ".join(
                f"{n} {reason}" for reason, n in summary["reasons"].items()))
        else:
            print(f"replay at {food}: rotation {np.degrees(result.best.angle):.1f} deg, "
                  f"joint path {result.best.cost:.3f} rad ({result.best.detail or 'feasible'})")
            if args.out:
                print(f"joint trajectory written to {args.out}")
    return 0 if result.best is not None else 1


def _detect(args: argparse.Namespace) -> int:
    import cv2

    from forkful.server.perception.segmentation import (
        ColorSegmenter,
        largest_per_class,
        overlay,
        polygon_mask,
        read_image,
    )

    samples: dict[str, list] = {}
    for item in args.sample or []:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise ForkfulError(f"--sample takes CLASS=PATH, got {item!r}")
        samples.setdefault(name, []).append(read_image(path))
    if not args.background:
        raise ForkfulError("give at least one --background PATH sample of the table")
    segmenter = ColorSegmenter(samples, [read_image(p) for p in args.background],
                               kernel=args.kernel, min_area=args.min_area)
    image = read_image(args.image)
    roi = None
    if args.roi:
        try:
            corners = [tuple(float(v) for v in c.split(",")) for c in args.roi.split(";")]
            assert all(len(c) == 2 for c in corners)
        except (ValueError, AssertionError):
            raise ForkfulError(f"--roi takes x,y;x,y;... pixel corners, got {args.roi!r}") from None
        roi = polygon_mask(image.shape[:2], np.array(corners))
    found = segmenter.instances(image, roi)
    targets = largest_per_class(found)
    if args.overlay:
        cv2.imwrite(str(args.overlay), overlay(image, segmenter, found, roi))
    if args.json:
        print(json.dumps({"image": str(args.image), "size": [image.shape[1], image.shape[0]],
                          "instances": [i.to_dict() for i in found],
                          "targets": {k: v.to_dict() for k, v in targets.items()},
                          "overlay": str(args.overlay) if args.overlay else None}))
        return 0
    print(f"{args.image}: {len(found)} instance(s)")
    for inst in found:
        star = "*" if targets[inst.label] is inst else " "
        print(f" {star} {inst.label:<12} centre ({inst.center[0]:.1f}, {inst.center[1]:.1f}) px"
              f"  area {inst.area} px  box {inst.box}")
    if args.overlay:
        print(f"overlay written to {args.overlay}")
    return 0


def _spoon(args: argparse.Namespace) -> int:
    from forkful.server.perception.segmentation import read_image
    from forkful.server.perception.spoon_check import calibrate, food_score

    calibration = calibrate([read_image(p) for p in args.empty])
    rows = []
    for path in args.images:
        score = food_score(calibration, read_image(path))
        enough = None if args.threshold is None else score >= args.threshold
        rows.append({"image": path, "score": score, "enough": enough})
    if args.json:
        print(json.dumps({"spoon_pixels": calibration.area, "images": rows}))
        return 0
    print(f"spoon mask: {calibration.area} px")
    for r in rows:
        verdict = "" if r["enough"] is None else ("  enough" if r["enough"] else "  not enough")
        print(f"{r['image']}: food score {r['score']:.3f}{verdict}")
    return 0


def _proxy(args: argparse.Namespace) -> int:
    from pathlib import Path

    from forkful.server.perception.proxy_classes import ProxyClassLearner

    try:
        spec = json.loads(Path(args.file).read_text())
        names = list(spec["class_names"])
        objects = {k: np.asarray(v, dtype=float) for k, v in spec["objects"].items()}
    except (OSError, KeyError, TypeError, ValueError) as exc:
        raise ForkfulError(f"{args.file}: needs JSON with class_names and objects "
                           f"({type(exc).__name__}: {exc})") from None
    learner = ProxyClassLearner(names)
    signatures = learner.fit(objects)
    found = [learner.identify(np.asarray(d, dtype=float)) for d in spec.get("detections", [])]
    if args.json:
        print(json.dumps({"signatures": {k: {"classes": list(s.classes), "margin": s.margin,
                                             "threshold": s.threshold, "rival": s.rival}
                                         for k, s in signatures.items()},
                          "unresolved": learner.unresolved,
                          "identified": [{"object": f.object, "margin": f.margin}
                                         for f in found]}))
        return 0
    for name, sig in signatures.items():
        print(f"{name:<14} looks like {' + '.join(sig.classes):<24} margin {sig.margin:.3f} "
              f"(closest: {sig.rival})")
    for message in learner.unresolved.values():
        print(f"cannot separate: {message}")
    for k, f in enumerate(found):
        print(f"detection {k}: {f.object or 'unknown'} (margin {f.margin:.3f})")
    return 0 if not learner.unresolved else 1


def _mouth(args: argparse.Namespace) -> int:
    from scipy.spatial.transform import Rotation

    from forkful.server.perception.registration import locate, make_head_model

    try:
        cloud = (np.load(args.cloud) if str(args.cloud).endswith(".npy")
                 else np.loadtxt(args.cloud, ndmin=2))
    except (OSError, ValueError) as exc:
        raise ForkfulError(f"cannot read point cloud {args.cloud}: {exc}") from None
    x, y, z, yaw = args.guess
    guess = np.eye(4)
    guess[:3, :3] = Rotation.from_euler("z", yaw).as_matrix()
    guess[:3, 3] = [x, y, z]
    model = make_head_model()
    result = locate(model, np.asarray(cloud, dtype=float)[:, :3], guess,
                    np.asarray(args.viewpoint, dtype=float))
    if args.json:
        print(json.dumps({"mouth": result.mouth.tolist(),
                          "T_world_head": result.T_world_head.tolist(), "rmse": result.rmse,
                          "fitness": result.fitness}))
    else:
        m = result.mouth
        print(f"mouth at ({m[0]:.4f}, {m[1]:.4f}, {m[2]:.4f}) m; fit {result.rmse * 1000:.1f} mm "
              f"RMS over {result.fitness:.0%} of the cloud")
    return 0


def _ablation(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from forkful.server.feeding.ablation import (
        CONDITIONS,
        AblationConfig,
        plot,
        public,
        run_ablation,
    )

    foods = ["rice", "nuts"] if args.food == "both" else [args.food]
    if args.bites < 2 or args.trials < 1:
        raise ForkfulError("--bites must be >= 2 (a t-test needs pairs) and --trials >= 1")
    config = AblationConfig(bites=args.bites, trials=args.trials, seed=args.seed)
    bar = tqdm(total=len(foods) * len(CONDITIONS) * args.trials, desc="ablation",
               unit="trial", file=sys.stderr, leave=False, disable=args.quiet)
    results = run_ablation(foods, config, progress=lambda _what: bar.update())
    bar.close()
    if args.plot:
        plot(results, args.plot)
    figures = public(results)
    if args.json:
        print(json.dumps(figures, indent=2))
        return 0
    print(f"food-acquisition ablation: {args.bites} bites x {args.trials} trials per "
          f"condition (32 cm a scoop, 49 cm each way to the mouth)")
    print(f"{'food':<6} {'condition':<17} {'g/bite':>7} {'g/m':>6} {'scoops/bite':>12}")
    for food_name, r in figures.items():
        for condition in CONDITIONS:
            c = r[condition]
            print(f"{food_name:<6} {condition:<17} {c['grams_per_bite']:>7.2f} "
                  f"{c['grams_per_meter']:>6.2f} {c['scoops_per_bite']:>12.2f}")
        print(f"{food_name:<6} paired t-test, feedback vs none (random): p = "
              f"{r['p_feedback']:.2g}; random / fixed location, g/m: "
              f"{r['randomization_gain']:.2f}x")
    if args.plot:
        print(f"plot: {args.plot}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--data-dir", default=None,
                        help="where the SQLite store lives (default ./forkful-data)")
    common.add_argument("--database-url", default=None,
                        help="SQLAlchemy URL, e.g. postgresql://user@host/db (default SQLite)")
    parser = argparse.ArgumentParser(
        prog="forkful",
        description="Forkful: teach feeding robots by demonstration and improve them (PSPS).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    serve = sub.add_parser("serve", parents=[common],
                           help="run the teaching server (REST API + tablet page)")
    serve.add_argument("--host", default=None, help="address to listen on (127.0.0.1)")
    serve.add_argument("--port", type=int, default=None, help="port (8000)")
    serve.add_argument("--viser-port", type=int, default=8080,
                       help="loopback port of the 3D studio's viser server (8080; 0 turns the "
                            "studio off); browsers open it at /studio/ on the API's port")
    serve.add_argument("--studio-upstream", default=None, metavar="WS_URL",
                       help="relay /studio/ to a `forkful studio` process at this address "
                            "(e.g. ws://studio:8080) instead of running the studio here")
    serve.add_argument("--workers", type=int, default=1,
                       help="server processes on the one port (1; more need PostgreSQL "
                            "and the studio as its own process)")
    serve.add_argument("--log-level", default="info",
                       choices=["critical", "error", "warning", "info", "debug"])
    serve.set_defaults(func=_serve)
    worker = sub.add_parser("worker", parents=[common],
                            help="run safety checks and jobs from the PostgreSQL queue "
                                 "(beside `forkful serve` replicas)")
    worker.add_argument("--heartbeat-file", default=None, metavar="PATH",
                        help="a file touched every 30 s while the worker runs (for a "
                             "container health check)")
    worker.set_defaults(func=_worker)
    studio = sub.add_parser("studio", parents=[common],
                            help="run the 3D studio as its own process on the PostgreSQL "
                                 "store (the API replicas relay /studio/ to it)")
    studio.add_argument("--viser-host", default="127.0.0.1",
                        help="address its viser server listens on (127.0.0.1; the API "
                             "replicas must reach it, browsers never do)")
    studio.add_argument("--viser-port", type=int, default=8080, help="its port (8080)")
    studio.set_defaults(func=_studio)
    token = sub.add_parser("token", help="manage API tokens")
    token_sub = token.add_subparsers(dest="token_command", metavar="ACTION", required=True)
    create = token_sub.add_parser("create", parents=[common],
                                  help="make a token; prints it alone on the last line")
    create.add_argument("--role", default="admin", choices=["admin", "labeler"])
    create.add_argument("--session", type=int, default=None,
                        help="the session a labeler token may label")
    create.add_argument("--expires", default=None, help="lifetime, e.g. 8h, 30m, 2d (never)")
    create.add_argument("--note", default="", help="what the token is for")
    create.set_defaults(func=_token_create)
    demo = sub.add_parser("psps-demo", parents=[common],
                          help="run PSPS on the 2D rice-serving world (Fig. 4.3)")
    demo.add_argument("--iterations", type=int, default=6, help="teacher questions (default 6)")
    demo.add_argument("--delta0", type=float, default=5.0, help="first δ in px (default 5)")
    demo.add_argument("--json", action="store_true", help="print JSON instead of a table")
    demo.add_argument("--plot", default="psps-demo.png", help="PNG to write (psps-demo.png)")
    demo.add_argument("--failure-feedback", action="store_true",
                      help="let the teacher mark when a proposal failed (Algorithm 1, l. 22-23)")
    demo.set_defaults(func=_psps_demo)

    pickup = argparse.ArgumentParser(add_help=False)
    pickup.add_argument("--robot", default="ur5",
                        help="target robot: ur5 (default), kinova_mico, niryo_one, "
                             "niryo_one_v2, pepper_left_arm")
    pickup.add_argument("--trajectory", default=None,
                        help="pickup file: tool poses (t,x,y,z,qx,qy,qz,qw) or, with "
                             "--source-robot, joints; default a generated fork pickup")
    pickup.add_argument("--source-robot", default=None, help="robot that recorded joint files")
    pickup.add_argument("--arm", type=int, default=None, help="arm of a two-arm pose file")
    pickup.add_argument("--rotations", type=int, default=16, help="angles in [0, 2pi) (16)")
    pickup.add_argument("--slowdown", type=float, default=1.0,
                        help="replay duration / recorded duration, for the speed check (1)")
    pickup.add_argument("--json", action="store_true", help="print JSON")
    ws = sub.add_parser("workspace", parents=[common, pickup],
                        help="map where on the table a pickup can be replayed (Figs. 5.5-5.6)")
    ws.add_argument("--resolution", type=float, default=0.02, help="cell size in m (0.02)")
    ws.add_argument("--extent", type=float, default=None,
                    help="side of the square in m (1.6 for the UR5, else the arm's reach)")
    ws.add_argument("--workers", type=int, default=2, help="processes (2)")
    ws.add_argument("--plot", default=None, help="write the side-by-side heatmap PNG here")
    ws.add_argument("--quiet", action="store_true", help="no progress bar")
    ws.set_defaults(func=_workspace)
    tr = sub.add_parser("transfer", parents=[common, pickup],
                        help="replay a pickup on another robot at one food location")
    where = tr.add_mutually_exclusive_group(required=True)
    where.add_argument("--food", nargs=2, type=float, metavar=("X", "Y"),
                       help="where the food is on the table [m], e.g. --food -0.35 0")
    where.add_argument("--as-recorded", action="store_true",
                       help="replay it where and as it was recorded (identity transfer: a "
                            "recording of this robot must be feasible)")
    tr.add_argument("--no-rotation", action="store_true", help="only the recorded heading")
    tr.add_argument("--out", default=None, help="write the joint trajectory (.json/.csv/.txt)")
    tr.set_defaults(func=_transfer)

    det = sub.add_parser("detect", parents=[common],
                         help="find food in an image by colour, from taught sample images")
    det.add_argument("image", help="the camera image")
    det.add_argument("--sample", action="append", metavar="CLASS=PATH",
                     help="a tiny image of one food class (repeat for more classes/images)")
    det.add_argument("--background", action="append", metavar="PATH",
                     help="a tiny image of the table or board (repeatable)")
    det.add_argument("--roi", default=None, help="region of interest: x,y;x,y;... [px]")
    det.add_argument("--kernel", type=int, default=3, help="erode/dilate kernel size (3)")
    det.add_argument("--min-area", type=int, default=20, help="smallest instance [px] (20)")
    det.add_argument("--json", action="store_true", help="print JSON")
    det.add_argument("--overlay", default=None, help="write a PNG showing what was found")
    det.set_defaults(func=_detect)

    sp = sub.add_parser("spoon", parents=[common],
                        help="food score of spoon-camera images against the empty spoon")
    sp.add_argument("images", nargs="+", help="spoon-camera images to check")
    sp.add_argument("--empty", nargs="+", required=True,
                    help="images of the empty spoon before a light background")
    sp.add_argument("--threshold", type=float, default=None, help="'enough food' score")
    sp.add_argument("--json", action="store_true", help="print JSON")
    sp.set_defaults(func=_spoon)
    px = sub.add_parser("proxy-classes", parents=[common],
                        help="learn which detector classes stand for novel objects")
    px.add_argument("file", help="JSON: class_names, objects {name: [scores...]}, detections")
    px.add_argument("--json", action="store_true", help="print JSON")
    px.set_defaults(func=_proxy)
    mo = sub.add_parser("mouth", parents=[common],
                        help="the mouth point from a depth point cloud (ICP to the head model)")
    mo.add_argument("cloud", help="points x y z [m] in the robot frame: .npy or text")
    mo.add_argument("--guess", nargs=4, type=float, required=True, metavar=("X", "Y", "Z", "YAW"),
                    help="rough head position [m] and heading [rad] (head +x = face)")
    mo.add_argument("--viewpoint", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"),
                    help="where the depth camera is [m]")
    mo.add_argument("--json", action="store_true", help="print JSON")
    mo.set_defaults(func=_mouth)
    ab = sub.add_parser("ablation", parents=[common],
                        help="the re-scoop feedback x scoop location study, simulated (Fig. 3.4)")
    ab.add_argument("--food", default="both", choices=["rice", "nuts", "both"])
    ab.add_argument("--bites", type=int, default=20, help="bites per trial (20)")
    ab.add_argument("--trials", type=int, default=3, help="trials per condition (3)")
    ab.add_argument("--seed", type=int, default=0, help="random seed (0)")
    ab.add_argument("--json", action="store_true", help="print JSON")
    ab.add_argument("--plot", default=None, help="write the grams-against-distance PNG here")
    ab.add_argument("--quiet", action="store_true", help="no progress bar")
    ab.set_defaults(func=_ablation)
    add_skill_commands(sub, common)
    add_plate_command(sub, common)
    add_import_command(sub, common)
    add_export_command(sub, common)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except ForkfulError as exc:
        print(f"forkful: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
