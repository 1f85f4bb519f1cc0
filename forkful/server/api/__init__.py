"""The REST API: routers under ``forkful.server.api.routes``, dependencies in ``deps``."""
