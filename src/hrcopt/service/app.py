"""The study's web service (FastAPI): the participant page, the experimenter pages and their
JSON API over :mod:`hrcopt.study`, and ``POST /v1/decide`` for a robot controller: the
decision d_{M,S} (Eq. 6) of the framework's robot in any registered task (:mod:`hrcopt.tasks`)
under any metric set (:func:`hrcopt.metrics.get_metric_set`), by
:func:`hrcopt.tasks.decisions.decide`. Nothing here decides or records on its own: it checks the
request's shape and who asks, then calls the study.

* ``/`` participant page (access key in the URL fragment ``#key=...`` or typed in);
  ``/experimenter`` experimenter page (token in ``#token=...``); both clear the fragment once
  read.
* Participant API: header ``X-Participant-Key``; a session of another participant is not
  found; answers never show the condition (case, I1, I2) nor the utilities (blinding).
* Experimenter API under ``/v1/admin``: header ``Authorization: Bearer <token>`` (the scheme in
  any case), a token of at least 16 characters.
* Every answer is JSON (but the pages and the exports' files) with the security headers, and
  every error ``{"detail": "<one clear sentence>"}`` with the status the OpenAPI description
  lists: 400 malformed JSON or HTTP (uvicorn's own 400 too) or a Host header that is not the
  server's (a server beyond loopback), 401 token, 404 not found, 409 state (a move during the
  robot's answer, a timeout before the deadline), 413 body over 64 KiB, 415 not JSON, 422 bad
  value, 500 an error of the service itself, 503 database busy (retry; a turn's answer gives a
  ``receipt`` to send back with the move), read-only or damaged. The API's answers but the
  robot's decision are ``Cache-Control: no-store``.
* The server is the clock: a move is stamped when it arrives, and that stamp decides its
  duration and whether it came in time (:meth:`hrcopt.study.session.Study.play_turn`).
* ``/healthz`` and ``POST /v1/decide`` do not depend on the database.
"""

from __future__ import annotations

import hashlib
import hmac
import io
import math
import secrets
import sqlite3
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Literal

from fastapi import Depends, FastAPI, Query, Request, Security
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.utils import get_openapi
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.security import APIKeyHeader, HTTPAuthorizationCredentials, HTTPBearer
from fastapi.staticfiles import StaticFiles
from pydantic_core import to_json

from hrcopt.core.memo import BoundedCache
from hrcopt.core.utility import MetricSet
from hrcopt.errors import HrcoptError, InvalidGameError, UnknownNameError
from hrcopt.humans import ActionDistribution
from hrcopt.metrics import METRIC_SETS, get_metric_set, metric_set_names
from hrcopt.service.asgi import MAX_BODY_BYTES, SECURITY_HEADERS, BodyLimit, DecisionCache, HostCheck, SecurityHeaders
from hrcopt.service.models import (
    DecideIn,
    DecideOut,
    ErrorOut,
    HealthOut,
    MeOut,
    ParticipantIn,
    SessionState,
    TurnAnswer,
    TurnIn,
)
from hrcopt.study.analysis import compare_study, puzzle_times
from hrcopt.study.decisions import RobotSetting
from hrcopt.study.export import table_frame
from hrcopt.study.plays import TaskSetting
from hrcopt.study.puzzles import InvalidMoveError, Puzzle
from hrcopt.study.session import SessionNotFoundError, SessionStateError, Study, StudySettings, participant_view
from hrcopt.tasks import TASKS, decisions, get_task
from hrcopt.tasks.assembly import STUDY_SET
from hrcopt.study.storage import TABLES, StorageBusyError, StorageCorruptError, StorageError, StudyStore, storage_error

STATIC = Path(__file__).parent / "static"
#: the shortest experimenter token accepted
MIN_TOKEN_LENGTH = 16
#: longest value shown back in an error message
_SHOWN = 60

ERRORS = {
    400: "malformed JSON body",
    401: "experimenter token missing or wrong",
    404: "no such participant, session or table (another participant's session is not found either)",
    409: "the session does not allow it now (not started, finished, a turn that does not follow)",
    413: f"request body over {MAX_BODY_BYTES} bytes",
    415: "request body that is not JSON",
    422: "a value of the wrong type or out of range, a missing or unknown field",
    503: "the study database is locked by another process (retry in a moment), read-only or damaged",
}
BODY = (400, 413, 415, 422)
Limit = Annotated[int, Query(ge=1, le=500, description="at most this many (paging)")]
Offset = Annotated[int, Query(ge=0, le=10**9, description="skip this many (paging)")]
AccessKeys = Annotated[Literal["true", "false"], Query(description="participants: include the access keys (true or false)")]
#: the experimenter's token: 'Authorization: Bearer <token>' (the scheme in any case)
BEARER = HTTPBearer(auto_error=False, scheme_name="experimenter", description="the token printed by hrcopt serve")
ParticipantKey = Annotated[str | None, Security(APIKeyHeader(name="X-Participant-Key", auto_error=False, scheme_name="participant",
                                                             description="the participant's access code"))]


def _errors(*codes: int) -> dict:
    return {code: {"model": ErrorOut, "description": ERRORS[code]} for code in sorted(set(codes))}


def _error(status: int, message: str, headers: dict | None = None) -> JSONResponse:
    return JSONResponse({"detail": message}, status_code=status, headers=headers)


def _shown(value: object) -> str:
    text = repr(value)
    return text if len(text) <= _SHOWN else text[:_SHOWN] + f"... ({len(text)} characters)"


def _validation_message(exc: RequestValidationError) -> tuple[int, str]:
    errors = exc.errors()
    bad_json = next((e for e in errors if e.get("type") == "json_invalid"), None)
    if bad_json is not None:
        return 400, f"malformed JSON body: {bad_json.get('ctx', {}).get('error', bad_json.get('msg'))}"
    parts = []
    for e in errors:
        loc = ".".join(str(p) for p in e.get("loc", ()) if p != "body") or "body"
        shown = f" (got {_shown(e['input'])})" if "input" in e and not isinstance(e["input"], dict | list) else ""
        parts.append(f"{loc}: {e.get('msg')}{shown}")
    return 422, "invalid request: " + "; ".join(parts[:5]) + (f"; and {len(parts) - 5} more" if len(parts) > 5 else "")


def _inputs_key(*parts: object) -> bytes:
    """A request's values as a key: their JSON (by pydantic's serializer, in Rust), which
    tells 1, 1.0 and true apart as the request wrote them."""
    return to_json(parts)


def registered() -> tuple:
    """What the names of a ``POST /v1/decide`` body stand for now: the registered task
    factories and metric sets with their names (:attr:`hrcopt.core.registry.Registry.contents`,
    each hashed once). A cache keyed by the body's bytes holds this too, so an answer is never
    given again once a name stands for another object (``register_metric_set(...,
    replace=True)``, a scenario file read again)."""
    return TASKS.contents, METRIC_SETS.contents


class TaskCache:
    """:func:`hrcopt.tasks.get_task` of a name and parameters, the same object again for the
    same task factory and parameters (a bounded LRU of ``size``, one per service): building a
    task validates its parameters, which need not be done again for each decision. Keyed by
    the factory registered under the name now, not by the name."""

    def __init__(self, size: int = 256) -> None:
        self.cache = BoundedCache(size, lru=True)

    def __call__(self, name: str, parameters: dict):  # noqa: ANN204 - a Task
        factory = TASKS.get(name)
        if factory is None:
            return get_task(name, **parameters)  # raises, naming the tasks
        key = (factory, _inputs_key(sorted(parameters.items())))
        task = self.cache.get(key)
        if task is None:
            task = self.cache.put(key, get_task(name, **parameters))
        return task


class DecisionTable:
    """The decisions the service has made, by their inputs: (task object, metric-set object,
    humans' probabilities, state, given actions) -> the answer's JSON (a bounded LRU of
    ``size``). d_{M,S} is a pure function of these inputs (Eq. 6), so a request whose body is
    new but whose inputs were decided before (another spacing or key order, a controller
    repeating its setting) is validated in full, then answered from here. The task and the
    metric set are the objects the body's names stand for now (a set registered again under
    its name is another key). Errors are never kept: they are raised and explained each time."""

    def __init__(self, size: int = 4096) -> None:
        self.cache = BoundedCache(size, lru=True)

    @staticmethod
    def key(body: DecideIn, task: object, metrics: MetricSet) -> tuple:
        """The decision's inputs: the task and metric set, and the rest of ``body``'s values,
        1, 1.0 and true told apart."""
        return task, metrics, _inputs_key(body.given, body.humans, body.state)

    def get(self, key: tuple) -> bytes | None:
        return self.cache.get(key)

    def put(self, key: tuple, answer: bytes) -> bytes:
        return self.cache.put(key, answer)


class _Unauthorized(HrcoptError):
    pass


def exact_name(name: str | None, task: object = None) -> str | None:
    """``name`` if it is a metric set's name as written (the API's names are case-sensitive:
    ``c2`` is not ``C2``), else UnknownNameError listing them."""
    if name is not None and name not in metric_set_names(task):
        raise UnknownNameError(f"unknown metric set {name!r} (names are case-sensitive); expected one of "
                               f"{', '.join(metric_set_names(task))}")
    return name


class Receipts:
    """The time a move was received, handed to the page when the move could not be recorded
    (503: the database busy) so that its retry keeps it: the server is the clock, and a
    database outage does not change what the participant did. A receipt is the stamp and an
    HMAC (SHA-256, keyed by a secret of the server's processes) of the session, the turn, the
    move and the stamp: it cannot be made for another move nor moved in time."""

    def __init__(self, secret: bytes) -> None:
        self.key = hashlib.sha256(b"hrcopt move receipts\0" + secret).digest()

    def _mac(self, session_id: str, body: TurnIn, stamp: str) -> str:
        move = to_json([session_id, body.turn, body.cube, body.slot, body.action, body.pass_, body.timeout, stamp])
        return hmac.new(self.key, move, hashlib.sha256).hexdigest()

    def make(self, session_id: str, body: TurnIn, received_at: float) -> str:
        stamp = repr(received_at)
        return f"{stamp}:{self._mac(session_id, body, stamp)}"

    def received_at(self, session_id: str, body: TurnIn, now: float) -> float:
        """When the move of ``body`` was first received: its receipt's time, else ``now``."""
        if body.receipt is None:
            return now
        stamp, _, mac = body.receipt.partition(":")
        if not hmac.compare_digest(mac, self._mac(session_id, body, stamp)):
            raise InvalidMoveError("receipt does not belong to this move of this turn: send the receipt of a busy answer back "
                                   "with the same move, or no receipt")
        return min(float(stamp), now)


def _open_study(db: str | Path, puzzles: dict[str, Puzzle], process_lock: bool = False) -> Study:
    """The study of ``db``; a database that cannot be written (an archive) is opened read-only:
    the experimenter can read and download it, and every write says why it cannot be done.
    ``process_lock``: several processes of this server write it (:class:`StudyStore`)."""
    try:
        return Study(StudyStore(db, process_lock=process_lock), puzzles)
    except (StorageCorruptError, StorageBusyError):
        raise
    except StorageError:  # read-only, or a folder where SQLite cannot add its journal files
        if str(db) == ":memory:" or not Path(db).is_file():
            raise
        return Study(StudyStore(db, read_only=True), puzzles)


# -- the application ----------------------------------------------------------------------------
def create_app(db: str | Path, token: str | None = None, puzzles: dict[str, Puzzle] | None = None,
               robot_delay_s: float | None = 1.0, scenarios: Sequence[str | Path] = (),
               human_model=None, processes: int = 1,  # noqa: ANN001 - a PopulationModel or None
               allowed_hosts: Sequence[str] | None = None) -> FastAPI:
    """The service over the study database ``db``; ``token`` (16 characters or more) guards the
    experimenter API (a random one when None, in ``app.state.token``). Each of ``scenarios``
    (scenario files) is read, which registers its task: ``POST /v1/decide`` then serves it by
    name. ``human_model`` (a fitted population, :mod:`hrcopt.humans.population`) is the human
    that a request or a new participant does not give: its population's mean, for the metric
    sets that read the human's probabilities (C3's Eq. 15). ``processes``: how many processes
    of this server serve the same database (``hrcopt serve --workers``); above 1 their writers
    queue on one lock file (:class:`~hrcopt.study.storage.StudyStore`). ``allowed_hosts``: the
    names the Host header may give (``hrcopt serve`` on an address beyond loopback); None
    answers any."""
    from hrcopt.scenario import load_scenario
    from hrcopt.study.puzzles import load_puzzles

    #: the metric set of a task's participants when the experimenter names none: its file's
    default_metrics = {}
    #: the tasks served to participants (the experimenter page offers them beside the puzzles)
    served_tasks = []
    for path in scenarios:
        scenario = load_scenario(path)
        if scenario.multi_turn:
            default_metrics[scenario.name] = scenario.metrics
            served_tasks.append({"task": scenario.name, "description": scenario.description, "metrics": scenario.metrics,
                                 "metric_sets": list(metric_set_names(scenario))})
    if token is not None and token != token.strip():
        raise HrcoptError("the experimenter token has spaces or line breaks around it, which no request could send back; "
                          "give the token without them")
    if token is not None and len(token) < MIN_TOKEN_LENGTH:
        raise HrcoptError(f"the experimenter token must have at least {MIN_TOKEN_LENGTH} characters, got {len(token)}; "
                          "leave it out to get a random one")
    StudySettings(robot_delay_s=robot_delay_s)  # validate the default now
    study = _open_study(db, puzzles if puzzles is not None else load_puzzles(), processes > 1)
    store = study.store
    token = token or secrets.token_urlsafe(18)
    journal_mode = store.journal_mode

    # FastAPI's /docs and /redoc pages load their JavaScript from a CDN: nothing here downloads
    # at run time, so they are off; the OpenAPI description is served at /openapi.json.
    app = FastAPI(title="hrcopt study service", version="1", docs_url=None, redoc_url=None,
                  description="Real collaboration sessions (Sec. 5.3 of Hani Daniel Zakaria et al. 2021) and the robot's decision "
                              "d_{M,S} of the assembly task for a robot controller (POST /v1/decide). Every error is "
                              '{"detail": "<one sentence>"}.')
    app.state.study, app.state.store, app.state.token = study, store, token

    # a clean stop (SIGTERM, Ctrl-C): the study file alone holds every turn (a copy of
    # study.sqlite without its -wal is the whole study)
    app.router.add_event_handler("shutdown", store.checkpoint)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        status, message = _validation_message(exc)
        return _error(status, message)

    @app.exception_handler(HrcoptError)
    async def _hrcopt(request: Request, exc: HrcoptError) -> JSONResponse:
        if isinstance(exc, _Unauthorized):
            return _error(401, "experimenter token missing or wrong: send 'Authorization: Bearer <token>' (printed when the server started)",
                          {"WWW-Authenticate": "Bearer"})
        if isinstance(exc, StorageError):
            receipt = getattr(exc, "receipt", None)  # a move not recorded: its retry keeps the time it was received
            return JSONResponse({"detail": str(exc), **({} if receipt is None else {"receipt": receipt})}, status_code=503,
                                headers={"Retry-After": "1"} if isinstance(exc, StorageBusyError) else None)
        status = 404 if isinstance(exc, SessionNotFoundError) else 409 if isinstance(exc, SessionStateError) else 422
        return _error(status, str(exc))

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
        # Starlette answers it outside the middleware: the security headers are added here.
        answer = _error(500, f"internal error of the study service ({type(exc).__name__}); nothing was changed by this "
                             "request if it was a turn: retry, and tell the experimenter if it persists")
        answer.headers.update({k.decode(): v.decode() for k, v in SECURITY_HEADERS})
        return answer

    @app.exception_handler(sqlite3.Error)
    async def _database(request: Request, exc: sqlite3.Error) -> JSONResponse:
        return await _hrcopt(request, storage_error(exc, store.path))

    def experimenter(credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(BEARER)]) -> None:
        supplied = "" if credentials is None else credentials.credentials.strip()
        if not supplied or not secrets.compare_digest(supplied.encode(), token.encode()):
            raise _Unauthorized

    admin = [Depends(experimenter)]

    # pages
    @app.api_route("/", methods=["GET", "HEAD"], include_in_schema=False)
    def participant_page() -> FileResponse:
        return FileResponse(STATIC / "participant.html")

    @app.api_route("/experimenter", methods=["GET", "HEAD"], include_in_schema=False)
    def experimenter_page() -> FileResponse:
        return FileResponse(STATIC / "experimenter.html")

    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    @app.get("/healthz", tags=["service"], response_model=HealthOut,
             summary="Liveness, and whether the study database can record a turn now (answers within a second)")
    def healthz() -> dict:
        writable, reason = store.writable()
        return {"ok": True, "database": {"writable": writable, "reason": reason, "journal_mode": journal_mode}}

    app.add_api_route("/healthz", healthz, methods=["HEAD"], include_in_schema=False)

    # the robot's decision
    tasks = TaskCache()
    table = DecisionTable()

    def decision_document(body: DecideIn) -> bytes:
        """The answer of ``POST /v1/decide`` to a validated ``body``: d_{M,S} by
        :func:`hrcopt.tasks.decisions.decide` (the task object reused per name and parameters,
        :class:`TaskCache`), kept in the service's :class:`DecisionTable`."""
        task = tasks(body.task, body.parameters)
        metrics = get_metric_set(exact_name(body.metrics, task), task)
        key = DecisionTable.key(body, task, metrics)
        found = table.get(key)
        if found is None:
            found = table.put(key, decide_body(body, task, metrics))
        return found

    def decide_body(body: DecideIn, task, metrics: MetricSet) -> bytes:  # noqa: ANN001 - a Task
        humans = {name: ActionDistribution(p) for name, p in (body.humans or {}).items()}
        if human_model is not None and human_model.human not in humans and any(
                a.name == human_model.human and tuple(a.action_names) == human_model.actions for a in task.agents):
            humans[human_model.human] = ActionDistribution(human_model.probabilities)
        doc = decisions.decision_document(body.task, task, metrics, body.given, humans, body.state)
        infinite = sorted(f"{part} of {a}" for part in ("utilities", "quantities") for a, v in doc[part].items() if not math.isfinite(v))
        if infinite:  # JSON has no Infinity: the inputs are beyond what the model computes with
            raise InvalidGameError(f"the task's parameters and the metric set give {', '.join(infinite)} beyond a finite number "
                                   "(Eq. 12); give durations, weights and parameters of a realistic size")
        return to_json(doc)  # compact, as json.dumps with separators (",", ":") writes it, in a fifth of its time

    def fast_decision(raw: bytes) -> bytes | None:
        """The answer to a raw ``POST /v1/decide`` body that validates (the same strict model
        :class:`DecideIn`, from JSON) and decides without error; None sends the request through
        the API, which then explains what is wrong with its own status and message."""
        try:
            return decision_document(DecideIn.model_validate_json(raw))
        except Exception:  # noqa: BLE001 - whatever it is, the API's route raises it again and answers it
            return None

    app.add_middleware(DecisionCache, answer=fast_decision, inputs=registered)  # inside BodyLimit: the body it reads is already bounded and JSON
    app.add_middleware(BodyLimit, limit=MAX_BODY_BYTES)
    if allowed_hosts is not None:
        app.add_middleware(HostCheck, allowed=allowed_hosts)
    app.add_middleware(SecurityHeaders)  # outermost: every answer, cached ones too

    @app.post("/v1/decide", response_model=DecideOut, tags=["robot"], responses=_errors(*BODY),
              summary="The robot's action after the actions given (Eq. 6: PIEF + subgame-perfect Nash on Eq. 12 utilities), "
                      "in any registered task, under any metric set")
    async def v1_decide(body: DecideIn) -> Response:
        return Response(decision_document(body), media_type="application/json")

    # participant
    participant_errors = _errors(404, 503)
    receipts = app.state.receipts = Receipts(token.encode())

    async def received_now() -> float:
        """The study clock when the request arrived: run on the event loop as the request comes
        in, before it waits for a thread or for the database."""
        return study.clock()

    @app.get("/v1/me", tags=["participant"], response_model=MeOut, responses=participant_errors,
             summary="The participant's protocol and current session")
    def me(x_participant_key: ParticipantKey = None) -> dict:
        return participant_view(study.participant_for_key(x_participant_key))

    @app.get("/v1/sessions/{session_id}", tags=["participant"], response_model=SessionState, responses=participant_errors)
    def session_state(session_id: str, x_participant_key: ParticipantKey = None) -> dict:
        study.session_for(session_id, x_participant_key)
        return participant_view(study.state(session_id))

    @app.post("/v1/sessions/{session_id}/start", tags=["participant"], response_model=SessionState,
              responses=_errors(404, 409, 413, 415, 503),
              summary="Start the session, or resume it after a reload or a crash (the turn keeps its deadline)")
    def start(session_id: str, x_participant_key: ParticipantKey = None) -> dict:
        study.session_for(session_id, x_participant_key)
        return participant_view(study.start(session_id))

    @app.post("/v1/sessions/{session_id}/turns", tags=["participant"], response_model=TurnAnswer,
              responses=_errors(*BODY, 404, 409, 503),
              summary="Play one turn: the move (or a pass); the turn is committed before the robot's answer is returned")
    def turn(session_id: str, body: TurnIn, received: float = Depends(received_now),
             x_participant_key: ParticipantKey = None) -> dict:
        received_at = receipts.received_at(session_id, body, received)
        study.session_for(session_id, x_participant_key)
        if body.action is not None:
            if body.pass_ or body.cube is not None or body.slot is not None:
                raise InvalidMoveError("a task's move is its action alone: no cube, no slot, no pass")
        elif body.pass_ or body.timeout:
            if body.cube is not None or body.slot is not None:
                raise InvalidMoveError("a pass (or a timeout) names no cube and no slot")
        elif body.cube is None or body.slot is None:
            raise InvalidMoveError("a move needs a cube and a slot (a task's: its action); send {\"pass\": true} to pass")
        try:
            result = study.play_turn(session_id, body.cube, body.slot, timeout=body.timeout, client_duration_s=body.client_duration_s,
                                     expected_turn=body.turn, action=body.action, received_at=received_at)
        except StorageError as exc:
            exc.receipt = receipts.make(session_id, body, received_at)  # type: ignore[attr-defined]
            raise
        return participant_view({"turn": result.turn, "state": result.state, "replayed": result.replayed})

    # experimenter

    @app.get("/v1/admin/puzzles", tags=["experimenter"], dependencies=admin, responses=_errors(401))
    def puzzles_list() -> list[dict]:
        return [p.as_dict() for p in study.puzzles.values()]

    @app.get("/v1/admin/tasks", tags=["experimenter"], dependencies=admin, responses=_errors(401),
             summary="The scenario tasks served (hrcopt serve --scenario): name, description, default and known metric sets")
    def tasks_list() -> list[dict]:
        return served_tasks

    @app.post("/v1/admin/participants", tags=["experimenter"], dependencies=admin, status_code=201,
              responses=_errors(*BODY, 401, 503),
              summary="Create a pseudonymous participant and assign the protocol and the robot's case")
    def create_participant(body: ParticipantIn) -> dict:
        delay = robot_delay_s if body.robot_delay_s is None else body.robot_delay_s
        if body.task is not None:
            if body.puzzles is not None or body.i1 is not None or body.i2 is not None:
                raise InvalidGameError("a task's participant takes no puzzles and no i1/i2 (give humans: the robot's model of "
                                       "the humans)")
            humans = body.humans
            if humans is None and human_model is not None:
                humans = {human_model.human: dict(human_model.probabilities)}
            setting = TaskSetting(body.task, body.case or default_metrics.get(body.task, STUDY_SET), body.parameters, humans,
                                  body.timeout_action)
            exact_name(body.case, setting.play.task)
            return study.create_participant(StudySettings(setting, body.turn_limit_s, delay), seed=body.seed,
                                            sessions=body.sessions)
        if body.humans is not None or body.sessions is not None or body.parameters or body.timeout_action is not None:
            raise InvalidGameError("humans, sessions, parameters and timeout_action are a task's; the puzzle takes i1 and i2")
        case = exact_name(body.case) or STUDY_SET
        i1, i2 = body.i1, body.i2
        if (i1 is not None or i2 is not None) and not get_metric_set(case).quantities:
            raise InvalidGameError(f"i1 and i2 are the human model of a robot that reads it (C3, Eq. 15); case {case} reads "
                                   "none: leave them out")
        if i1 is None and i2 is None and human_model is not None and human_model.actions == ("g", "w", "b") \
                and get_metric_set(case).quantities:
            mean = human_model.behaviour().probabilities
            i1, i2 = mean["g"], mean["w"]
        setting = RobotSetting.build(case, body.human_times, body.robot_times, i1, i2)
        return study.create_participant(StudySettings(setting, body.turn_limit_s, delay), body.puzzles, body.seed)

    @app.get("/v1/admin/participants", tags=["experimenter"], dependencies=admin, responses=_errors(401, 422, 503),
             summary="The participants with their sessions, oldest first (paged: X-Total-Count gives the number)")
    def participants(response: Response, limit: Limit = 100, offset: Offset = 0) -> list[dict]:
        rows = store.participants()
        response.headers["X-Total-Count"] = str(len(rows))
        return [study.participant(p["id"]) for p in rows[offset:offset + limit]]

    @app.get("/v1/admin/sessions", tags=["experimenter"], dependencies=admin, responses=_errors(401, 422, 503),
             summary="Every session, oldest first (paged: X-Total-Count gives the number)")
    def sessions(response: Response, limit: Limit = 100, offset: Offset = 0) -> list[dict]:
        rows = store.sessions()
        response.headers["X-Total-Count"] = str(len(rows))
        return [study.session_summary(s) for s in rows[offset:offset + limit]]

    @app.get("/v1/admin/sessions/{session_id}", tags=["experimenter"], dependencies=admin, responses=_errors(401, 404, 503))
    def session_detail(session_id: str) -> dict:
        state = study.state(session_id)
        play = Study.play_of(study.session_row(session_id))
        if hasattr(play, "puzzle"):
            state["puzzle"] = play.puzzle.as_dict()  # with its solution
        return state

    @app.get("/v1/admin/report", tags=["experimenter"], dependencies=admin, responses=_errors(401, 503),
             summary="Table 3 totals per finished session and Figure 5 per puzzle (measured against deduced)")
    def report() -> dict:
        from hrcopt.report.study import figure5_rows, session_rows

        comparisons = compare_study(store)
        return {"sessions": session_rows(comparisons), "figure5": figure5_rows(puzzle_times(comparisons))}

    @app.get("/v1/admin/export/{name}", tags=["experimenter"], dependencies=admin, responses=_errors(401, 404, 422, 503),
             summary="Download a table (participants, sessions, puzzles, turns) as .csv or .parquet",
             response_class=Response)
    def export(name: str, access_keys: AccessKeys = "false") -> Response:
        table, _, fmt = name.partition(".")
        if table not in TABLES or fmt not in ("csv", "parquet"):
            return _error(404, f"unknown export {_shown(name)}; expected <table>.csv or <table>.parquet with table one of {', '.join(TABLES)}")
        frame = table_frame(store, table, include_access_keys=access_keys == "true")
        if fmt == "csv":
            body, media = frame.to_csv(index=False).encode(), "text/csv"
        else:
            buf = io.BytesIO()
            frame.to_parquet(buf, index=False)
            body, media = buf.getvalue(), "application/vnd.apache.parquet"
        return Response(body, media_type=media, headers={"Content-Disposition": f'attachment; filename="{name}"'})

    app.openapi = lambda: _openapi(app)  # type: ignore[method-assign]
    return app


def _openapi(app: FastAPI) -> dict:
    """The OpenAPI description, true to the service: errors are ``{"detail": "..."}`` (FastAPI's
    own validation-error shapes are never sent, so they are not described), and the export's
    answer is a file."""
    if app.openapi_schema is None:
        spec = get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes)
        for path in spec["paths"].values():
            for operation in path.values():
                responses = operation.get("responses", {})
                if responses.get("422", {}).get("description") == "Validation Error":
                    del responses["422"]  # FastAPI's default: where no parameter can be invalid
                for status, answer in responses.items():
                    if status.startswith(("4", "5")):
                        answer["content"] = {"application/json": {"schema": {"$ref": "#/components/schemas/ErrorOut"}}}
        schemas = spec.get("components", {}).get("schemas", {})
        for unused in ("HTTPValidationError", "ValidationError"):
            schemas.pop(unused, None)
        export = spec["paths"]["/v1/admin/export/{name}"]["get"]["responses"]["200"]
        export["content"] = {"text/csv": {"schema": {"type": "string"}},
                             "application/vnd.apache.parquet": {"schema": {"type": "string", "format": "binary"}}}
        app.openapi_schema = spec
    return app.openapi_schema
