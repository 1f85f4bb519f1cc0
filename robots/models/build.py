"""Write the generated URDFs into ``robots/models/urdf/``.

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


if __name__ == "__main__":
    main()
