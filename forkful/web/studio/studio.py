"""The 3D teaching studio: the robot, the scene, every proposal, and Success / Failure.

It runs in the ``forkful serve`` process on the same :class:`TeachingService` as the
REST API, or as its own process on the same store (``forkful studio``,
:mod:`forkful.web.studio.studio_process`); either way a label given in the studio or
the API shows in both (each view polls the store twice a second).

Every browser gets a :class:`~forkful.web.studio.studio_view.StudioView` of its own (its
pickers, replay, marks and scene), made when viser hands over its client and ended when it
leaves. What the views share lives here: the services, the tokens and roles
(:class:`~forkful.web.studio.access.StudioAccess`), STOP, and three background loops (the
store poll, the replay at 40 frames per second, the recording's samples), which sleep
while nobody watches. At most :data:`MAX_VIEWS` browsers have a view at once: each holds a
PyBullet simulation. The viser server is passed in explicitly.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

import numpy as np
import viser

from forkful.server.auth.studio_tickets import Tickets
from forkful.server.jobs.job_queue import InProcessQueue, JobQueue
from forkful.server.jobs.job_store import JobStore
from forkful.server.services.driver_service import DriverService
from forkful.server.services.feeding_service import FeedingService
from forkful.server.services.plating_service import PlatingService
from forkful.server.services.skill_service import SkillService
from forkful.server.services.stop_everywhere import announce, stop_here
from forkful.server.services.teaching_service import TeachingService
from forkful.web.studio.access import StudioAccess
from forkful.web.studio.recording_panel import RECORD_RATE_HZ
from forkful.web.studio.studio_view import FRAME_RATE, StudioView, Target

log = logging.getLogger(__name__)

IDLE_WAIT_S = 1.0  # [s] a loop with nobody watching sleeps this long, or until a browser comes
MAX_VIEWS = 8  # browsers with a studio view at once (each holds a PyBullet simulation)


class Studio:
    """The studio over a viser server: a view per browser, and what the views share."""

    def __init__(self, server: viser.ViserServer, service: TeachingService,
                 poll_s: float = 0.5, feeding: FeedingService | None = None,
                 drivers: DriverService | None = None,
                 skills: SkillService | None = None,
                 plating: PlatingService | None = None, jobs: JobQueue | None = None,
                 tickets: Tickets | None = None) -> None:
        self.server, self.service, self.poll_s = server, service, poll_s
        # Long work (the workspace map) goes out as jobs: the server's queue, or one of
        # the studio's own in this process.
        self._own_jobs = jobs is None
        self.jobs = jobs or InProcessQueue(JobStore(service.db, service.broker, "in-process"),
                                           None, lambda: skills)  # type: ignore[arg-type,return-value]
        self.lock = threading.RLock()
        self._stop = threading.Event()
        self._woken = threading.Condition()  # idle loops wait on it: see wake()
        self._stops, self._stopped = 0, ""  # STOPs so far, and what the last one said
        self.drivers, self.feeding_service = drivers, feeding
        self.plating_service, self.skills_service = plating, skills
        self.tool_paths: dict[tuple, np.ndarray] = {}  # of immutable proposals, every view's
        self.views: dict[int, StudioView] = {}  # by viser client id (-1: the server's own)
        # A narrow, collapsible panel: on an 820 px tablet the scene stays in view.
        server.gui.configure_theme(control_layout="collapsible", control_width="small",
                                   show_share_button=False)
        server.scene.set_up_direction("+z")
        self.access = StudioAccess(server, tickets, db=service.db)
        server.on_client_connect(self._connected)
        server.on_client_disconnect(self._disconnected)
        self._threads = [threading.Thread(target=self._poll_loop, daemon=True),
                         threading.Thread(target=self._replay_loop, daemon=True),
                         threading.Thread(target=self._record_loop, daemon=True)]
        for t in self._threads:
            t.start()

    # -- views ------------------------------------------------------------------------
    def open_view(self, target: Target, session_id: int | None = None) -> StudioView:
        """A view drawn on ``target``: one client, or the server (scripts and tests),
        showing ``session_id`` first (else the newest session)."""
        key = -1 if isinstance(target, viser.ViserServer) else target.client_id
        stops = self._stops
        with self.lock:
            view = StudioView(target, self, session_id)
            old, self.views[key] = self.views.get(key), view
        if old is not None:
            old.close()
        if self._stops != stops:  # STOP pressed (its button shows first) while it was made
            view.show_stopped(self._stopped)
        return view

    def _connected(self, client: viser.ClientHandle) -> None:
        """A browser whose ticket the access check redeemed gets its own view."""
        if not self.access.admitted(client):
            return
        with self.lock:
            full = len([k for k in self.views if k >= 0]) >= MAX_VIEWS
        if full:
            client.gui.add_markdown(f"**The studio is open in {MAX_VIEWS} browsers, its "
                                    "most.** Close one of them, or label on the tablet page.")
            self.add_stop_button(client.gui)  # a browser without a view still stops
        else:  # a labeler's view opens on its own session
            token = self.access.token(client)
            self.open_view(client, token.session_id if token is not None else None)
        self.access.greet(client)
        if not self.access.admitted(client):  # it left while its view was being made
            self._disconnected(client)
        self.wake()

    def wake(self) -> None:
        """Wake the loops now (a browser came, a recording started), not within a second."""
        with self._woken:
            self._woken.notify_all()

    def _disconnected(self, client: Any) -> None:
        with self.lock:
            view = self.views.pop(client.client_id, None)
        if view is not None:
            view.close()

    # -- STOP ---------------------------------------------------------------------------
    def add_stop_button(self, gui: Any) -> viser.GuiButtonHandle:
        """A browser's STOP button, in ``gui`` (a client's or the server's). Anyone in the
        studio may press it, view-only viewers too: stopping is always safe."""
        button = gui.add_button("STOP", color="red", icon=viser.Icon.HAND_STOP,
                                hint="stop every robot, feeding and plating now")
        button.on_click(self.stop_pressed)
        return button

    def stop_pressed(self, event: Any) -> None:
        """STOP from a browser: logged with who pressed it, then :meth:`stop_everything`."""
        client = getattr(event, "client", None)
        token = self.access.token(client)
        log.warning("studio STOP from client %s (%s)",
                    getattr(client, "client_id", "?"),
                    "view only" if token is None else f"{token.role} token {token.id}")
        self.stop_everything()

    def stop_everything(self) -> str:
        """The STOP button: feeding, plating, every connected driver, every replay."""
        tasks = [self.feeding_service, self.plating_service]
        stopped = stop_here(self.drivers, tasks, emergency=False)
        announce(self.service.broker, emergency=False)  # and every other process
        for task in tasks:
            if task is not None:
                task.wait_stopped()
        text = f"**STOPPED** {', '.join(stopped) or 'the replay'}."
        self._stopped, self._stops = text, self._stops + 1  # before the views are read
        for view in tuple(self.views.values()):  # no lock: STOP never waits for a redraw
            view.show_stopped(text)
        return text

    # -- background loops -----------------------------------------------------------------
    def _idle(self) -> bool:
        """Nobody watches and nothing runs: the loops wait for a browser instead of polling."""
        if self.access.watched.is_set():
            return False
        if any(v.recording.active for v in tuple(self.views.values())):
            return False
        if any(t is not None and t.running for t in (self.feeding_service,
                                                     self.plating_service)):
            return False
        with self._woken:
            self._woken.wait(IDLE_WAIT_S)
        return True

    def _poll_loop(self) -> None:
        while not self._stop.wait(self.poll_s):
            if self._idle():
                continue
            try:
                sessions = self.service.list_sessions()  # once for every view
                for view in tuple(self.views.values()):
                    view._sync_options(sessions)
                    view.refresh()
            except Exception:
                log.exception("the studio's poll failed; trying again")
                time.sleep(self.poll_s)

    def _replay_loop(self) -> None:
        period = 1.0 / FRAME_RATE
        while not self._stop.wait(period):
            if self._idle():
                continue
            with self.lock:
                for view in tuple(self.views.values()):
                    view.step(period)

    def _record_loop(self) -> None:
        while not self._stop.wait(1.0 / RECORD_RATE_HZ):
            if self._idle():
                continue
            with self.lock:
                for view in tuple(self.views.values()):
                    view.recording.sample()

    def close(self) -> None:
        self._stop.set()
        self.wake()
        for t in self._threads:
            t.join(timeout=2)
        with self.lock:
            views, self.views = list(self.views.values()), {}
        for view in views:
            view.close()
        if self._own_jobs:
            self.jobs.close()
