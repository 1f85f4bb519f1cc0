"""Who may do what: API tokens and roles (``tokens``), the studio's one-time tickets
(``studio_tickets``)."""
