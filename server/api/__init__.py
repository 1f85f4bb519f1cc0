"""The REST API: routers under ``server.api.routes``, dependencies in ``deps``."""
