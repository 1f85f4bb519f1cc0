"""Front ends: the viser 3D studio (``studio/``; each scene part takes its viser server
explicitly) and the tablet page's static files (``static/``, served by the API)."""
