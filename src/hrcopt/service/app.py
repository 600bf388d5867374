"""The study's web service (FastAPI): the participant page, the experimenter pages and their
JSON API over :mod:`hrcopt.study`, and ``POST /v1/decide`` for a robot controller over
:mod:`hrcopt.study.decisions`. Nothing here decides or records on its own: it checks the
request's shape and who asks, then calls the study.

* ``/`` participant page (access key in the URL fragment ``#key=...`` or typed in);
  ``/experimenter`` experimenter page (token in ``#token=...``).
* Participant API: header ``X-Participant-Key``; a session of another participant is not found.
* Experimenter API under ``/v1/admin``: header ``Authorization: Bearer <token>``.
* Every error is a 4xx JSON ``{"detail": "<one clear sentence>"}``; bodies over 64 KiB get 413.
"""

from __future__ import annotations

import io
import json
import secrets
from pathlib import Path
from typing import Annotated, Literal

from fastapi import Depends, FastAPI, Header, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, ConfigDict, Field

from hrcopt.errors import HrcoptError
from hrcopt.study.analysis import compare_study, puzzle_times
from hrcopt.study.decisions import PAPER_STUDY_DURATIONS, RobotSetting, decide
from hrcopt.study.export import table_frame
from hrcopt.study.puzzles import InvalidMoveError, Puzzle
from hrcopt.study.session import SessionNotFoundError, SessionStateError, Study, StudySettings
from hrcopt.study.storage import TABLES, StudyStore

STATIC = Path(__file__).parent / "static"
MAX_BODY_BYTES = 64 * 1024


# -- request and response shapes ----------------------------------------------------------------
class TaskSetting(BaseModel):
    """The assembly task's durations (seconds): the human's g, w, b and the robot's g, w, c."""

    model_config = ConfigDict(extra="forbid")
    human_times: tuple[float, float, float] = Field(PAPER_STUDY_DURATIONS.human, description="t_h of g, w, b (Sec. 5.3: 20, 0, 20)")
    robot_times: tuple[float, float, float] = Field(PAPER_STUDY_DURATIONS.robot, description="t_r of g, w, c (Sec. 5.3: 60, 20, 60)")


class HumanModelIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    i1: float = Field(description="P(human good action)")
    i2: float = Field(description="P(human wait); P(error) = 1 - I1 - I2")


class DecideIn(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"case": "C2", "human_action": "g"}]})
    case: str = Field(max_length=64, description="a registered metric set: C1 state of the art, C2 time (Eq. 13), C3 time and "
                                                  "errors (Eq. 14, needs human_model), or a user's")
    human_action: Literal["g", "w", "b"] = Field(description="the human's action this iteration: good, wait, bad")
    task: TaskSetting = Field(default_factory=TaskSetting)
    human_model: HumanModelIn | None = Field(None, description="(I1, I2): required for C3")


class DecideOut(BaseModel):
    case: str
    human_action: str
    robot_action: Literal["g", "w", "c"] = Field(description="good (place a cube), wait, correct (remove the wrong cube)")
    utilities: dict[str, float] = Field(description="U of each robot action (Eq. 12)")
    t_C1: float | None = Field(None, description="Eq. 15, with a human model")
    t_C2: float | None = Field(None, description="Eq. 15, with a human model")


class ParticipantIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    case: str = Field("C2", max_length=64, description="a registered metric set (C1, C2, C3 or a user's)")
    i1: float | None = None
    i2: float | None = None
    human_times: tuple[float, float, float] = PAPER_STUDY_DURATIONS.human
    robot_times: tuple[float, float, float] = PAPER_STUDY_DURATIONS.robot
    turn_limit_s: float = 20.0
    robot_delay_s: float | None = Field(None, description="seconds before the robot's answer shows; null: the server's default")
    puzzles: list[str] | None = Field(None, description="explicit protocol; default: 2 training puzzles then 3 drawn from the five")
    seed: int | None = Field(None, description="seed of the random draw of the protocol")


class TurnIn(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)
    turn: int | None = Field(None, description="the iteration the page plays (from 1); a mismatch is refused")
    cube: str | None = Field(None, max_length=64)
    slot: str | None = Field(None, max_length=64)
    pass_: bool = Field(False, alias="pass", description="pass the turn (w)")
    timeout: bool = Field(False, description="the turn clock ran out: recorded as a pass")
    client_duration_s: float | None = Field(None, description="the page's measure of the human's duration")


# -- errors -------------------------------------------------------------------------------------
def _error(status: int, message: str, **extra: object) -> JSONResponse:
    return JSONResponse({"detail": message, **extra}, status_code=status)


async def _read_body(receive, limit: int | None = None) -> bytes | None:  # noqa: ANN001 - ASGI receive
    """The whole request body (reading stops once past ``limit``); None if the client left."""
    body = bytearray()
    more = True
    while more:
        msg = await receive()
        if msg["type"] == "http.disconnect":
            return None
        body += msg.get("body", b"")
        more = msg.get("more_body", False)
        if limit is not None and len(body) > limit:
            break
    return bytes(body)


def _replaying(body: bytes, receive):  # noqa: ANN001, ANN202 - ASGI receive
    """An ASGI receive that gives the already-read body once, then defers to ``receive``."""
    replayed = False

    async def replay():  # noqa: ANN202
        nonlocal replayed
        if not replayed:
            replayed = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return replay


class BodyLimit:
    """Refuse bodies over ``limit`` bytes (413), whether announced by Content-Length or not."""

    def __init__(self, app, limit: int = MAX_BODY_BYTES) -> None:  # noqa: ANN001 - an ASGI app
        self.app, self.limit = app, limit

    async def __call__(self, scope, receive, send) -> None:  # noqa: ANN001
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        message = f"request body too large: the limit is {self.limit} bytes"
        for name, value in scope["headers"]:
            if name == b"content-length":
                try:
                    too_big = int(value) > self.limit
                except ValueError:
                    too_big = False
                if too_big:
                    await _error(413, message)(scope, receive, send)
                    return
        if scope.get("method") not in ("POST", "PUT", "PATCH"):
            await self.app(scope, receive, send)
            return
        # Read the whole (small) body first: an oversized one never reaches the app.
        body = await _read_body(receive, self.limit)
        if body is None:
            return
        if len(body) > self.limit:
            await _error(413, message)(scope, receive, send)
            return
        await self.app(scope, _replaying(body, receive), send)


class DecisionCache:
    """Memoize ``POST /v1/decide``: the decision is a pure function of the request body, so a
    200 answer is kept (bounded LRU, keyed by content type and exact body) and served again
    without routing and validation. Anything not seen before goes through the API as usual, so
    every error still gets the API's own message. A robot controller sends a handful of
    distinct bodies (one task setting, three human actions), hence a hit nearly every time."""

    def __init__(self, app, path: str = "/v1/decide", size: int = 1024, max_key: int = 4096) -> None:  # noqa: ANN001
        from collections import OrderedDict

        self.app, self.path, self.size, self.max_key = app, path, size, max_key
        self.cache: OrderedDict[tuple[bytes, bytes], tuple[list, bytes]] = OrderedDict()

    async def __call__(self, scope, receive, send) -> None:  # noqa: ANN001
        if scope["type"] != "http" or scope["path"] != self.path or scope["method"] != "POST":
            await self.app(scope, receive, send)
            return
        body = await _read_body(receive)
        if body is None:
            return
        ctype = next((v for k, v in scope["headers"] if k == b"content-type"), b"")
        key = (ctype, body)
        hit = self.cache.get(key)
        if hit is not None:
            self.cache.move_to_end(key)
            await send({"type": "http.response.start", "status": 200, "headers": hit[0]})
            await send({"type": "http.response.body", "body": hit[1]})
            return
        start: dict = {}
        chunks: list[bytes] = []

        async def capture(msg) -> None:  # noqa: ANN001
            if msg["type"] == "http.response.start":
                start.update(msg)
            elif msg["type"] == "http.response.body":
                chunks.append(msg.get("body", b""))
                if not msg.get("more_body") and start.get("status") == 200 and len(body) <= self.max_key:
                    self.cache[key] = (list(start.get("headers", [])), b"".join(chunks))
                    if len(self.cache) > self.size:
                        self.cache.popitem(last=False)
            await send(msg)

        await self.app(scope, _replaying(body, receive), capture)


def _validation_message(exc: RequestValidationError) -> tuple[int, str]:
    errors = exc.errors()
    if any(e.get("type") == "json_invalid" for e in errors):
        e = next(e for e in errors if e.get("type") == "json_invalid")
        return 400, f"malformed JSON body: {e.get('ctx', {}).get('error', e.get('msg'))}"
    parts = []
    for e in errors:
        loc = ".".join(str(p) for p in e.get("loc", ()) if p != "body") or "body"
        parts.append(f"{loc}: {e.get('msg')}" + (f" (got {e['input']!r})" if "input" in e and not isinstance(e["input"], dict | list) else ""))
    return 422, "invalid request: " + "; ".join(parts)


# -- the application ----------------------------------------------------------------------------
def create_app(db: str | Path, token: str | None = None, puzzles: dict[str, Puzzle] | None = None,
               robot_delay_s: float | None = 1.0) -> FastAPI:
    """The service over the study database ``db``; ``token`` guards the experimenter API (a
    random one when None, in ``app.state.token``)."""
    from hrcopt.study.puzzles import load_puzzles

    store = StudyStore(db)
    study = Study(store, puzzles if puzzles is not None else load_puzzles())
    token = token or secrets.token_urlsafe(18)
    StudySettings(robot_delay_s=robot_delay_s)  # validate the default now

    # FastAPI's /docs and /redoc pages load their JavaScript from a CDN: nothing here downloads
    # at run time, so they are off; the OpenAPI description is served at /openapi.json.
    app = FastAPI(title="hrcopt study service", version="1", docs_url=None, redoc_url=None,
                  description="Real collaboration sessions (Sec. 5.3 of Hani Daniel Zakaria et al. 2021) and the robot's decision "
                              "d_{M,S} of the assembly task for a robot controller (POST /v1/decide).")
    app.state.study, app.state.store, app.state.token = study, store, token
    app.add_middleware(DecisionCache)  # inside BodyLimit: the body it reads is already bounded
    app.add_middleware(BodyLimit, limit=MAX_BODY_BYTES)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        status, message = _validation_message(exc)
        return _error(status, message)

    @app.exception_handler(HrcoptError)
    async def _hrcopt(request: Request, exc: HrcoptError) -> JSONResponse:
        status = 404 if isinstance(exc, SessionNotFoundError) else 409 if isinstance(exc, SessionStateError) else 422
        return _error(status, str(exc))

    def experimenter(authorization: Annotated[str | None, Header()] = None) -> None:
        supplied = (authorization or "").removeprefix("Bearer ").strip()
        if not supplied or not secrets.compare_digest(supplied.encode(), token.encode()):
            raise _Unauthorized

    class _Unauthorized(HrcoptError):
        pass

    @app.exception_handler(_Unauthorized)
    async def _unauthorized(request: Request, exc: _Unauthorized) -> JSONResponse:
        return _error(401, "experimenter token missing or wrong: send 'Authorization: Bearer <token>' (printed when the server started)")

    admin = [Depends(experimenter)]

    # pages
    @app.get("/", include_in_schema=False)
    def participant_page() -> FileResponse:
        return FileResponse(STATIC / "participant.html")

    @app.get("/experimenter", include_in_schema=False)
    def experimenter_page() -> FileResponse:
        return FileResponse(STATIC / "experimenter.html")

    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    @app.get("/healthz", tags=["service"])
    def healthz() -> dict:
        return {"ok": True, "journal_mode": store.journal_mode}

    # the robot's decision
    @app.post("/v1/decide", response_model=DecideOut, tags=["robot"],
              summary="The robot's action after the human's (Eq. 6: PIEF + subgame-perfect Nash on Eq. 12 utilities)")
    async def v1_decide(body: DecideIn) -> Response:
        m = body.human_model
        d = decide(body.case, body.human_action, body.task.human_times, body.task.robot_times,
                   None if m is None else m.i1, None if m is None else m.i2)
        doc = {"case": d.case, "human_action": d.human_action, "robot_action": d.robot_action, "utilities": d.utilities,
               "t_C1": d.t_c1, "t_C2": d.t_c2}
        return Response(json.dumps(doc, separators=(",", ":")), media_type="application/json")

    # participant
    @app.get("/v1/me", tags=["participant"])
    def me(x_participant_key: Annotated[str | None, Header()] = None) -> dict:
        return study.participant_for_key(x_participant_key)

    @app.get("/v1/sessions/{session_id}", tags=["participant"])
    def session_state(session_id: str, x_participant_key: Annotated[str | None, Header()] = None) -> dict:
        study.session_for(session_id, x_participant_key)
        return _participant_view(study.state(session_id))

    @app.post("/v1/sessions/{session_id}/start", tags=["participant"],
              summary="Start the session (or resume it after a crash: the current turn's clock restarts)")
    def start(session_id: str, x_participant_key: Annotated[str | None, Header()] = None) -> dict:
        study.session_for(session_id, x_participant_key)
        return _participant_view(study.start(session_id))

    @app.post("/v1/sessions/{session_id}/turns", tags=["participant"],
              summary="Play one turn: the move (or a pass); the turn is committed before the robot's answer is returned")
    def turn(session_id: str, body: TurnIn, x_participant_key: Annotated[str | None, Header()] = None) -> dict:
        study.session_for(session_id, x_participant_key)
        if body.pass_ or body.timeout:
            if body.cube is not None or body.slot is not None:
                raise InvalidMoveError("a pass (or a timeout) names no cube and no slot")
        elif body.cube is None or body.slot is None:
            raise InvalidMoveError("a move needs a cube and a slot; send {\"pass\": true} to pass")
        result = study.play_turn(session_id, body.cube, body.slot, timeout=body.timeout,
                                 client_duration_s=body.client_duration_s, expected_turn=body.turn)
        return {"turn": result.turn, "state": _participant_view(result.state)}

    # experimenter
    @app.get("/v1/admin/puzzles", tags=["experimenter"], dependencies=admin)
    def puzzles_list() -> list[dict]:
        return [p.as_dict() for p in study.puzzles.values()]

    @app.post("/v1/admin/participants", tags=["experimenter"], dependencies=admin, status_code=201,
              summary="Create a pseudonymous participant and assign the protocol and the robot's case")
    def create_participant(body: ParticipantIn) -> dict:
        setting = RobotSetting.build(body.case, body.human_times, body.robot_times, body.i1, body.i2)
        settings = StudySettings(setting, body.turn_limit_s, robot_delay_s if body.robot_delay_s is None else body.robot_delay_s)
        return study.create_participant(settings, body.puzzles, body.seed)

    @app.get("/v1/admin/participants", tags=["experimenter"], dependencies=admin)
    def participants() -> list[dict]:
        return [study.participant(p["id"]) for p in store.participants()]

    @app.get("/v1/admin/sessions", tags=["experimenter"], dependencies=admin)
    def sessions() -> list[dict]:
        return [study.session_summary(s) for s in store.sessions()]

    @app.get("/v1/admin/sessions/{session_id}", tags=["experimenter"], dependencies=admin)
    def session_detail(session_id: str) -> dict:
        state = study.state(session_id)
        state["puzzle"] = Study.puzzle_of(study.session_row(session_id)).as_dict()
        return state

    @app.get("/v1/admin/report", tags=["experimenter"], dependencies=admin,
             summary="Table 3 totals per finished session and Figure 5 per puzzle (measured against deduced)")
    def report() -> dict:
        from hrcopt.report.study import figure5_rows, session_rows

        comparisons = compare_study(store)
        return {"sessions": session_rows(comparisons), "figure5": figure5_rows(puzzle_times(comparisons))}

    @app.get("/v1/admin/export/{name}", tags=["experimenter"], dependencies=admin,
             summary="Download a table (participants, sessions, puzzles, turns) as .csv or .parquet")
    def export(name: str) -> Response:
        table, _, fmt = name.partition(".")
        if table not in TABLES or fmt not in ("csv", "parquet"):
            return _error(404, f"unknown export {name!r}; expected <table>.csv or <table>.parquet with table one of {', '.join(TABLES)}")
        frame = table_frame(store, table)
        if fmt == "csv":
            body, media = frame.to_csv(index=False).encode(), "text/csv"
        else:
            buf = io.BytesIO()
            frame.to_parquet(buf, index=False)
            body, media = buf.getvalue(), "application/vnd.apache.parquet"
        return Response(body, media_type=media, headers={"Content-Disposition": f'attachment; filename="{name}"'})

    return app


def _participant_view(state: dict) -> dict:
    """The state without what a participant must not see (utilities stay: Nao's answer only)."""
    out = dict(state)
    out["turns"] = [{k: v for k, v in t.items() if k not in ("utilities", "t_C1", "t_C2")} for t in state["turns"]]
    return out
