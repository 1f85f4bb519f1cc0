"""The studio's robot picker, timeline marking and safety display, through its callbacks."""

from __future__ import annotations

import time
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
import viser
from server_process import free_port

from forkful.server.bootstrap import bootstrap, open_database
from forkful.server.config import Settings
from forkful.server.schemas.core import SessionCreate
from forkful.server.services.safety_service import SafetyService
from forkful.server.services.teaching_service import TeachingService
from forkful.teaching.trajectory import Source, Trajectory
from forkful.web.studio.studio import Studio
from forkful.web.studio.studio_view import StudioView


@pytest.fixture
def studio(tmp_path: Path) -> Iterator[tuple[StudioView, SafetyService]]:
    settings = Settings(data_dir=tmp_path)
    db = open_database(settings)
    bootstrap(db, settings)
    service = TeachingService(db)
    safety = SafetyService(service)
    safety.resume()  # the seeded session's first proposal
    assert safety.wait_idle(120)
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    st = Studio(server, service).open_view(server)  # every browser sees this view
    st.playing.value = False
    yield st, safety
    st.studio.close()
    safety.close()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        server.stop()


def test_the_robot_picker_records_on_another_robot(studio) -> None:
    st, _ = studio
    assert st.robot_picker.value == "pepper_left_arm"
    st.robot_picker.value = "ur5"
    assert st.robot_view is not None and st.robot_view.model.name == "ur5"
    assert st.sim is not None and st.sim.config.model == "ur5"
    assert st.picker.value == "(no sessions for ur5 yet)" and st.session is None
    assert st.paths == {} and st.labels.success.disabled
    st.recording.start()
    assert len(st.recording.sliders) == 6
    for k in range(1, 8):
        st.recording.on_sliders([0.05 * k, -1.2, 1.0, -1.4, -1.57, 0.0])
        st.recording.recorder.sample()
    demo_id = st.recording.save()
    assert demo_id is not None
    assert st.service.get_demonstration(demo_id).robot == "ur5"
    assert st.session is not None and st.session.robot == "ur5"
    assert st.picker.value == f"{st.session.id}: {st.session.name}"
    st.robot_picker.value = "pepper_left_arm"  # back: the seeded session again
    assert st.session is not None and st.session.robot == "pepper_left_arm"
    assert st.robot_view.model.name == "pepper_left_arm"


def test_the_joint_plot_names_its_lines_and_has_room_for_ticks(studio) -> None:
    """Issue 32, point 7: a single "0" tick and no legend. A fixed height with ticks at
    least 18 px apart, both axes labelled, and a legend naming each joint's two lines."""
    st, _ = studio
    assert st.plot is not None and st.robot_view is not None
    legend, axes = st.plot.legend, st.plot.axes
    assert legend is not None and legend["show"] is True
    assert axes is not None and [a["label"] for a in axes] == ["t [s]", "rad"]
    assert axes[1]["space"] <= 20
    assert st.plot.height is not None and st.plot.height >= 200  # ~7 ticks over ±1.5 rad
    labels = [series["label"] for series in st.plot.series]
    for name in st.robot_view.model.joint_names:
        assert name in labels and f"{name} (demo)" in labels


def test_marking_the_failure_interval_on_the_timeline(studio) -> None:
    st, _ = studio
    assert st.session is not None and not st.labels.success.disabled  # checked, safe
    # Empty until marked (issue 32, point 7: they started at 0, which read as a mark).
    assert (st.labels.fail_from.value, st.labels.fail_to.value) == ("", "")
    assert st.labels.interval() is None
    st.timeline.value = 2.0
    st.labels.mark("from")
    st.timeline.value = 4.5
    st.labels.mark("to")
    assert (st.labels.fail_from.value, st.labels.fail_to.value) == ("2", "4.5")
    assert st.labels.interval() == (2.0, 4.5)
    t = st.demo_samples[0]
    assert st.labels.marked is not None
    assert len(st.labels.marked.points) == int(((t >= 2.0) & (t <= 4.5)).sum())
    np.testing.assert_allclose(st.labels.marked.points, st.shown_tool_path[(t >= 2.0) & (t <= 4.5)],
                               atol=1e-6)
    sid = st.session.id
    st.labels.label(False)
    stored = st.service.get_session(sid).history[0]
    assert stored.label is False and stored.failure_intervals == [[2.0, 4.5]]
    assert st.labels.marked is None  # cleared with the answer
    assert (st.labels.fail_from.value, st.labels.fail_to.value) == ("", "")
    st.labels.fail_from.value, st.labels.fail_to.value = "1.5", "soon"  # typed in
    assert st.labels.interval() is None
    st.labels.fail_to.value = "3 s"
    assert st.labels.interval() == (1.5, 3.0)


def test_an_unsafe_proposal_is_red_with_its_reason_and_auto_fails(studio) -> None:
    st, safety = studio
    t = np.arange(200) / 50.0
    q = np.tile([1.2, 0.3, -1.2, -0.6, 0.0], (200, 1))
    q[:, 0] = 1.2 - 1.2 * np.clip((t - 1.0) / 0.3, 0, 1)
    demo = st.service.add_demonstration(Trajectory(times=t, positions=q, name="too fast",
                                                   robot="pepper_left_arm",
                                                   source=Source.UPLOAD))
    session, _ = st.service.create_session(SessionCreate(demonstration_id=demo.id,
                                                         safety_check="warn"))
    assert safety.wait_idle(120)
    st._sync_options()
    st.picker.value = f"{session.id}: {session.name}"
    assert st.session.id == session.id and st.safety_mode.value == "warn"
    assert st.paths["0"].label == "failure"  # red, though nobody labelled it
    assert "Unsafe in simulation:** LShoulderPitch exceeds 2.0 rad/s²" in st.labels.safety.content
    assert not st.labels.failure.disabled  # warn: the caretaker decides
    st.safety_mode.value = "auto"
    assert safety.wait_idle(120)
    st.refresh(force=True)
    assert st.session.history[0].reason == "simulation"
    assert "δ = 0.1 failed in simulation" in st.labels.safety.content


def test_the_buttons_wait_for_the_simulation_check(studio) -> None:
    st, safety = studio
    held, st.service.on_proposal = st.service.on_proposal, None  # hold the check back
    demo = st.service.list_demonstrations()[0]
    session, _ = st.service.create_session(SessionCreate(demonstration_id=demo.id))
    st._sync_options()
    st.picker.value = f"{session.id}: {session.name}"
    assert st.labels.success.disabled and st.labels.failure.disabled
    assert "Checking this proposal in simulation" in st.labels.safety.content
    st.service.on_proposal = held
    assert safety.resume() == 1 and safety.wait_idle(120)
    st.refresh()  # what the poll loop does: the check moved the session's stamp
    assert not st.labels.success.disabled
    assert "Passed the simulation check" in st.labels.safety.content


@contextmanager
def task_studio(tmp_path: Path, **tasks: object) -> Iterator[StudioView]:
    """A studio over a fresh store with the given task services (feeding=..., plating=...)."""
    settings = Settings(data_dir=tmp_path)
    db = open_database(settings)
    bootstrap(db, settings)
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    st = Studio(server, TeachingService(db), **tasks).open_view(server)  # type: ignore[arg-type]
    try:
        yield st
    finally:
        st.studio.close()
        for task in tasks.values():
            task.close()  # type: ignore[attr-defined]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            server.stop()


def _wait_state(service: object, state: str, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while service.status()["state"] != state and time.monotonic() < deadline:  # type: ignore[attr-defined]
        time.sleep(0.05)


def test_the_feeding_panel_shows_the_run_and_stop_stops_it(tmp_path: Path) -> None:
    from forkful.server.services.feeding_service import FeedingService

    feeding = FeedingService()
    with task_studio(tmp_path, feeding=feeding) as st:
        assert st.feeding is not None and not st.feeding.update()  # nothing to show yet
        st.feeding.bites.value = 2
        assert st.feeding.start_run() == "Starting…"
        assert "already going" in st.feeding.start_run()  # one run at a time
        _wait_state(feeding, "scoop", 30)
        with st._lock:
            assert st.feeding.update()
            status = feeding.status()
            assert st.robot_picker.value == "ur5" and st.robot_view.model.name == "ur5"
            np.testing.assert_allclose(st.robot_view.q, status["q"], atol=0.05)
            assert st.feeding.target is not None and st.feeding.mouth is not None
            assert "**scoop**, bite 1 of 2" in st.feeding.status.content
        assert st.stop_everything() == "**STOPPED** feeding."
        assert feeding.status()["state"] == "estopped" and not feeding.status()["running"]
        st.feeding.update()
        assert st.feeding.target is None  # markers gone with the run


def test_the_plating_panel_shows_the_frame_plan_and_slices(tmp_path: Path) -> None:
    from forkful.server.services.plating_service import PlatingService

    plating = PlatingService()
    with task_studio(tmp_path, plating=plating) as st:
        assert st.plating is not None and not st.plating.update()  # nothing to show yet
        st.plating.slices.value = 2
        assert st.plating.start_run() == "Starting…"
        assert "already going" in st.plating.start_run()  # one run at a time
        _wait_state(plating, "turn", 180)  # realtime: ~20 s of robot time to get there
        with st._lock:
            assert st.plating.update()
            status = plating.status()
            assert st.robot_view is not None and st.robot_view.model.name == "ur5"
            np.testing.assert_allclose(st.robot_view.q, status["q"], atol=0.05)
            assert st.plating.path is not None  # the chosen rotation's tip path
            assert st.plating.frame is not None  # the wrist camera's frame, added with the first
            assert st.plating.frame.image.shape == (240, 320, 3)
            assert "**turn**, place 1 of 2" in st.plating.status.content
        assert st.stop_everything() == "**STOPPED** plating."
        assert plating.status()["state"] == "estopped"


def test_the_workspace_map_is_drawn_on_the_table(studio) -> None:
    st, _ = studio
    st.robot_picker.value = "ur5"
    panel = st.workspace
    assert panel.grid is None and "No map" in panel.status.content
    assert panel.start().startswith("Mapping **ur5**")
    panel.wait(300)
    assert panel.maps is not None and panel.robot == "ur5"
    assert "m²** with rotation" in panel.status.content
    with_rotation, costs = panel.cells()
    assert panel.grid is not None and len(with_rotation) == np.isfinite(panel.maps.cost_with).sum()
    assert np.hypot(*with_rotation[:, :2].T).max() < 1.0  # within the UR5's reach with its fork
    colours = np.asarray(panel.grid.colors)
    assert colours.shape == (len(costs), 3)
    cheap, dear = int(np.argmin(costs)), int(np.argmax(costs))
    assert colours[cheap].tolist() != colours[dear].tolist()
    panel.rotation.value = False  # as recorded: fewer cells
    as_recorded, _ = panel.cells()
    assert 0 < len(as_recorded) < len(with_rotation)
    assert len(np.asarray(panel.grid.points)) == len(as_recorded)
    st.robot_picker.value = "kinova_mico"  # another arm: not this map
    assert panel.grid is None and panel.maps is None


def test_a_label_is_written_only_to_the_session_its_token_may_answer(studio) -> None:
    """Security round two, finding 2 (its write side): the session a studio label goes
    to is checked against the presser's token under the lock it is written under, so a
    picker switch between the button's check and the write cannot send a labeler's
    answer to another session."""
    from forkful.server.auth.tokens import create_token, token_by_id

    st, _ = studio
    first = st.session
    assert first is not None
    demo = first.demonstration_id
    other, _ = st.service.create_session(SessionCreate(demonstration_id=demo, delta0=0.05,
                                                       safety_check="off"))
    _, row = create_token(st.service.db, "labeler", first.id)
    labeler = token_by_id(st.service.db, row.id)
    st.select_session(other)  # the picker moved on: another session is shown now
    assert st.session is not None and st.session.id == other.id
    st.labels.label(True, labeler)
    assert st.service.get_session(other.id).iteration == 0  # nothing written there
    assert "Not recorded" in st.message.content and str(first.id) in st.message.content


def test_a_refused_safety_change_leaves_the_mode_as_it_was(studio) -> None:
    """A browser that may not change the safety mode picks another: viser has set the
    shared dropdown before the callback refuses, so the studio puts it back, and the
    session's mode stays what it was."""
    from types import SimpleNamespace

    from forkful.server.schemas.core import SessionUpdate

    st, _ = studio
    assert st.session is not None
    sid = st.session.id
    st.service.update_session(sid, SessionUpdate(safety_check="warn"))
    st.refresh(force=True)
    assert st.safety_mode.value == "warn"
    viewer = SimpleNamespace(client_id=987654, add_notification=lambda *a, **k: None)
    st.safety_mode._impl.value = "off"  # what viser does with the browser's message first
    for callback in list(st.safety_mode._impl.update_cb):
        callback(SimpleNamespace(client=viewer, client_id=viewer.client_id,
                                 target=st.safety_mode))
    assert st.service.get_session(sid).safety_check == "warn"
    assert st.safety_mode.value == "warn"


def test_a_change_made_while_the_panel_is_built_is_heard(tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """A browser sees each control as soon as it is made, and viser calls only the
    callbacks a control has when the browser's change arrives. A safety mode picked while
    the rest of the view was still being made (its last panel, here) was set on the
    dropdown and heard by nobody: the studio showed "warn", the session stayed "auto"
    (a CI run of test_an_open_socket_does_not_outlive_its_token). Each of the view's own
    controls has its callback from the start, and the change applies once the view is
    made."""
    import threading
    from types import SimpleNamespace

    from forkful.web.studio import studio_view

    settings = Settings(data_dir=tmp_path)
    db = open_database(settings)
    bootstrap(db, settings)
    service = TeachingService(db)
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    heard: list[threading.Thread] = []
    real = studio_view.WorkspacePanel

    def built_last(target, view):  # what viser does with a browser's pick, meanwhile
        counts = {name: len(getattr(view, name)._impl.update_cb)
                  for name in ("robot_picker", "picker", "safety_mode", "timeline")}
        assert all(counts.values()), counts
        view.safety_mode._impl.value = "warn"
        for callback in list(view.safety_mode._impl.update_cb):  # (in viser's threads)
            heard.append(threading.Thread(target=callback, args=(SimpleNamespace(
                client=None, client_id=None, target=view.safety_mode),)))
            heard[-1].start()
        return real(target, view)

    monkeypatch.setattr(studio_view, "WorkspacePanel", built_last)
    studio = Studio(server, service)
    try:
        view = studio.open_view(server)
        for thread in heard:
            thread.join(60)
        assert heard and view.session is not None
        assert service.get_session(view.session.id).safety_check == "warn"
        assert view.safety_mode.value == "warn"
    finally:
        studio.close()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            server.stop()
