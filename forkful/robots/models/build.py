"""Write the generated URDFs, and every arm's allowed-collision matrix (SRDF), into
``forkful/robots/models/urdf/``.

    python -m forkful.robots.models.build
"""

from __future__ import annotations

from pathlib import Path

from forkful.robots.models.kinova_mico import MICO
from forkful.robots.models.niryo_one import V1, V2
from forkful.robots.models.pepper import pepper_left_arm_spec
from forkful.robots.models.urdf_builder import ChainSpec, build_urdf

URDF_DIR = Path(__file__).with_name("urdf")


def generated_specs() -> list[ChainSpec]:
    """Every chain whose URDF Forkful writes itself."""
    return [V1, V2, MICO, pepper_left_arm_spec()]


def main() -> None:
    URDF_DIR.mkdir(exist_ok=True)
    for spec in generated_specs():
        path = URDF_DIR / f"{spec.name}.urdf"
        path.write_text(build_urdf(spec))
        print(f"wrote {path}")
    # The allowed-collision matrices, from the URDFs just written (and the UR5's).
    from forkful.robots.models import collision_matrix
    from forkful.robots.models.registry import _pin_model, load_robot, robot_names

    _pin_model.cache_clear()  # the models of the files just written
    for name in robot_names():
        model = load_robot(name)
        pairs = collision_matrix.generate(model)
        path = collision_matrix.srdf_path(model)
        path.write_text(collision_matrix.to_srdf(model, pairs))
        counts = {r: sum(p.reason == r for p in pairs) for r in
                  ("Adjacent", "Default", "Always", "Never")}
        print(f"wrote {path}: " + ", ".join(f"{n} {r}" for r, n in counts.items()))


if __name__ == "__main__":
    main()
