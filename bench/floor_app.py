"""The floor a label's CPU is measured against (issue 33): a bare FastAPI POST.

It validates a one-field JSON body with pydantic, writes one row with one round trip
(``INSERT ... RETURNING``) through SQLAlchemy and psycopg to the same store the replicas
use, and answers a small JSON object, on uvicorn as a replica runs. Nothing else: no
tokens, no session state, no PSPS step. ``bench/server.py`` starts it beside the
replicas and divides a label's replica CPU by this POST's (``ratio_to_floor``).

``GET /floor/samples`` is a label's other request laid bare: one row of 2000 times and
2000 x 5 positions (float64, 96 kB, stored uncompressed) read by its key as a binary
row, and rendered as JSON from the arrays with orjson, the fastest way there is.
``bench/server.py`` adds the two to the PSPS step to show a label's own bare parts
beside the floor.

``POST /loop`` and ``GET /loop/samples`` are the same two requests as a replica takes a
plain label and its samples (PostgreSQL only): Starlette routes, as the replicas' lean
routes are, whose one statement each is awaited on one of the event loop's own psycopg
connections, with no worker thread. At the teaching pass's pace, the two and the PSPS
step are the least a label can cost on this stack: two HTTP requests, their round trips
to PostgreSQL, 10^4 floats rendered.

    FLOOR_DATABASE_URL=postgresql+psycopg://... uvicorn --app-dir bench \\
        floor_app:app_from_environment --factory
"""

from __future__ import annotations

import os
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import numpy as np
import orjson
import psycopg
from fastapi import FastAPI, Request, Response
from pydantic import BaseModel, ValidationError
from sqlalchemy import LargeBinary, bindparam, create_engine, make_url, text

SAMPLES, JOINTS = 2000, 5


class FloorBody(BaseModel):
    success: bool


def create(url: str) -> FastAPI:
    engine = create_engine(url, pool_size=8, max_overflow=8)
    sqlite = url.startswith("sqlite")
    key = "INTEGER PRIMARY KEY " + ("AUTOINCREMENT" if sqlite else "GENERATED ALWAYS AS IDENTITY")
    blob = "BLOB" if sqlite else "BYTEA"
    rng = np.random.default_rng(0)
    times = np.arange(SAMPLES) * 0.01
    positions = rng.normal(size=(SAMPLES, JOINTS)).cumsum(axis=0) * 0.01
    with engine.begin() as c:
        c.execute(text(f"CREATE TABLE IF NOT EXISTS bench_floor (id {key}, "
                       "success BOOLEAN NOT NULL)"))
        c.execute(text(f"CREATE TABLE IF NOT EXISTS bench_floor_samples (id {key}, "
                       f"times {blob} NOT NULL, positions {blob} NOT NULL)"))
        if not sqlite:  # stored as Forkful stores its arrays: out of line, uncompressed
            for column in ("times", "positions"):
                c.execute(text(f"ALTER TABLE bench_floor_samples ALTER COLUMN {column} "
                               "SET STORAGE EXTERNAL"))
        samples_id = int(c.execute(
            text("INSERT INTO bench_floor_samples (times, positions) VALUES (:t, :p) "
                 "RETURNING id").bindparams(bindparam("t", type_=LargeBinary),
                                            bindparam("p", type_=LargeBinary)),
            {"t": times.tobytes(), "p": positions.tobytes()}).scalar_one())
    insert = text("INSERT INTO bench_floor (success) VALUES (:success) RETURNING id")
    read = text("SELECT times, positions FROM bench_floor_samples WHERE id = :id")
    names = [f"q{j}" for j in range(JOINTS)]
    idle: list[psycopg.AsyncConnection] = []  # the loop's own connections (PostgreSQL)
    conninfo = make_url(url).set(drivername="postgresql").render_as_string(hide_password=False)

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        yield
        while idle:
            await idle.pop().close()

    @asynccontextmanager
    async def loop_connection() -> AsyncIterator[psycopg.AsyncConnection]:
        conn = idle.pop() if idle else await psycopg.AsyncConnection.connect(
            conninfo, autocommit=True)
        try:
            yield conn
        except BaseException:
            await conn.close()  # it may be in the middle of a statement: never lent again
            raise
        idle.append(conn)

    def rendered(t: bytes, p: bytes) -> Response:
        return Response(orjson.dumps(
            {"joint_names": names, "times": np.frombuffer(t),
             "positions": np.frombuffer(p).reshape(SAMPLES, JOINTS)},
            option=orjson.OPT_SERIALIZE_NUMPY), media_type="application/json")

    app = FastAPI(lifespan=lifespan)

    @app.get("/health")
    def health() -> dict[str, str]:
        return {"status": "ok"}

    @app.post("/floor")
    def floor(body: FloorBody) -> dict[str, int]:
        with engine.begin() as c:
            return {"id": int(c.execute(insert, {"success": body.success}).scalar_one())}

    @app.get("/floor/samples")
    def samples() -> Response:
        with engine.connect() as c:
            if sqlite:
                t, p = c.execute(read, {"id": samples_id}).one()
            else:  # a binary row, as the replicas read theirs: no hex to decode
                cursor = c.connection.driver_connection.cursor(binary=True)  # type: ignore[union-attr]
                cursor.execute("SELECT times, positions FROM bench_floor_samples WHERE id = %s",
                               (samples_id,))
                t, p = cursor.fetchone()
        return rendered(t, p)

    if not sqlite:  # Starlette routes, as the replicas' lean routes take a plain request
        async def loop_post(request: Request) -> Response:
            try:
                body = FloorBody.model_validate_json(await request.body())
            except ValidationError as error:
                return Response(error.json(), status_code=422, media_type="application/json")
            async with loop_connection() as c:
                cursor = await c.execute(
                    "INSERT INTO bench_floor (success) VALUES (%s) RETURNING id", (body.success,))
                row = await cursor.fetchone()
            return Response(orjson.dumps({"id": row[0] if row else None}),
                            media_type="application/json")

        async def loop_samples(_: Request) -> Response:
            async with loop_connection() as c:
                cursor = await c.cursor(binary=True).execute(
                    "SELECT times, positions FROM bench_floor_samples WHERE id = %s",
                    (samples_id,))
                t, p = await cursor.fetchone() or (b"", b"")
            return rendered(t, p)

        app.add_route("/loop", loop_post, methods=["POST"])
        app.add_route("/loop/samples", loop_samples, methods=["GET"])

    return app


def app_from_environment() -> FastAPI:
    return create(os.environ["FLOOR_DATABASE_URL"])
