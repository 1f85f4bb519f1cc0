"""Events: the in-process broker behind SSE (``broker``) and, between replicas, PostgreSQL's
``NOTIFY`` (``postgres``)."""
