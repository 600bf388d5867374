"""A schema-based fuzz run of the whole API (schemathesis, from the service's own OpenAPI
description, in-process, the handover example's task served too): valid and invalid requests
to every operation, as generated and again against a real participant's active session. No answer may be a 5xx, and every status, content
type, header and body must be the one the description gives. Seeded and bounded; the long run
is marked slow."""

from __future__ import annotations

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis import checks

from hrcopt.service import create_app
from tests.service.conftest import ADMIN, TOKEN

CHECKS = [checks.not_a_server_error, checks.status_code_conformance, checks.content_type_conformance,
          checks.response_schema_conformance, checks.response_headers_conformance]


def _service():
    """The app over a fresh database (removed at exit) with one participant whose first
    session is active. Built when the module is collected: schemathesis needs the schema then
    (its lazy fixture loader does not run under this pytest)."""
    import atexit
    import shutil
    import tempfile
    from pathlib import Path

    from fastapi.testclient import TestClient

    folder = Path(tempfile.mkdtemp(prefix="hrcopt-fuzz-"))
    atexit.register(shutil.rmtree, folder, True)
    examples = Path(__file__).resolve().parents[2] / "docs" / "examples"
    app = create_app(folder / "study.sqlite", TOKEN, robot_delay_s=0.0, scenarios=[examples / "handover.toml"])
    client = TestClient(app)
    p = client.post("/v1/admin/participants", json={"puzzles": ["puzzle-5", "puzzle-2"]}, headers=ADMIN).json()
    real = {"key": p["access_key"], "session": p["sessions"][0]["id"]}
    client.post(f"/v1/sessions/{real['session']}/start", headers={"X-Participant-Key": real["key"]})
    return app, real


APP, REAL = _service()
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)


def call_everywhere(case) -> None:  # noqa: ANN001 - a schemathesis Case
    case.call_and_validate(headers=ADMIN, checks=CHECKS)
    if "session_id" in (case.path_parameters or {}) or case.path == "/v1/me":
        if case.path_parameters:
            case.path_parameters["session_id"] = REAL["session"]
        case.call_and_validate(headers={**ADMIN, "X-Participant-Key": REAL["key"]}, checks=CHECKS)


FAST = settings(max_examples=8, derandomize=True, deadline=None, database=None, suppress_health_check=list(HealthCheck))
LONG = settings(max_examples=400, derandomize=True, deadline=None, database=None, suppress_health_check=list(HealthCheck))


@schema.parametrize()
@FAST
def test_the_api_keeps_to_its_description(case):
    call_everywhere(case)


@pytest.mark.slow
@schema.parametrize()
@LONG
def test_the_api_keeps_to_its_description_long_run(case):
    call_everywhere(case)
