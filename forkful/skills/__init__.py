"""Skills: what was taught and improved, as the motions tasks perform. The store side is
:mod:`forkful.server.services.skill_service`."""
