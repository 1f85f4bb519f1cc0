"""The floor a label's CPU is measured against (issue 33): a bare FastAPI POST.

It validates a one-field JSON body with pydantic, writes one row with one round trip
(``INSERT ... RETURNING``) through SQLAlchemy and psycopg to the same store the replicas
use, and answers a small JSON object, on uvicorn as a replica runs. Nothing else: no
tokens, no session state, no PSPS step. ``bench/server.py`` starts it beside the
replicas and divides a label's replica CPU by this POST's (``ratio_to_floor``).

    FLOOR_DATABASE_URL=postgresql+psycopg://... uvicorn --app-dir bench \\
        floor_app:app_from_environment --factory
"""

from __future__ import annotations

import os

from fastapi import FastAPI
from pydantic import BaseModel
from sqlalchemy import create_engine, text


class FloorBody(BaseModel):
    success: bool


def create(url: str) -> FastAPI:
    engine = create_engine(url, pool_size=8, max_overflow=8)
    with engine.begin() as c:
        c.execute(text("CREATE TABLE IF NOT EXISTS bench_floor (id INTEGER PRIMARY KEY "
                       + ("AUTOINCREMENT" if url.startswith("sqlite") else
                          "GENERATED ALWAYS AS IDENTITY")
                       + ", success BOOLEAN NOT NULL)"))
    insert = text("INSERT INTO bench_floor (success) VALUES (:success) RETURNING id")
    app = FastAPI()

    @app.get("/health")
    def health() -> dict[str, str]:
        return {"status": "ok"}

    @app.post("/floor")
    def floor(body: FloorBody) -> dict[str, int]:
        with engine.begin() as c:
            return {"id": int(c.execute(insert, {"success": body.success}).scalar_one())}

    return app


def app_from_environment() -> FastAPI:
    return create(os.environ["FLOOR_DATABASE_URL"])
