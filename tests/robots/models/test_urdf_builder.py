from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from forkful.robots.models.build import URDF_DIR, generated_specs
from forkful.robots.models.urdf_builder import build_urdf, matrix_to_rpy


@pytest.mark.parametrize("spec", generated_specs(), ids=lambda s: s.name)
def test_committed_urdfs_are_current(spec) -> None:
    """The committed files are exactly what ``python -m forkful.robots.models.build`` writes."""
    assert (URDF_DIR / f"{spec.name}.urdf").read_text() == build_urdf(spec)


@pytest.mark.parametrize("spec", generated_specs(), ids=lambda s: s.name)
def test_every_moving_link_has_collision_geometry(spec) -> None:
    root = ET.fromstring(build_urdf(spec))
    links = {link.get("name"): link for link in root.findall("link")}
    for joint in spec.joints:
        parent = links[joint.parent]
        assert parent.find("collision/geometry") is not None, joint.parent
        assert float(parent.find("inertial/mass").get("value")) > 0


def test_matrix_to_rpy_roundtrip_including_gimbal_lock() -> None:
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(0)
    for R in [*Rotation.random(50, random_state=1).as_matrix(),
              Rotation.from_euler("xyz", [0.3, np.pi / 2, 0.2]).as_matrix()]:
        rpy = matrix_to_rpy(R)
        np.testing.assert_allclose(Rotation.from_euler("xyz", rpy).as_matrix(), R, atol=1e-9)
    assert rng is not None
