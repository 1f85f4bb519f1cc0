"""One import package, ``forkful``, from the repository's top-level folders.

``robots/``, ``server/`` and ``web/`` keep their place in the repository (the design card's
layout) and install as ``forkful.robots``, ``forkful.server`` and ``forkful.web``; the
subpackages follow their parent's folder. Nothing but ``forkful`` lands in site-packages.
Everything else about the build is in ``pyproject.toml``; this file only lists the
packages, which ``[tool.setuptools.packages.find]`` cannot prefix.
"""

from setuptools import find_packages, setup

PARTS = ("robots", "server", "web")

setup(
    packages=["forkful", *(f"forkful.{name}" for name in
                           find_packages(include=[f"{part}*" for part in PARTS]))],
    package_dir={"forkful": "forkful", **{f"forkful.{part}": part for part in PARTS}},
)
