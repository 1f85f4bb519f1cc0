"""Where the tablet's and the studio's own files are: the folders under ``forkful/web/``.

Found from the installed ``forkful`` package (``importlib.resources``), not by counting
parent folders, and without importing :mod:`forkful.web`: the API serves these files, it
runs no studio code.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

WEB_DIR = Path(str(files("forkful"))) / "web"
TABLET_DIR = WEB_DIR / "static"  # the tablet page: index.html, app.js, style.css, ...
STUDIO_ASSETS_DIR = WEB_DIR / "studio"  # the studio's additions to viser's page (a11y.*)
