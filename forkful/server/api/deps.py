"""FastAPI dependencies, as ``Annotated`` aliases the routes declare."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Path, Request, Response
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from pydantic import BaseModel

from forkful.server.api.client_address import client_address
from forkful.server.api.heavy_work import HeavyWork
from forkful.server.api.samples_cache import SamplesCache
from forkful.server.auth.tokens import Authenticator, TokenInfo
from forkful.server.config import Settings
from forkful.server.services.driver_service import DriverService
from forkful.server.services.feeding_service import FeedingService
from forkful.server.services.plating_service import PlatingService
from forkful.server.services.teaching_service import TeachingService

_bearer = HTTPBearer(auto_error=False, description="an admin or labeler token")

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


def _authenticate(request: Request, credentials: HTTPAuthorizationCredentials | None,
                  limited: bool) -> TokenInfo:
    auth: Authenticator = request.app.state.auth
    header = f"{credentials.scheme} {credentials.credentials}" if credentials else None
    return auth.authenticate(header, client_address(request, request.app.state.settings),
                             limited)


def get_token(request: Request,
              credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
              ) -> TokenInfo:
    return _authenticate(request, credentials, limited=True)


async def get_stop_token(request: Request,
                         credentials: Annotated[HTTPAuthorizationCredentials | None,
                                                Depends(_bearer)]) -> TokenInfo:
    """Any valid token, never rate limited: STOP must always get through. It is async:
    the one indexed look-up runs on the event loop, not behind busy worker threads."""
    return _authenticate(request, credentials, limited=False)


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
StopTokenDep = Annotated[TokenInfo, Depends(get_stop_token)]
AdminDep = Annotated[TokenInfo, Depends(get_admin)]

#: Database ids and proposal numbers, bounded so no request can overflow an integer column.
MAX_ID = 2**53
DemoId = Annotated[int, Path(ge=1, le=MAX_ID, description="demonstration id")]
SessionId = Annotated[int, Path(ge=1, le=MAX_ID, description="teaching session id")]
ProposalN = Annotated[int, Path(ge=0, le=10_000, description="proposal number, from 0")]


def rendered(model: BaseModel, status_code: int = 200) -> Response:
    """``model`` as JSON, rendered once by pydantic (FastAPI would validate it again)."""
    return Response(model.model_dump_json(), status_code=status_code,
                    media_type="application/json")
