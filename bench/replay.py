"""Benchmark: replaying a 2000-sample trajectory in PyBullet, streaming it to viser, and
checking it for safety.

    python bench/replay.py [--json] [--robot pepper_left_arm]

- Physics: steps/s of the 240 Hz position-controlled replay, run as fast as possible
  (real time needs 240).
- Streaming: the studio's update rate while it replays: frames pushed to viser per
  second of wall time, paced as the studio paces them, on a live viser server (goal
  >= 30); and how many the loop could push unpaced.
- Safety: the time to check the trajectory (joint, velocity and acceleration limits,
  self and scene collisions at every sample) against the trajectory's own duration
  (goal <= 10%).
"""

from __future__ import annotations

import argparse
import json
import socket
import sys
import time
import warnings
from pathlib import Path

import viser

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from forkful.robots.robot import make_robot
from forkful.robots.simulation.replay import Replay
from forkful.robots.simulation.safety import SafetyChecker
from forkful.robots.simulation.sim_robot import SimRobotConfig
from forkful.teaching.psps import PSPS
from forkful.teaching.worlds.synthetic import kinesthetic_demo
from forkful.web.studio.scene import RobotView
from forkful.web.studio.studio_view import FRAME_RATE

GOAL_UPDATES = 30.0
GOAL_CHECK_SHARE = 0.10


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def run(robot: str, seconds: float) -> dict:
    demo = kinesthetic_demo(n=2000, robot=robot, rate_hz=100.0, seed=1, tremor=0.0005)
    proposal = PSPS(demo, 0.02).current().trajectory  # what the studio would replay
    with make_robot(SimRobotConfig(model=robot)) as sim:
        replay = Replay(sim, proposal.times, proposal.positions, speed=1.0)
        t0 = time.perf_counter()
        replay.run()
        physics = proposal.duration * 240 / (time.perf_counter() - t0)
    server = viser.ViserServer(host="127.0.0.1", port=_port(), verbose=False)
    try:
        with make_robot(SimRobotConfig(model=robot)) as sim:
            view = RobotView(server, sim.model)
            replay = Replay(sim, proposal.times, proposal.positions, speed=0.2)
            t0 = time.perf_counter()  # capacity: as many frames as the loop can push
            for _ in range(100):
                replay.advance(1 / FRAME_RATE)
                view.update_joints(sim.read_state().q)
            capacity = 100 / (time.perf_counter() - t0)
            frames = 0
            period = 1 / FRAME_RATE
            t0 = time.perf_counter()
            next_frame = t0
            while time.perf_counter() - t0 < seconds:  # the studio's replay loop
                replay.advance(period)
                view.update_joints(sim.read_state().q)
                frames += 1
                next_frame += period
                time.sleep(max(0.0, next_frame - time.perf_counter()))
            updates = frames / (time.perf_counter() - t0)
    finally:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            server.stop()
    checker = SafetyChecker(robot)
    report = checker.check(proposal.times, proposal.positions)
    share = report.seconds / proposal.duration
    return {"benchmark": "replay", "robot": robot, "samples": proposal.n,
            "duration_s": proposal.duration, "physics_steps_per_s": physics,
            "realtime_factor": physics / 240, "viser_updates_per_s": updates,
            "viser_update_capacity_per_s": capacity, "studio_frame_rate": FRAME_RATE,
            "safety_check_s": report.seconds, "safety_check_share": share,
            "safety_ok": report.ok, "goal_updates_per_s": GOAL_UPDATES,
            "goal_check_share": GOAL_CHECK_SHARE,
            "met": updates >= GOAL_UPDATES and share <= GOAL_CHECK_SHARE}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print machine-readable figures")
    parser.add_argument("--robot", default="pepper_left_arm")
    parser.add_argument("--seconds", type=float, default=3.0, help="streaming run [s]")
    args = parser.parse_args(argv)
    r = run(args.robot, args.seconds)
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    print(f"{r['robot']}: {r['samples']} samples, {r['duration_s']:.1f} s trajectory")
    print(f"{'measure':<42} {'result':>12} {'goal':>10}")
    print(f"{'physics steps/s (240 Hz position control)':<42} {r['physics_steps_per_s']:>12.0f} "
          f"{'>= 240':>10}")
    print(f"{'viser updates/s while replaying (paced)':<42} {r['viser_updates_per_s']:>12.1f} "
          f"{'>= 30':>10}")
    print(f"{'viser updates/s the loop can push':<42} {r['viser_update_capacity_per_s']:>12.0f}")
    print(f"{'safety check / trajectory duration':<42} {r['safety_check_share']:>11.1%} "
          f"{'<= 10%':>10}   ({r['safety_check_s'] * 1000:.0f} ms, "
          f"{'safe' if r['safety_ok'] else 'unsafe'})")
    print(f"goals: {'met' if r['met'] else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
