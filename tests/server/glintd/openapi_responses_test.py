#!/usr/bin/env python3
"""Real glintd answers held to proto/openapi.json.

Starts glintd (simulated camera, demo scene), drives one session through its life
(create, capture and upload photos, a light override, the fit's reads, the chrome sphere,
an alignment from picked pairs, the camera, auth, errors) and validates every JSON
answer against the schema that openapi.json gives for its route, status and content
type, with a JSON-Schema validator (python3-jsonschema). An answer whose status the
document does not list for its route fails too, and so does a key the schema does not
name. Before any of that, the validator is
shown to reject mutated copies of answers (a missing required key, a wrong type, an
unknown enum value), so the test cannot pass by validating nothing.

  openapi_responses_test.py --glintd build/server/glintd --openapi proto/openapi.json --scene tests/web/scene.json
"""
import argparse
import copy
import http.client
import json
import os
import re
import subprocess
import sys
import tempfile
import time

import jsonschema

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "scripts"))
from glintd_process import start_glintd  # noqa: E402

OPERATOR = "openapi-test-operator-0123456789"
ADMIN = "openapi-test-admin-0123456789abc"
VIEWER = "openapi-test-viewer-0123456789ab"


# --- OpenAPI 3.0 schemas as JSON Schema (2020-12) -------------------------------

def to_json_schema(node):
    """OpenAPI 3.0's schema dialect to JSON Schema: nullable -> a union with null,
    component references -> $defs. An object schema that lists its properties and says
    nothing of others is closed (additionalProperties: false): a key the document does
    not name is a mismatch, not a pass."""
    if isinstance(node, list):
        return [to_json_schema(x) for x in node]
    if not isinstance(node, dict):
        return node
    out = {}
    for k, v in node.items():
        if k == "$ref":
            out[k] = v.replace("#/components/schemas/", "#/$defs/")
        elif k in ("properties", "$defs", "patternProperties"):
            out[k] = {name: to_json_schema(s) for name, s in v.items()}
        elif k in ("nullable", "example", "readOnly", "writeOnly", "xml", "externalDocs", "discriminator"):
            continue
        else:
            out[k] = to_json_schema(v)
    if "properties" in out and "additionalProperties" not in out:
        out["additionalProperties"] = False
    if node.get("nullable"):
        return {"anyOf": [out, {"type": "null"}]}
    return out


class Spec:
    def __init__(self, path):
        self.doc = json.load(open(path))
        self.defs = {name: to_json_schema(s) for name, s in self.doc["components"]["schemas"].items()}
        self.routes = []  # (method, regex, template)
        for template, item in self.doc["paths"].items():
            pattern = "^" + re.sub(r"\\\{[a-z_]+\\\}", "[^/]+", re.escape(template)) + "$"
            for method in item:
                if method != "parameters":
                    self.routes.append((method.upper(), re.compile(pattern), template))

    def route(self, method, path):
        path = path.split("?")[0]
        for m, rx, template in self.routes:
            if m == method and rx.match(path):
                return template
        return None

    def schema(self, method, template, status, ctype):
        """The JSON Schema of an answer; raises KeyError naming what the document lacks."""
        op = self.doc["paths"][template][method.lower()]
        responses = op.get("responses", {})
        r = responses.get(str(status)) or responses.get("default")
        if r is None:
            raise KeyError(f"{method} {template}: status {status} is not documented ({sorted(responses)})")
        if "$ref" in r:
            r = self.doc["components"]["responses"][r["$ref"].split("/")[-1]]
        content = r.get("content", {})
        if ctype not in content:
            raise KeyError(f"{method} {template} {status}: content type {ctype} is not documented ({sorted(content)})")
        s = to_json_schema(content[ctype].get("schema", {}))
        return dict(s, **{"$defs": self.defs})


def errors_of(schema, body):
    v = jsonschema.Draft202012Validator(schema)
    return [f"{'/'.join(str(p) for p in e.absolute_path) or '(root)'}: {e.message[:300]}"
            for e in sorted(v.iter_errors(body), key=lambda e: list(map(str, e.absolute_path)))]


# --- glintd -----------------------------------------------------------------------

class Daemon:
    def __init__(self, binary, data_dir, scene, log):
        tokens = f"operator:{OPERATOR}:test,admin:{ADMIN}:test,viewer:{VIEWER}:test"
        self.proc, self.port = start_glintd(
            [binary, "--bind", "127.0.0.1", "--port", "0", "--data-dir", data_dir, "--demo-scene", scene,
             "--camera", "sim", "--planner-candidates", "16", "--min-free-mb", "0", "--tokens", tokens,
             "--no-background-converge"], log)

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


class Client:
    def __init__(self, port, spec):
        self.port = port
        self.spec = spec
        self.checked = []    # (method, template, status)
        self.failures = []

    def call(self, method, path, body=None, token=OPERATOR, ctype=None, expect=None):
        """Sends a request, validates a JSON answer against its schema; returns (status, parsed or raw)."""
        headers = {}
        if token:
            headers["Authorization"] = f"Bearer {token}"
        if body is not None and not isinstance(body, (bytes, str)):
            body = json.dumps(body)
            ctype = ctype or "application/json"
        if ctype:
            headers["Content-Type"] = ctype
        c = http.client.HTTPConnection("127.0.0.1", self.port, timeout=180)
        try:
            c.request(method, path, body=body, headers=headers)
            r = c.getresponse()
            raw = r.read()
            status, rtype = r.status, (r.getheader("Content-Type") or "").split(";")[0].strip()
        finally:
            c.close()
        what = f"{method} {path} -> {status}"
        if expect is not None and status != expect:
            self.failures.append(f"{what}: expected status {expect}: {raw[:300]!r}")
        template = self.spec.route(method, path)
        if template is None:
            self.failures.append(f"{what}: no route in openapi.json")
            return status, raw
        parsed = raw
        if rtype == "application/json":
            try:
                parsed = json.loads(raw)
            except ValueError as e:
                self.failures.append(f"{what}: not JSON: {e}")
                return status, raw
        try:
            schema = self.spec.schema(method, template, status, rtype)
        except KeyError as e:
            self.failures.append(f"{what}: {e.args[0]}")
            return status, parsed
        if rtype == "application/json":
            for e in errors_of(schema, parsed):
                self.failures.append(f"{what} ({template}): {e}")
        self.checked.append((method, template, status))
        return status, parsed


# --- the validator rejects mutated answers -----------------------------------------

def mutation_check(spec, session, health):
    """The schemas are not vacuous: real answers pass, mutated ones fail."""
    problems = []
    s_schema = spec.schema("GET", "/api/v1/sessions/{id}", 200, "application/json")
    h_schema = spec.schema("GET", "/api/v1/health", 200, "application/json")
    e_schema = spec.schema("GET", "/api/v1/sessions/{id}", 404, "application/json")
    if errors_of(s_schema, session):
        problems.append("the real session answer does not validate")
    mutants = []
    m = copy.deepcopy(session); m["num_photos"] = "three"; mutants.append(("session num_photos as a string", s_schema, m))
    m = copy.deepcopy(session); m["state"] = "sleeping"; mutants.append(("session state not in the enum", s_schema, m))
    m = copy.deepcopy(session); m["fit"]["version"] = -0.5; mutants.append(("session fit.version a fraction", s_schema, m))
    m = copy.deepcopy(health); del m["status"]; mutants.append(("health without status", h_schema, m))
    m = copy.deepcopy(session); m["colour"] = "red"; mutants.append(("session with an undocumented key", s_schema, m))
    mutants.append(("an error without its code", e_schema, {"error": {"message": "x"}}))
    for name, schema, body in mutants:
        if not errors_of(schema, body):
            problems.append(f"a mutated answer validates: {name}")
    return problems


# --- one session ----------------------------------------------------------------------

def drive(c, spec):
    S = "/api/v1/sessions/oa"
    c.call("GET", "/api/v1/health", token=None, expect=200)
    c.call("GET", "/api/v1/openapi.json", token=None, expect=200)
    c.call("GET", "/api/v1/auth", token=None, expect=200)
    c.call("GET", "/api/v1/auth", token=OPERATOR, expect=200)
    c.call("GET", "/api/v1/auth", token="not-a-configured-token-0123", expect=401)
    c.call("GET", "/metrics", token=VIEWER, expect=200)
    c.call("GET", "/api/v1/sessions", expect=200)
    c.call("POST", "/api/v1/sessions", {"source": "demo", "id": "oa", "name": "schema check"}, expect=201)
    c.call("POST", "/api/v1/sessions", {"source": "demo", "id": "oa"}, expect=409)
    c.call("POST", "/api/v1/sessions", {"source": "demo", "colour": "red"}, expect=400)
    c.call("POST", "/api/v1/sessions", {"source": "demo"}, token=None, expect=401)
    c.call("POST", "/api/v1/sessions", {"source": "demo"}, token=VIEWER, expect=403)
    c.call("GET", S, expect=200)
    c.call("GET", "/api/v1/sessions/nosuch", expect=404)
    c.call("GET", "/api/v1/sessions/..bad", expect=400)
    st, cam = c.call("GET", S + "/camera", expect=200)
    c.call("PUT", S + "/camera", cam, expect=409)  # a demo session fits at once: its camera is fixed
    c.call("PUT", S + "/camera", {"width": -1}, expect=400)
    c.call("GET", S + "/coverage")  # 200 (the demo session fits at once) or 409 before its first snapshot
    for i, d in enumerate([[0.3, 0.2, 1.0], [-0.4, 0.1, 1.0], [0.1, -0.5, 1.0], [0.5, 0.5, 1.0]]):
        c.call("POST", S + "/capture?wait=fit", {"light_dir_rti": d}, expect=201)
    c.call("POST", S + "/capture", {"light_dir_rti": [0, 0, -1]}, expect=400)
    # Exposure bracketing: a session with hdr always, a bracketed capture and its photo.
    H = "/api/v1/sessions/oa-hdr"
    c.call("POST", "/api/v1/sessions", {"source": "demo", "id": "oa-hdr", "hdr": {"policy": "always", "stops": 1}},
           expect=201)
    c.call("POST", "/api/v1/sessions", {"source": "demo", "hdr": {"policy": "sometimes"}}, expect=400)
    c.call("POST", H + "/capture?wait=fit", {"light_dir_rti": [0.3, 0.2, 1.0]}, expect=201)
    c.call("GET", H + "/photos/0", expect=200)
    st, png = c.call("GET", S + "/photos/0/image?format=png", expect=200)
    c.call("POST", S + "/photos?light=0.2,0.6,1&wait=fit", png, ctype="image/png", expect=201)
    c.call("POST", S + "/photos?light=0.2,0.6,1", b"not an image at all", ctype="image/png", expect=415)
    c.call("POST", S + "/photos?light=0.2,0.6,1", b"", ctype="image/png", expect=400)
    c.call("GET", S + "/photos", expect=200)
    c.call("GET", S + "/photos/1", expect=200)
    c.call("GET", S + "/photos/999", expect=404)
    c.call("PUT", S + "/photos/1/light?wait=fit", {"light_dir_rti": [-0.35, 0.15, 1.0]}, expect=200)
    c.call("PUT", S + "/photos/1/light", {"light_dir_rti": [0, 0, 0]}, expect=400)
    c.call("GET", S + "/lights", expect=200)
    c.call("GET", S + "/coverage", expect=200)
    c.call("GET", S + "/coverage/vertices", expect=200)
    c.call("GET", S + "/coverage.png?kind=nonsense", expect=400)
    for kind in ("class", "uncertainty"):  # twice each: built once per snapshot, then shared
        for _ in range(2):
            st, png = c.call("GET", S + f"/coverage.png?kind={kind}", expect=200)
            if st == 200 and not png.startswith(b"\x89PNG"):
                c.failures.append(f"GET coverage.png?kind={kind}: not a PNG")
    c.call("GET", "/api/v1/sessions", expect=200)  # the session answers, with photos and a fit
    c.call("GET", S + "/suggestions", expect=200)
    c.call("GET", S + "/model.json", expect=200)
    c.call("GET", S + "/relight.png", expect=400)
    c.call("POST", S + "/events/ticket", expect=201)
    c.call("GET", S + "/sphere", expect=404)
    c.call("PUT", S + "/sphere", {"circle": {"center_px": [1, 2, 3], "radius_px": 5}}, expect=400)
    c.call("GET", S + "/align", expect=200)
    c.call("POST", S + "/align/adopt", {}, expect=404)
    # An alignment from pairs the daemon picks itself: mesh vertices under pixels of its view.
    w, h = cam["width"], cam["height"]
    pairs = []
    for fx, fy in [(0.5, 0.5), (0.42, 0.42), (0.58, 0.42), (0.42, 0.58), (0.58, 0.58), (0.5, 0.38), (0.38, 0.5)]:
        st, pick = c.call("GET", S + f"/align/pick?x={fx * w:.1f}&y={fy * h:.1f}", expect=200)
        if st == 200 and pick.get("vertex") is not None:
            pairs.append({"vertex": pick["vertex"], "pixel": pick["pixel"]})
    c.call("GET", S + f"/align/pick?x={10 * w}&y=1", expect=400)
    c.call("POST", S + "/align", {"pairs": pairs[:2], "photo": 0}, expect=400)
    st, started = c.call("POST", S + "/align", {"pairs": pairs, "photo": 0, "refine": "none"}, expect=202)
    deadline = time.time() + 120
    while time.time() < deadline:
        st, a = c.call("GET", S + "/align", expect=200)
        if st != 200 or not a.get("align") or a["align"].get("state") in ("done", "failed", "cancelled"):
            break
        time.sleep(0.2)
    c.call("POST", S + "/align/adopt?wait=fit", {}, expect=200)
    c.call("GET", S, expect=200)
    c.call("GET", "/api/v1/camera", expect=200)
    c.call("PUT", "/api/v1/camera/settings", {"exposure_us": 12000}, token=ADMIN, expect=200)
    c.call("PUT", "/api/v1/camera/settings", {"exposure_us": 12000}, token=OPERATOR, expect=403)
    c.call("PUT", "/api/v1/camera/settings", {"exposure_us": -3}, token=ADMIN, expect=400)
    c.call("DELETE", S + "/photos/2?wait=fit", expect=200)
    c.call("DELETE", S + "/photos/2", expect=404)
    drive_dome(c)
    st, session = c.call("GET", S, expect=200)
    st, health = c.call("GET", "/api/v1/health", token=None, expect=200)
    c.call("DELETE", S, token=ADMIN, expect=200)
    c.call("GET", S, expect=404)
    return session, health


def drive_dome(c):
    """A session on a fixed dome: the dome's routes, captures and uploads by lamp number,
    suggestions naming lamps, bad lamp numbers."""
    D = "/api/v1/sessions/od"
    dirs = [{"x": 0, "y": 0, "z": 1}, {"x": 0.6, "y": 0, "z": 0.8}, {"x": 0, "y": 0.6, "z": 0.8},
            {"x": -0.6, "y": 0, "z": 0.8}, {"x": 0, "y": -0.6, "z": 0.8}, {"x": 0.5, "y": 0.5, "z": 0.7071}]
    dome = {"label": "schema dome", "lightConfiguration": "directional", "directions": dirs,
            "ledAdjust": [{"r": 1, "g": 1.1, "b": 0.9}] * len(dirs)}
    c.call("POST", "/api/v1/sessions", {"source": "demo", "id": "od", "dome": {"dome": dome}}, expect=201)
    c.call("GET", D + "/dome", expect=200)
    c.call("PUT", D + "/dome", {"dome": dome, "origin_world": [0, 0, 0]}, expect=200)
    c.call("PUT", D + "/dome", {"dome": {"directions": []}}, expect=400)
    c.call("GET", "/api/v1/sessions/oa/dome", expect=404)
    c.call("POST", "/api/v1/sessions/oa/capture", {"lamp": 1}, expect=400)
    for lamp in (2, 5):
        c.call("POST", D + "/capture?wait=fit", {"lamp": lamp}, expect=201)
    c.call("POST", D + "/capture", {"lamp": 7}, expect=400)
    c.call("POST", D + "/capture", {"lamp": 1.5}, expect=400)
    st, png = c.call("GET", D + "/photos/0/image?format=png", expect=200)
    c.call("POST", D + "/photos?lamp=3&wait=fit", png, ctype="image/png", expect=201)
    c.call("POST", D + "/photos?lamp=0", png, ctype="image/png", expect=400)
    c.call("PUT", D + "/dome", {"dome": dome}, expect=409)
    c.call("GET", D + "/hdr", expect=200)
    c.call("PUT", D + "/hdr", {"policy": "always", "stops": 1}, expect=200)
    c.call("PUT", D + "/hdr", {"policy": "sometimes"}, expect=400)
    c.call("GET", "/api/v1/sessions/nope/hdr", expect=404)
    c.call("POST", D + "/capture?wait=fit", {"lamp": 4}, expect=201)
    c.call("GET", D, expect=200)
    c.call("GET", D + "/photos/0", expect=200)
    c.call("GET", D + "/lights", expect=200)
    st, plan = c.call("GET", D + "/suggestions", expect=200)
    if st == 200 and any("lamp" not in sg for sg in plan.get("suggestions", [])):
        c.failures.append("GET .../suggestions on a dome session: a suggestion without its lamp")
    c.call("DELETE", D, token=ADMIN, expect=200)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--glintd", required=True)
    ap.add_argument("--openapi", required=True)
    ap.add_argument("--scene", required=True)
    a = ap.parse_args()
    spec = Spec(a.openapi)
    work = tempfile.mkdtemp(prefix="glint-openapi-test-")
    log = open(os.path.join(work, "glintd.log"), "w")
    d = Daemon(a.glintd, os.path.join(work, "data"), os.path.abspath(a.scene), log)
    try:
        c = Client(d.port, spec)
        session, health = drive(c, spec)
    finally:
        d.stop()
    failures = c.failures + mutation_check(spec, session, health)
    routes = sorted({(m, t) for m, t, _ in c.checked})
    print(f"{len(c.checked)} answers validated, {len(routes)} routes, "
          f"{len({(m, t, s) for m, t, s in c.checked})} route+status pairs")
    for f in failures:
        print("FAIL", f)
    if failures:
        print(f"glintd log: {log.name}")
        sys.exit(1)
    print("every answer matches proto/openapi.json")


if __name__ == "__main__":
    main()
