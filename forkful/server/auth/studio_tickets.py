"""One-time tickets from the API's authenticating ``/studio`` route to the studio.

The route checks a browser's origin and token, then relays its WebSocket to the
studio's viser server with a ticket in the URL; the studio lets in only connections
whose ticket it can redeem, once, within ``TICKET_S``, and gives each the ticket's
token (its role) for every control. Where the studio runs inside ``forkful serve``
the tickets live in memory; where it runs as its own process (``forkful studio``)
they live in the store both share, so the login holds across processes.
"""

from __future__ import annotations

import secrets
import threading
import time
from datetime import timedelta
from typing import Protocol

from sqlalchemy import delete, insert

from forkful.errors import AuthenticationError
from forkful.server.auth.tokens import TokenInfo, hash_token, token_by_id
from forkful.server.storage.database import Database
from forkful.server.storage.models import StudioTicketRow, aware, utcnow

TICKET_S = 30.0  # [s] a ticket not used by then is void


class Tickets(Protocol):
    def issue(self, token: TokenInfo | None) -> str:
        """A ticket for a connection the route has checked (None: view only)."""

    def redeem(self, ticket: str) -> tuple[bool, TokenInfo | None]:
        """(valid, its token) for a ticket, which is then spent."""


class MemoryTickets:
    """Tickets in this process (the studio inside ``forkful serve``)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._tickets: dict[str, tuple[TokenInfo | None, float]] = {}

    def issue(self, token: TokenInfo | None) -> str:
        ticket = secrets.token_urlsafe(24)
        now = time.monotonic()
        with self._lock:
            self._tickets = {k: v for k, v in self._tickets.items() if v[1] > now}
            self._tickets[ticket] = (token, now + TICKET_S)
        return ticket

    def redeem(self, ticket: str) -> tuple[bool, TokenInfo | None]:
        with self._lock:
            entry = self._tickets.pop(ticket, None)
        if entry is None or entry[1] <= time.monotonic():
            return False, None
        return True, entry[0]


class StoreTickets:
    """Tickets in the store (the studio as its own process). Only a ticket's hash is
    stored; redeeming deletes the row, and the token is looked up again then, so a
    token revoked in between lets nobody in with its role."""

    def __init__(self, db: Database) -> None:
        self.db = db

    def issue(self, token: TokenInfo | None) -> str:
        ticket = secrets.token_urlsafe(24)
        now = utcnow()
        with self.db.write_connection() as s:
            s.execute(delete(StudioTicketRow).where(StudioTicketRow.expires_at < now))
            s.execute(insert(StudioTicketRow).values(
                ticket_hash=hash_token(ticket), token_id=None if token is None else token.id,
                expires_at=now + timedelta(seconds=TICKET_S)))
        return ticket

    def redeem(self, ticket: str) -> tuple[bool, TokenInfo | None]:
        if not ticket or len(ticket) > 100:
            return False, None
        with self.db.write_connection() as s:
            row = s.execute(delete(StudioTicketRow)
                            .where(StudioTicketRow.ticket_hash == hash_token(ticket))
                            .returning(StudioTicketRow.token_id,
                                       StudioTicketRow.expires_at)).one_or_none()
        if row is None or aware(row.expires_at) <= utcnow():
            return False, None
        if row.token_id is None:
            return True, None
        try:
            return True, token_by_id(self.db, row.token_id)
        except AuthenticationError:  # revoked or expired since the route checked it
            return False, None


class RemoteStudio:
    """The route's view of a studio in another process: where it is, and its tickets."""

    def __init__(self, db: Database, url: str) -> None:
        self.tickets, self.url = StoreTickets(db), url.rstrip("/")

    def issue_ticket(self, token: TokenInfo | None) -> str:
        return self.tickets.issue(token)

    def upstream(self, ticket: str) -> str:
        return f"{self.url}/?ticket={ticket}"
