"""Closed-form IK of a spherical wrist: every branch, and nothing the DLS finds missing."""

from __future__ import annotations

import numpy as np
import pytest

from forkful.robots import load_robot
from forkful.robots.kinematics.chain_ik import Chain
from forkful.robots.kinematics.spherical_wrist import SphericalWrist
from forkful.robots.models.utensils import default_utensil


def _chain(name: str) -> Chain:
    return Chain.from_robot(load_robot(name), default_utensil(name))


@pytest.mark.parametrize("name,spherical", [("niryo_one", True), ("niryo_one_v2", False),
                                            ("kinova_mico", False), ("pepper_left_arm", False),
                                            ("ur5", False)])
def test_only_a_wrist_whose_axes_meet_is_solved_in_closed_form(name: str, spherical: bool
                                                                ) -> None:
    assert (SphericalWrist.from_chain(_chain(name)) is not None) == spherical


def _same(a: np.ndarray, b: np.ndarray, atol: float = 1e-6) -> bool:
    return bool(np.all(np.abs((a - b + np.pi) % (2 * np.pi) - np.pi) < atol))


def test_every_branch_reproduces_the_pose_and_the_true_one_is_among_them() -> None:
    chain = _chain("niryo_one")
    wrist = SphericalWrist.from_chain(chain)
    assert wrist is not None
    rng = np.random.default_rng(3)
    qs = rng.uniform(chain.lower, chain.upper, (300, 6))
    targets = np.array([chain.fk(q) for q in qs])
    sols = wrist.solve(targets)
    assert sols.shape == (300, 8, 6)
    for q, T, branches in zip(qs, targets, sols, strict=True):
        found = [s for s in branches if np.all(np.isfinite(s))]
        assert len(found) == 8
        for s in found:
            np.testing.assert_allclose(chain.fk(s), T, atol=1e-7)
        assert any(_same(s, q) for s in found)


def test_the_dls_finds_no_solution_the_closed_form_misses() -> None:
    chain = _chain("niryo_one")
    wrist = SphericalWrist.from_chain(chain)
    rng = np.random.default_rng(8)
    for _ in range(10):
        T = chain.fk(rng.uniform(chain.lower, chain.upper))
        branches = wrist.solve(T)
        for _ in range(40):
            q, ok, _ = chain.solve(T, rng.uniform(chain.lower, chain.upper))
            if ok:  # DLS stops within 1e-6 of the pose: its joints within ~1e-5
                assert any(_same(q, s, 1e-4) for s in branches if np.all(np.isfinite(s)))


def test_an_unreachable_pose_has_no_branch() -> None:
    wrist = SphericalWrist.from_chain(_chain("niryo_one"))
    T = np.eye(4)
    T[0, 3] = 2.0
    assert np.all(np.isnan(wrist.solve(T)))
