"""The 2 x 2 ablation: its findings come out of the simulated plate."""

from __future__ import annotations

import json

import pytest

from forkful.cli.main import main
from forkful.feeding.ablation import CONDITIONS, AblationConfig, run_ablation, run_food
from forkful.feeding.spoon_camera import SpoonCamera, tuned_checker


@pytest.fixture(scope="module")
def results() -> dict:
    return run_ablation(["rice", "nuts"], AblationConfig())


def test_random_location_with_feedback_feeds_the_most_per_metre(results) -> None:
    for name in ("rice", "nuts"):
        per_metre = {c: results[name][c]["grams_per_meter"] for c in CONDITIONS}
        assert max(per_metre, key=per_metre.get) == "random+feedback", (name, per_metre)
        assert results[name]["random+feedback"]["grams_per_bite"] > (
            results[name]["random"]["grams_per_bite"])
    assert results["rice"]["p_feedback"] < 0.05  # feedback matters, as in the thesis


def test_randomising_the_location_matters_more_for_rice_than_for_nuts(results) -> None:
    rice, nuts = results["rice"]["randomization_gain"], results["nuts"]["randomization_gain"]
    assert rice > 1.5 * nuts > 1.5


def test_the_settling_parameter_drives_the_food_difference(results) -> None:
    """Nuts that do not settle behave like rice: randomising matters as much again."""
    stuck = run_food("nuts", AblationConfig(), settling=0.0)
    assert stuck["randomization_gain"] > 1.5 * results["nuts"]["randomization_gain"]
    assert stuck["fixed"]["grams_per_bite"] < 0.7 * results["nuts"]["fixed"]["grams_per_bite"]


def test_the_spoon_check_tells_enough_from_too_little() -> None:
    import numpy as np

    checker = tuned_checker("rice", required_grams=3.5, seed=1)
    camera = SpoonCamera("rice", np.random.default_rng(7))
    assert sum(checker.has_enough(camera.image(5.5)) for _ in range(20)) >= 18
    assert sum(checker.has_enough(camera.image(1.0)) for _ in range(20)) <= 2
    assert sum(checker.has_food(camera.image(0.0)) for _ in range(20)) <= 2  # the bite taken
    assert all(checker.has_food(camera.image(2.0)) for _ in range(20))


def test_the_cli_prints_the_json_the_issue_names(tmp_path, capsys) -> None:
    out = tmp_path / "fig34.png"
    assert main(["ablation", "--food", "rice", "--bites", "4", "--trials", "2", "--json",
                 "--quiet", "--plot", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"rice"}
    assert {"random+feedback", "random", "fixed+feedback", "fixed", "p_feedback"} <= set(
        data["rice"])
    assert set(data["rice"]["fixed"]) >= {"grams_per_bite", "grams_per_meter"}
    assert out.stat().st_size > 20_000
    assert main(["ablation", "--bites", "1"]) == 2
