"""FastAPI dependencies, as ``Annotated`` aliases the routes declare."""

from __future__ import annotations

import logging
from typing import Annotated

from fastapi import Depends, Path, Request, Response
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from pydantic import BaseModel

from forkful.errors import AuthenticationError
from forkful.server.api.client_address import client_address, origin_allowed
from forkful.server.api.heavy_work import HeavyWork
from forkful.server.api.samples_cache import SamplesCache
from forkful.server.auth.tokens import Authenticator, TokenCheck, TokenInfo
from forkful.server.config import Settings
from forkful.server.services.driver_service import DriverService
from forkful.server.services.feeding_service import FeedingService
from forkful.server.services.plating_service import PlatingService
from forkful.server.services.teaching_service import TeachingService
from forkful.server.storage.loop_connections import LoopConnections

log = logging.getLogger(__name__)
#: The bearer scheme: the credentials of a request's Authorization header, or None.
bearer = HTTPBearer(auto_error=False, description="an admin or labeler token")

# The look-ups below are async: they run on the event loop, so a route such as STOP
# never waits for a worker thread just to find its services.


async def get_service(request: Request) -> TeachingService:
    return request.app.state.service


async def get_feeding(request: Request) -> FeedingService:
    return request.app.state.feeding


async def get_plating(request: Request) -> PlatingService:
    return request.app.state.plating


async def get_drivers(request: Request) -> DriverService:
    return request.app.state.drivers


async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_heavy(request: Request) -> HeavyWork:
    return request.app.state.heavy


async def get_samples_cache(request: Request) -> SamplesCache:
    return request.app.state.samples


def _header(credentials: HTTPAuthorizationCredentials | None) -> str | None:
    """The ``Authorization`` header as :data:`bearer` read it."""
    return f"{credentials.scheme} {credentials.credentials}" if credentials else None


def authenticate(request: Request, credentials: HTTPAuthorizationCredentials | None,
                 limited: bool) -> TokenInfo:
    """The token of ``credentials`` (as :data:`bearer` reads them), checked; ``limited``:
    a failure counts against the client's address."""
    auth: Authenticator = request.app.state.auth
    return auth.authenticate(_header(credentials),
                             client_address(request, request.app.state.settings), limited)


async def authenticate_on_loop(request: Request,
                               credentials: HTTPAuthorizationCredentials | None,
                               conns: LoopConnections) -> TokenInfo:
    """:func:`authenticate` (``limited``), its look-up awaited on the event loop's
    connections (the lean label route, on PostgreSQL)."""
    auth: Authenticator = request.app.state.auth
    return await auth.authenticate_on_loop(
        _header(credentials), client_address(request, request.app.state.settings), conns)


def session_token_check(request: Request, credentials: HTTPAuthorizationCredentials | None,
                        session_id: int) -> tuple[str, TokenCheck]:
    """:func:`authenticate` (``limited``) for a statement that looks the token up beside
    what the request acts on (the lean label on the loop, one round trip for both): the
    hash to look up (a missing or malformed header raises here, counted), and the check
    of the token's row it found (:func:`~forkful.server.auth.tokens.token_part`): a good
    token that may act on ``session_id``, or the request's error, counted as
    :func:`authenticate` counts it."""
    auth: Authenticator = request.app.state.auth
    client = client_address(request, request.app.state.settings)
    return (auth.hash_checked(_header(credentials), client),
            auth.session_check(client, session_id))


def get_token(request: Request,
              credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)],
              ) -> TokenInfo:
    return authenticate(request, credentials, limited=True)


#: The header a Forkful page sends with a STOP, with or without a token.
STOP_HEADER = "x-forkful-stop"


async def get_stop_token(request: Request,
                         credentials: Annotated[HTTPAuthorizationCredentials | None,
                                                Depends(bearer)]) -> TokenInfo | None:
    """Who may stop: anyone on a Forkful page, since stopping is always safe.

    A valid token, never rate limited. Without one (or with an expired one), a request
    that carries ``X-Forkful-Stop: 1`` from this server's own origin, or from no page at
    all: a cross-site page can neither set that header without a CORS preflight this
    server never grants, nor pass the origin check, so no other site can stop the arm. A
    stop without a token is logged with the client's address, and returns None. It is
    async: the one indexed look-up runs on the event loop, not behind busy worker
    threads."""
    try:
        return authenticate(request, credentials, limited=False)
    except AuthenticationError:
        settings = request.app.state.settings
        if request.headers.get(STOP_HEADER) != "1" or not origin_allowed(request, settings):
            raise AuthenticationError(
                "a stop needs a token, or the X-Forkful-Stop: 1 header from one of this "
                "server's pages") from None
        log.warning("stop without a token from %s (%s)", client_address(request, settings),
                    request.url.path)
        return None


def get_admin(token: Annotated[TokenInfo, Depends(get_token)]) -> TokenInfo:
    token.require_admin()
    return token


ServiceDep = Annotated[TeachingService, Depends(get_service)]
FeedingDep = Annotated[FeedingService, Depends(get_feeding)]
PlatingDep = Annotated[PlatingService, Depends(get_plating)]
DriversDep = Annotated[DriverService, Depends(get_drivers)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
HeavyDep = Annotated[HeavyWork, Depends(get_heavy)]
SamplesCacheDep = Annotated[SamplesCache, Depends(get_samples_cache)]
TokenDep = Annotated[TokenInfo, Depends(get_token)]
StopTokenDep = Annotated[TokenInfo | None, Depends(get_stop_token)]
AdminDep = Annotated[TokenInfo, Depends(get_admin)]

#: Database ids and proposal numbers, bounded so no request can overflow an integer column.
MAX_ID = 2**53
DemoId = Annotated[int, Path(ge=1, le=MAX_ID, description="demonstration id")]
SessionId = Annotated[int, Path(ge=1, le=MAX_ID, description="teaching session id")]
MAX_PROPOSAL_N = 10_000
ProposalN = Annotated[int, Path(ge=0, le=MAX_PROPOSAL_N, description="proposal number, from 0")]


def rendered(model: BaseModel, status_code: int = 200) -> Response:
    """``model`` as JSON, rendered once by pydantic (FastAPI would validate it again)."""
    return Response(model.model_dump_json(), status_code=status_code,
                    media_type="application/json")
