"""Schemathesis fuzzes every operation of the OpenAPI description: no answer is a 5xx."""

from __future__ import annotations

import tempfile

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error

from robi.interfaces.web.app import LOOPBACK_HOSTS, create_app

# schemathesis calls the app as http://testserver
app = create_app(tempfile.mkdtemp(prefix="robi-fuzz-"), allowed_hosts=(*LOOPBACK_HOSTS, "testserver"))
schema = schemathesis.openapi.from_asgi("/openapi.json", app)


@schema.parametrize()
@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_server_errors(case):
    case.call_and_validate(checks=[not_a_server_error])
