"""Schemathesis fuzzes every operation of the OpenAPI description: no answer is a 5xx.

Operation by operation, and in scenarios that follow the OpenAPI links from ``POST /api/runs``
to the run it made (status, data, scene, downloads, cancel, delete), so real run ids are used.
"""

from __future__ import annotations

import tempfile
import time
from collections import Counter

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error

from robi.bicycle import load
from robi.interfaces.web.app import LOOPBACK_HOSTS, create_app
from robi.models import kinds

# the whole file (its cases are built at collection, 20 s): `make check` leaves it out
pytestmark = pytest.mark.slow

# schemathesis calls the app as http://testserver
app = create_app(tempfile.mkdtemp(prefix="robi-fuzz-"),
                 allowed_hosts=(*LOOPBACK_HOSTS, "testserver"))
schema = schemathesis.openapi.from_asgi("/openapi.json", app)


@schema.parametrize()
@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_server_errors(case):
    case.call_and_validate(checks=[not_a_server_error])


THESIS = load("thesis-2006").model_dump(mode="json", exclude_none=True)


def test_no_server_errors_in_scenarios_on_real_runs():
    reached: Counter = Counter()
    errors: list[str] = []
    calls: list[str] = []  # what was asked and answered, for the message of a failure

    class Scenarios(schema.as_state_machine()):
        def before_call(self, case):
            # a valid bicycle (random ones are almost never valid), short runs, the rest random
            if case.operation.label == "POST /api/runs" and isinstance(case.body, dict):
                case.body["bicycle"] = THESIS
                # a model and name it takes: random text there made most runs 422, so the
                # scenarios reached few real run ids and how many hung on timing
                if case.body.get("model") not in kinds():
                    case.body["model"] = "robi"
                if not (isinstance(case.body.get("name"), str) and case.body["name"].isprintable()):
                    case.body.pop("name", None)
                solver = case.body.get("solver")
                if isinstance(solver, dict):
                    solver["t_end"] = min(float(solver.get("t_end", 1) or 1), 1.0)
            run_id = (case.path_parameters or {}).get("run_id")
            if run_id and case.method == "GET":  # ask for results once there are some
                end = time.monotonic() + 10
                while app.state.jobs.progress(run_id) is not None and time.monotonic() < end:
                    time.sleep(0.005)

        def validate_response(self, response, case, additional_checks=None, **kwargs):
            if response.status_code >= 500:
                errors.append(f"{case.operation.label} -> {response.status_code}: "
                              f"{response.text[:300]}")
            if "{run_id}" in case.operation.path and case.path_parameters and \
                    response.status_code < 400:
                reached[case.operation.label] += 1
            calls.append(f"{case.operation.label} -> {response.status_code} "
                         f"{response.content[:60]!r}")

    Scenarios.run(settings=settings(max_examples=40, stateful_step_count=6, deadline=None,
                                    derandomize=True, suppress_health_check=list(HealthCheck)))
    assert errors == []
    # the scenarios used real run ids: operations on them were answered (not 404); 42 over six
    # operations here, alone and beside three busy processes (with random models and names
    # the count went from 4 to 21 with the machine's load)
    assert sum(reached.values()) >= 10 and len(reached) >= 3, (reached, "\n".join(calls))
