"""The front end's types are the API's: every interface of web/src/api.ts marked "(OpenAPI:
Name)" has the fields of that schema of /openapi.json, optional where the schema does not
require them; every answer a route declares has such an interface; and the routes that write
their JSON themselves (a run's data, its 3D motion) send what their schema says."""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from robi.interfaces.web.answers import RunData, Scene
from robi.interfaces.web.app import create_app

API_TS = Path(__file__).parents[2] / "web" / "src" / "api.ts"


def _fields(body: str) -> dict[str, bool]:
    """The top-level fields of a TypeScript object type's body: name → optional."""
    out, depth, part, quote = {}, 0, "", ""
    for ch in body + ";":
        if quote:  # inside a string literal ("<f8"): no brackets
            quote = "" if ch == quote else quote
        elif ch in "\"'`":
            quote = ch
        elif ch in "{[(<":
            depth += 1
        elif ch in "}])>" and not part.endswith("="):  # "=>" is no bracket
            depth -= 1
        if ch in ";\n" and depth == 0 and not quote:
            m = re.match(r"\s*(\w+)(\?)?\s*:", part)
            if m:
                out[m.group(1)] = bool(m.group(2))
            part = ""
        else:
            part += ch
    return out


def _interfaces(text: str) -> dict[str, tuple[str, dict[str, bool]]]:
    """Each marked interface: schema name → (its name, its fields)."""
    out = {}
    for m in re.finditer(r"/\*\*((?:(?!\*/).)*)\*/\s*export interface (\w+) \{", text, re.S):
        tag = re.search(r"\(OpenAPI:[\s*]*(\w+)\)", m.group(1))
        if not tag:
            continue
        start, depth = m.end(), 1
        for k in range(start, len(text)):
            depth += {"{": 1, "}": -1}.get(text[k], 0)
            if depth == 0:
                out[tag.group(1)] = (m.group(2), _fields(text[start:k]))
                break
    return out


def test_the_field_parser_reads_nested_types():
    assert _fields(" a: number; b?: { c: string; d: number[] }[]; e: (x: number) => string ") == {
        "a": False, "b": True, "e": False}
    assert _fields(' dtype: "<f8"; shape: number[]; base64: string ') == {
        "dtype": False, "shape": False, "base64": False}
    assert _fields("\n  kind: string; title: string;\n  start: { name: string };\n") == {
        "kind": False, "title": False, "start": False}


@pytest.fixture(scope="module")
def openapi(tmp_path_factory) -> dict:
    return create_app(tmp_path_factory.mktemp("data")).openapi()


def test_every_marked_interface_is_its_schema(openapi):
    marked = _interfaces(API_TS.read_text(encoding="utf-8"))
    assert len(marked) >= 12, sorted(marked)
    schemas = openapi["components"]["schemas"]
    for name, (ts_name, fields) in marked.items():
        assert name in schemas, f"{ts_name}: no schema {name} in /openapi.json"
        props, required = schemas[name]["properties"], set(schemas[name].get("required", ()))
        assert set(fields) == set(props), (ts_name, sorted(set(fields) ^ set(props)))
        for field, optional in fields.items():
            assert optional == (field not in required), (
                f"{ts_name}.{field}: {'optional' if optional else 'required'} in api.ts, "
                f"{'required' if field in required else 'optional'} in the schema")


def test_every_declared_answer_has_a_type_in_the_front_end(openapi):
    marked = _interfaces(API_TS.read_text(encoding="utf-8"))
    answered = set()
    for ops in openapi["paths"].values():
        for op in ops.values():
            for content in op.get("responses", {}).get("200", {}).get("content", {}).values():
                schema = content.get("schema", {})
                ref = schema.get("$ref") or schema.get("items", {}).get("$ref")
                if ref:
                    answered.add(ref.rsplit("/", 1)[1])
    assert {"ModelInfo", "Properties", "RunRow", "Stability", "Design", "RunData",
            "Scene"} <= answered
    assert answered <= set(marked), sorted(answered - set(marked))


def test_a_runs_data_and_scene_are_what_their_schemas_say(tmp_path):
    with TestClient(create_app(tmp_path), base_url="http://127.0.0.1") as c:
        bicycle = c.get("/api/presets/thesis-2006").json()
        run_id = c.post("/api/runs", json={"bicycle": bicycle, "solver": {"t_end": 0.5}}
                        ).json()["id"]
        end = time.monotonic() + 120
        while c.get(f"/api/runs/{run_id}", params={"wait": 0.5}).json()["status"] in (
                "queued", "running"):
            assert time.monotonic() < end
        for encoding in ("json", "base64"):
            data = c.get(f"/api/runs/{run_id}/data", params={"encoding": encoding}).json()
            assert set(data) == set(RunData.model_fields)
            RunData.model_validate(data)
        scene = c.get(f"/api/runs/{run_id}/scene", params={"max_frames": 5}).json()
        assert set(scene) == set(Scene.model_fields)
        Scene.model_validate(scene)
