"""Who each studio browser is, and what it may do: the API's tokens and roles, per client.

viser has no authentication of its own. The studio's viser server listens on loopback
only; browsers reach it through the API's ``/studio`` route, which checks the origin
and the token at the WebSocket upgrade (:mod:`forkful.server.api.routes.studio`) and
then relays the connection here with a one-time ticket in the URL
(:mod:`forkful.server.auth.studio_tickets`: in memory, or in the store when the studio runs
as its own process). A connection that arrives without a valid ticket (someone
dialling the studio's port directly) is closed, and a plain HTTP request to that port gets
a 404 instead of viser's page (:mod:`forkful.web.studio.viser_port`).

The roles are the API's:

- no token: view only (pick, replay, scrub; reading is open), and STOP: stopping is
  always safe, so anyone who may see the studio may stop;
- a labeler: also answer its own session (Success, Failure, the failure mark);
- an admin: everything (safety mode, recording, feeding, robots).

Every GUI callback that changes something goes through :meth:`StudioAccess.gated`, which
passes the client's token on, so a label made in the studio carries it.

Before viser acts on a message from a browser, :meth:`StudioAccess.admits` looks at it: a
client without a redeemed ticket is not heard at all, and a GUI update may carry only a
control's ``value`` (all that viser's own page ever sends). viser would otherwise set any
attribute a client names on a control's state, its callbacks (``update_cb``), its props or
``removed`` among them, before a Forkful callback could check anything.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable
from typing import Any, Literal
from urllib.parse import parse_qs, urlsplit

import viser
from viser._messages import GuiUpdateMessage

from forkful.errors import AuthenticationError, PermissionDeniedError
from forkful.server.auth.studio_tickets import MemoryTickets, Tickets
from forkful.server.auth.tokens import TokenInfo, token_by_id
from forkful.server.storage.database import Database
from forkful.server.storage.models import utcnow
from forkful.web.studio.viser_port import serve_no_pages

Need = Literal["token", "session", "admin"]

#: What a client may change on a control: its value. Callbacks, props and structure are
#: the server's alone.
CLIENT_PROPERTIES = frozenset({"value"})


def _connection(server: viser.ViserServer, client_id: int) -> Any:
    """viser's raw WebSocket connection of a client (its handshake), or None."""
    infra = getattr(server, "_websock_server", None)
    return getattr(infra, "_live_connections", {}).get(client_id)


class StudioAccess:
    """Tickets from the authenticating route, and the token of every connected client."""

    def __init__(self, server: viser.ViserServer, tickets: Tickets | None = None,
                 db: Database | None = None) -> None:
        """``db``: the store the tokens are in, so that every action re-checks its token
        (an expired or revoked one then does nothing; without a store, the expiry alone)."""
        self.server = server
        self.db = db
        self._lock = threading.Lock()
        self.tickets = tickets or MemoryTickets()
        self._clients: dict[int, TokenInfo | None] = {}
        #: Set while at least one browser is connected: with nobody watching, the studio's
        #: loops sleep (an idle server costs no CPU).
        self.watched = threading.Event()
        # viser's own connection hook runs as the WebSocket opens, before any message
        # from it is handled (its ClientHandle comes only with the first camera message).
        serve_no_pages(server)  # its port answers the relayed WebSocket, and no page
        infra = server._websock_server
        self._guard(infra)
        infra.on_client_connect(self._opened)
        infra.on_client_disconnect(self._disconnected)

    @property
    def port(self) -> int:
        """The loopback port the authenticating route relays to."""
        return int(self.server.get_port())

    def issue_ticket(self, token: TokenInfo | None) -> str:
        """A one-time ticket for a connection the route has checked (None: view only)."""
        return self.tickets.issue(token)

    def upstream(self, ticket: str) -> str:
        """Where the route relays a connection holding ``ticket``."""
        return f"ws://127.0.0.1:{self.port}/?ticket={ticket}"

    def admits(self, client_id: int, message: object) -> bool:
        """Whether viser may act on ``message`` from ``client_id`` at all."""
        with self._lock:
            if client_id not in self._clients:  # no ticket redeemed: it is being closed
                return False
        if isinstance(message, GuiUpdateMessage):
            return bool(message.updates) and set(message.updates) <= CLIENT_PROPERTIES
        return True

    def _guard(self, handler: Any) -> None:
        """Put :meth:`admits` in front of ``handler``'s dispatch of incoming messages (the
        server's, and each connection's: viser hands every message to both)."""
        dispatch = handler._handle_incoming_message

        async def guarded(client_id: int, message: Any) -> None:
            if self.admits(client_id, message):
                await dispatch(client_id, message)

        handler._handle_incoming_message = guarded

    def _opened(self, connection: Any) -> None:
        """A WebSocket opened: keep it if it brought a valid ticket, else close it."""
        self._guard(connection)
        conn = _connection(self.server, connection.client_id)
        path = getattr(getattr(conn, "request", None), "path", "") or ""
        ticket = parse_qs(urlsplit(path).query).get("ticket", [""])[0]
        valid, token = self.tickets.redeem(ticket)
        if valid:
            with self._lock:
                self._clients[connection.client_id] = token
                self.watched.set()
        else:  # not through the route: no origin or token was checked
            self._close(conn)

    def admitted(self, client: viser.ClientHandle) -> bool:
        """Whether ``client`` came through the route with a ticket (and is still here)."""
        with self._lock:
            return client.client_id in self._clients

    def greet(self, client: viser.ClientHandle) -> None:
        """Tell the browser what it may do."""
        with self._lock:
            if client.client_id not in self._clients:
                return
            token = self._clients[client.client_id]
        who = ("view only: sign in on the tablet page and open the studio from there "
               "to answer or control" if token is None else
               "signed in as admin" if token.role == "admin" else
               f"signed in as labeler of session {token.session_id}")
        client.gui.add_markdown(f"*Studio access: {who}.*")

    def _close(self, conn: Any) -> None:
        loop = getattr(getattr(self.server, "_websock_server", None),
                       "_background_event_loop", None)
        if conn is not None and loop is not None:
            asyncio.run_coroutine_threadsafe(conn.close(1008, "use the /studio route"), loop)

    def _disconnected(self, client: Any) -> None:
        with self._lock:
            self._clients.pop(client.client_id, None)
            if not self._clients:
                self.watched.clear()

    def token(self, client: viser.ClientHandle | None) -> TokenInfo | None:
        """The token a client came with (None: view only, or not a browser's event)."""
        if client is None:
            return None
        with self._lock:
            return self._clients.get(client.client_id)

    def check(self, client: viser.ClientHandle | None, need: Need,
              session_id: int | None = None) -> TokenInfo:
        """The client's token if it may do what ``need`` says; else PermissionDeniedError."""
        token = self.token(client)
        if token is not None:
            token = self._still_good(client, token)
        if token is None:
            raise PermissionDeniedError("the studio is view-only without a token: sign in "
                                        "on the tablet page, then open the 3D studio")
        if need == "admin":
            token.require_admin()
        elif need == "session":
            if session_id is None:
                raise PermissionDeniedError("no session is shown")
            token.require_session(session_id)
        return token

    def _still_good(self, client: viser.ClientHandle | None,
                    token: TokenInfo) -> TokenInfo:
        """``token`` as the store has it now; PermissionDeniedError, and the browser view
        only from then on, if it expired or was revoked since the socket opened."""
        try:
            if self.db is not None:
                return token_by_id(self.db, token.id)
            if token.expires_at is not None and token.expires_at <= utcnow():
                raise AuthenticationError("this token has expired")
            return token
        except AuthenticationError as exc:
            if client is not None:
                with self._lock:
                    if client.client_id in self._clients:
                        self._clients[client.client_id] = None
            raise PermissionDeniedError(f"{exc}: sign in again on the tablet page, then "
                                        "open the 3D studio") from None

    def gated(self, need: Need, action: Callable[[TokenInfo | None], object],
              session: Callable[[], int | None] = lambda: None,
              refused: Callable[[], object] | None = None) -> Callable[[Any], None]:
        """A GUI callback that runs ``action(token)`` only for a client allowed to.

        A refused client is told why in a notification of its own; ``refused`` then puts
        a shared control back (a dropdown another client must not see changed). An event
        with no client is the studio's own doing (viser calls the callbacks when Python
        sets a value), so it runs with no token."""

        def callback(event: Any) -> None:
            client = getattr(event, "client", None)
            if client is None:
                action(None)
                return
            try:
                token = self.check(client, need, session())
            except PermissionDeniedError as exc:
                client.add_notification("Not allowed", str(exc), color="red",
                                        auto_close_seconds=8.0)
                if refused is not None:
                    refused()
                return
            action(token)

        return callback
