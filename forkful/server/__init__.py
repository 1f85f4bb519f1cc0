"""What runs the service: the application (``app.py``), the REST API (``api/``), the services
(``services/``), the schemas they share (``schemas/``), storage, events, jobs, auth and
settings. It stands on the domain packages below it and imports nothing of ``forkful.web``.
The version is ``forkful.__version__``."""
