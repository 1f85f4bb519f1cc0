"""Bearer tokens: admins run the robot, labelers label one session from a share link.

Tokens are 32 random bytes (``fk_`` + URL-safe base64). Only their SHA-256 is stored:
a token has 256 bits of entropy, so a fast hash is safe and lets every request be
checked by one indexed lookup. Failed attempts are rate-limited per client address;
a valid token is never refused for them.
"""

from __future__ import annotations

import hashlib
import re
import secrets
import threading
import time
from collections import defaultdict, deque
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timedelta
from types import SimpleNamespace
from typing import Any

from sqlalchemy import Row, Subquery, bindparam, select

from forkful.errors import (
    AuthenticationError,
    ForkfulError,
    PermissionDeniedError,
    RateLimitedError,
)
from forkful.server.storage.database import Database
from forkful.server.storage.driver_statement import DriverStatement
from forkful.server.storage.loop_connections import LoopConnections
from forkful.server.storage.models import TokenRow, aware, utcnow

ROLES = ("admin", "labeler")
_DURATION = re.compile(r"^\s*(\d+(?:\.\d+)?)\s*([smhd])\s*$")
_UNITS = {"s": 1, "m": 60, "h": 3600, "d": 86400}


def new_token() -> str:
    """A fresh random token."""
    return "fk_" + secrets.token_urlsafe(32)


def hash_token(token: str) -> str:
    """The stored form of a token."""
    return hashlib.sha256(token.encode()).hexdigest()


def parse_duration(text: str) -> timedelta:
    """``"8h"``, ``"30m"``, ``"2d"``, ``"90s"`` as a timedelta."""
    match = _DURATION.match(text or "")
    if not match or float(match.group(1)) <= 0:
        raise ForkfulError(f"cannot read duration {text!r}; write e.g. 90s, 30m, 8h or 2d")
    return timedelta(seconds=float(match.group(1)) * _UNITS[match.group(2)])


@dataclass(frozen=True)
class TokenInfo:
    """Who is asking: a token's id, role and scope."""

    id: int
    role: str
    session_id: int | None
    expires_at: datetime | None

    def require_admin(self) -> None:
        if self.role != "admin":
            raise PermissionDeniedError("this needs an admin token; labeler tokens may only "
                                        "label the session they were shared for")

    def require_session(self, session_id: int) -> None:
        """Admins may label any session; a labeler only its own."""
        if self.role != "admin" and self.session_id != session_id:
            raise PermissionDeniedError(
                f"this labeler token is for session {self.session_id}, not {session_id}")


def create_token(db: Database, role: str = "admin", session_id: int | None = None,
                 expires_in: timedelta | None = None, note: str = "",
                 token: str | None = None) -> tuple[str, TokenRow]:
    """Store a new token (or the given one) and return it in clear, once."""
    if role not in ROLES:
        raise ForkfulError(f"unknown role {role!r}; choose one of: {', '.join(ROLES)}")
    if role == "labeler" and session_id is None:
        raise ForkfulError("a labeler token needs --session: the session it may label")
    token = token or new_token()
    expires = utcnow() + expires_in if expires_in is not None else None
    with db.write() as s:
        if session_id is not None:
            from forkful.server.storage.models import SessionRow

            if s.get(SessionRow, session_id) is None:
                raise ForkfulError(f"no teaching session {session_id}")
        row = TokenRow(token_hash=hash_token(token), role=role, session_id=session_id,
                       expires_at=expires, note=note)
        s.add(row)
    return token, row


def share_link(db: Database, base_url: str, session_id: int,
               hours: float) -> tuple[str, str, TokenRow]:
    """A link for a remote labeler: a new labeler token for ``session_id`` alone, expiring
    after ``hours`` [h], in the URL's fragment (``#token=``, which browsers never send to a
    server). Returns the URL, the token and its row."""
    token, row = create_token(db, "labeler", session_id, timedelta(hours=hours),
                              note="share link")
    return f"{base_url}/?session={session_id}#token={token}", token, row


class FailureLimiter:
    """At most ``limit`` failed attempts per client in any 60 s window, then HTTP 429."""

    def __init__(self, limit: int, window_s: float = 60.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.limit, self.window_s, self.clock = limit, window_s, clock
        self._failures: dict[str, deque[float]] = defaultdict(deque)
        self._lock = threading.Lock()

    def _prune(self, key: str, now: float) -> deque[float]:
        q = self._failures[key]
        while q and now - q[0] > self.window_s:
            q.popleft()
        return q

    def check(self, key: str) -> None:
        with self._lock:
            q = self._prune(key, self.clock())
            if len(q) >= self.limit:
                retry = int(self.window_s - (self.clock() - q[0])) + 1
                raise RateLimitedError(
                    f"too many failed authentication attempts; try again in {retry} s", retry)

    def fail(self, key: str) -> None:
        with self._lock:
            self._prune(key, self.clock()).append(self.clock())


#: Checks a token's row found beside what a request acts on (the row of
#: :func:`token_part`, None when no token has the hash): its info, or the error the
#: request is answered with (:meth:`Authenticator.session_check` makes one).
TokenCheck = Callable[[Any], TokenInfo]


class Authenticator:
    """Checks ``Authorization: Bearer`` headers against the token table: one indexed
    look-up a request (nothing cached, so a revoked token stops at once)."""

    #: Built once (building it cost more than running it), and run on the driver.
    _BY_HASH = DriverStatement(
        select(TokenRow.__table__).where(TokenRow.token_hash == bindparam("token_hash")))

    def __init__(self, db: Database, failures_per_minute: int) -> None:
        self.db = db
        self.limiter = FailureLimiter(failures_per_minute)

    def authenticate(self, header: str | None, client: str, limited: bool = True
                     ) -> TokenInfo:
        """The token's info; a valid token always passes, however many bad ones came from
        the same address (a shared tablet, a NAT, a proxy). A bad one counts against its
        address and, past the limit, is answered 429 instead of 401. ``limited=False``
        (STOP, the feeding stop) never answers 429."""
        token_hash = self.hash_checked(header, client, limited)
        with self.db.read_connection() as conn:
            row = self._BY_HASH.first(conn, {"token_hash": token_hash})
        return self.checked(row, client, limited)

    async def authenticate_on_loop(self, header: str | None, client: str,
                                   loop_connections: LoopConnections) -> TokenInfo:
        """:meth:`authenticate` (``limited``), its look-up awaited on one of the event
        loop's connections: the same answers and the same counting."""
        token_hash = self.hash_checked(header, client)
        async with loop_connections.connection() as conn:
            row = await self._BY_HASH.first_async(conn, loop_connections.dialect,
                                                  {"token_hash": token_hash})
        return self.checked(row, client)

    # The two halves of every look-up, also for one made inside another statement (the
    # lean label's, one round trip for the token and the session it labels).
    def hash_checked(self, header: str | None, client: str, limited: bool = True) -> str:
        """The hash of the bearer token in ``header``; a missing or malformed one counts
        against ``client`` (see :meth:`authenticate` for ``limited``) and raises."""
        try:
            return self._hash_of(header)
        except AuthenticationError:
            self._failed(client, limited)
            raise

    def checked(self, row: Any, client: str, limited: bool = True) -> TokenInfo:
        """:func:`token_info` of the token's row as looked up by its hash (None: none
        has it), a bad one counted against ``client`` (see :meth:`authenticate`)."""
        try:
            return token_info(row)
        except AuthenticationError:
            self._failed(client, limited)
            raise

    def session_check(self, client: str, session_id: int) -> TokenCheck:
        """:meth:`checked` (``limited``) of a token's row, which must also be allowed to
        act on ``session_id`` (:meth:`TokenInfo.require_session`)."""
        def check(row: Any) -> TokenInfo:
            token = self.checked(row, client)
            token.require_session(session_id)
            return token

        return check

    def _failed(self, client: str, limited: bool) -> None:
        if limited:
            self.limiter.check(client)
            self.limiter.fail(client)

    @staticmethod
    def _hash_of(header: str | None) -> str:
        """The hash of the bearer token in ``header`` (AuthenticationError if none)."""
        if not header:
            raise AuthenticationError("this needs a token: send 'Authorization: Bearer <token>'")
        scheme, _, token = header.partition(" ")
        if scheme.lower() != "bearer" or not token.strip():
            raise AuthenticationError("the Authorization header must be 'Bearer <token>'")
        return hash_token(token.strip())


#: The columns :func:`token_info` reads, as ``t_<name>``.
_INFO_COLUMNS = ("id", "role", "session_id", "expires_at", "revoked_at")


def token_by_hash() -> Subquery:
    """The token whose hash is the parameter ``token_hash``, as a subquery of at most one
    row and the columns :func:`token_info` reads, named ``t_<name>``: a statement that
    outer-joins it on true reads the token beside its own rows, in one round trip
    (:func:`token_part` takes it back out)."""
    table = TokenRow.__table__
    return (select(*(table.c[name].label(f"t_{name}") for name in _INFO_COLUMNS))
            .where(table.c.token_hash == bindparam("token_hash")).subquery("token"))


def token_part(row: Any) -> SimpleNamespace | None:
    """The token of a row joined to :func:`token_by_hash` (None when no token has the
    hash), for :meth:`Authenticator.checked`."""
    if row.t_id is None:
        return None
    return SimpleNamespace(**{name: getattr(row, f"t_{name}") for name in _INFO_COLUMNS})


def token_by_id(db: Database, token_id: int) -> TokenInfo:
    """The info of token ``token_id`` if it is still good (AuthenticationError if not)."""
    with db.read() as s:
        return token_info(s.get(TokenRow, token_id))


def token_info(row: TokenRow | Row[Any] | None) -> TokenInfo:
    """A token row's info, if the token is known, not revoked and not expired."""
    if row is None or row.revoked_at is not None:
        raise AuthenticationError("unknown or revoked token")
    expires = aware(row.expires_at) if row.expires_at is not None else None  # SQLite: naive
    if expires is not None and expires <= utcnow():
        raise AuthenticationError("this token has expired; ask for a new share link")
    return TokenInfo(row.id, row.role, row.session_id, expires)
