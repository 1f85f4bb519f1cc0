"""The studio's scene parts, drawn by viser and rendered in headless Chromium."""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import pytest
import viser
from server_process import free_port

from forkful.robots import load_robot
from forkful.robots.simulation.layouts import layout_for
from forkful.server.bootstrap import sample_demonstration
from forkful.teaching.psps import PSPS
from forkful.web.studio.scene import (
    MAX_DRAWN_POINTS,
    PATH_COLORS,
    VIEW_DIRECTION,
    PathView,
    RobotView,
    TableView,
    framing,
    tool_path,
)


@pytest.fixture
def server() -> Iterator[viser.ViserServer]:
    srv = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    yield srv
    srv.stop()


@pytest.mark.parametrize("name", ["ur5", "niryo_one", "kinova_mico", "pepper_left_arm"])
def test_every_robot_is_drawn_and_posed(server: viser.ViserServer, name: str) -> None:
    model = load_robot(name)
    view = RobotView(server, model, name=f"/{name}")
    q = model.clip(model.home + 0.1)
    view.update_joints(q)
    np.testing.assert_allclose(view.q, q)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # viser may remove a shared node twice
        view.remove()


@pytest.mark.parametrize("name", ["ur5", "niryo_one", "kinova_mico", "pepper_left_arm"])
def test_the_camera_frames_the_arm_and_its_dishes(name: str) -> None:
    """Issue 32, point 7: the arm was small in a large table view. Every dish and the base
    are in a 50° view, and the farthest of them near its edge (the view is not mostly table)."""
    layout, reach = layout_for(name), load_robot(name).reach
    position, look_at = (np.array(v) for v in framing(layout, reach))
    axis = (look_at - position) / np.linalg.norm(look_at - position)
    np.testing.assert_allclose(-axis, VIEW_DIRECTION, atol=1e-9)
    points = [(0.0, 0.0, layout.table_z)] + [(o.xy[0], o.xy[1], layout.table_z)
                                             for o in layout.objects]
    angles = []
    for point in np.array(points):
        ray = (point - position) / np.linalg.norm(point - position)
        angles.append(np.degrees(np.arccos(np.clip(ray @ axis, -1, 1))))
    assert max(angles) < 25.0, angles  # inside the view
    assert max(angles) > 9.0, angles  # and not a speck in its middle
    assert np.linalg.norm(look_at - position) < 2.5 * reach


def test_paths_update_and_refuse_bad_input(server: viser.ViserServer) -> None:
    path = PathView(server, "/paths/p", np.random.default_rng(0).normal(size=(20, 3)))
    assert path.label == "pending" and len(path._segments()) == 19
    path.update_label("success")
    dotted = PathView(server, "/paths/d", np.zeros((21, 3)), "demonstration", dotted=True)
    assert len(dotted._segments()) == 10
    # A long path is drawn through evenly spaced points, its ends among them (issue 32,
    # point 7: 1,500-point paths cost an idle tab half a core with software WebGL).
    long = np.cumsum(np.random.default_rng(1).normal(size=(2000, 3)), axis=0)
    drawn = PathView(server, "/paths/long", long)
    assert len(drawn.points) == 2000 and len(drawn._segments()) == MAX_DRAWN_POINTS - 1
    np.testing.assert_array_equal(drawn.drawn_points()[[0, -1]], long[[0, -1]].astype(np.float32))
    with pytest.raises(ValueError, match="choose one of"):
        path.update_label("maybe")
    with pytest.raises(ValueError, match="points"):
        path.update_points(np.zeros((1, 3)))
    path.remove()
    assert path.handle is None


HANG_MS = 600_000  # [ms] a browser that has not drawn a frame in 10 min has hung


def test_scene_renders_in_a_browser(server: viser.ViserServer, browser,
                                    artifacts: Path) -> None:
    model = load_robot("pepper_left_arm")
    demo = sample_demonstration()
    RobotView(server, model)
    TableView(server, layout_for(model.name))
    PathView(server, "/paths/demo", tool_path(model, demo.positions), "demonstration",
             dotted=True)
    run = PSPS(demo, 0.1)
    for label in ("success", "failure"):
        PathView(server, f"/paths/{label}", tool_path(model, run.current().trajectory.positions),
                 label)
        run.label(label == "success")
    server.scene.set_up_direction("+z")
    server.initial_camera.position = (1.2, -0.9, 0.7)
    server.initial_camera.look_at = (0.2, 0.1, 0.05)
    page = browser.new_page(viewport={"width": 1100, "height": 750})
    page.goto(f"http://127.0.0.1:{server.get_port()}/")
    page.wait_for_selector("canvas", timeout=HANG_MS)
    # Software WebGL draws a few frames a second, far fewer on a loaded machine: no clock
    # decides here. Each screenshot waits for a frame as long as it takes (HANG_MS only
    # catches a browser that hangs), and the scene is looked at again until it is all
    # drawn, a bounded number of times.
    shot = artifacts / "studio-scene.png"
    missing = ["nothing yet"]
    for _ in range(40):
        page.screenshot(path=str(shot), timeout=HANG_MS)
        missing = _missing(cv2.imread(str(shot)))
        if not missing:
            break
    page.close()
    assert not missing, missing


def _missing(image: np.ndarray | None) -> list[str]:
    """What the screenshot does not show yet: the table, the rice, both labelled paths."""
    if image is None or image.std() <= 10:
        return ["a blank page"]
    near = lambda rgb: np.all(np.abs(image.astype(int) - rgb[::-1]) < 40, axis=2)  # noqa: E731
    # Lit from above, the table top shows lighter than its base colour: warm beige.
    rgb = image[..., ::-1].astype(int)
    table = (rgb[..., 0] - rgb[..., 2] > 15) & (rgb[..., 0] - rgb[..., 2] < 60) & (
        rgb[..., 0] > 180)
    missing = [] if table.mean() > 0.03 else ["the table"]
    rice = (rgb[..., 2] - rgb[..., 0] > 60) & (rgb[..., 2] > 150)
    missing += [] if rice.sum() > 300 else ["the blue rice container"]
    return missing + [f"the {label} path" for label in ("success", "failure")
                      if near(np.array(PATH_COLORS[label])).sum() <= 20]
