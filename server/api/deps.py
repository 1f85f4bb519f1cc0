"""FastAPI dependencies, as ``Annotated`` aliases the routes declare."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Path, Request, Response
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from pydantic import BaseModel

from forkful.server.auth import Authenticator, TokenInfo
from forkful.server.config import Settings
from forkful.server.drivers_service import DriverService
from forkful.server.feeding.service import FeedingService
from forkful.server.teaching_service import TeachingService

_bearer = HTTPBearer(auto_error=False, description="an admin or labeler token")


def get_service(request: Request) -> TeachingService:
    return request.app.state.service


def get_feeding(request: Request) -> FeedingService:
    return request.app.state.feeding


def get_drivers(request: Request) -> DriverService:
    return request.app.state.drivers


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_token(request: Request,
              credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
              ) -> TokenInfo:
    auth: Authenticator = request.app.state.auth
    client = request.client.host if request.client else "unknown"
    header = f"{credentials.scheme} {credentials.credentials}" if credentials else None
    return auth.authenticate(header, client)


def get_admin(token: Annotated[TokenInfo, Depends(get_token)]) -> TokenInfo:
    token.require_admin()
    return token


ServiceDep = Annotated[TeachingService, Depends(get_service)]
FeedingDep = Annotated[FeedingService, Depends(get_feeding)]
DriversDep = Annotated[DriverService, Depends(get_drivers)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
TokenDep = Annotated[TokenInfo, Depends(get_token)]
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
