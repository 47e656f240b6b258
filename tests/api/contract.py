"""The REST and WebSocket contract (docs/api.md), checked on every message the black-box suites
receive: each HTTP response from /api/v1 against docs/openapi.json (its route, method, status,
media type and body schema), each WebSocket message against docs/ws-schema.json (a result
against the schema of the method its request named). install() hooks requests' Session.send,
which every `requests` call goes through, and websocket-client's WebSocket.send/recv, so every
test, present and future, is a contract test. A violation raises ContractError in the test,
and is also recorded: conftest fails a test whose violations a thread or a broad `except` hid.
An undocumented status, member, media type or path is a violation; so is a route the
document has but the server does not answer (404 "no such endpoint")."""
import json
import os
import re
import threading
from urllib.parse import urlsplit

import jsonschema

DOCS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "docs")
API_PREFIX = "/api/v1"
HTTP_METHODS = ("get", "put", "post", "delete", "options", "head", "patch", "trace")


class ContractError(AssertionError):
    pass


def _load(name):
    with open(os.path.join(DOCS, name), encoding="utf-8") as f:
        return json.load(f)


OPENAPI = _load("openapi.json")
WS_SCHEMA = _load("ws-schema.json")

violations = []  # every violation seen, in order (conftest reads and clears it per test)
seen = set()  # (method, path template, status) of every documented response met
_lock = threading.Lock()
_validators = {}


def _rebased(value):
    """ws-schema.json refers to openapi.json's schemas: one root holding both resolves them."""
    if isinstance(value, dict):
        return {k: ("#" + v.split("#", 1)[1] if k == "$ref" and v.startswith("openapi.json#") else _rebased(v))
                for k, v in value.items()}
    if isinstance(value, list):
        return [_rebased(v) for v in value]
    return value


def validator(schema, key):
    """A 2020-12 validator of `schema` whose "#/components/..." and "#/$defs/..." refs resolve in
    the two documents (OpenAPI 3.1's schemas are JSON Schema 2020-12)."""
    with _lock:
        v = _validators.get(key)
        if v is None:
            root = {"$schema": "https://json-schema.org/draft/2020-12/schema", "allOf": [schema],
                    "components": OPENAPI["components"],
                    "$defs": _rebased({k: d for k, d in WS_SCHEMA["$defs"].items()})}
            v = _validators[key] = jsonschema.Draft202012Validator(root)
        return v


def _compact(value):
    """The instance with each long list of numbers cut to what decides it: its first elements,
    its smallest and largest number, and the first element of every other JSON type in it.
    A type, minimum or maximum constraint on the items holds for the list exactly when it holds
    for these (the schemas put no other constraint on long lists), and a 2000-sample preview
    is checked in milliseconds instead of a second."""
    if isinstance(value, dict):
        return {k: _compact(v) for k, v in value.items()}
    if not isinstance(value, list):
        return value
    if len(value) <= 64:
        return [_compact(v) for v in value]
    numbers = [v for v in value if isinstance(v, (int, float)) and not isinstance(v, bool)]
    if len(numbers) < len(value) - 8:
        return [_compact(v) for v in value]  # not mostly numbers: checked whole
    kept = value[:8] + ([min(numbers), max(numbers)] if numbers else [])
    kinds = {type(v) for v in kept}
    for v in value[8:]:
        if type(v) not in kinds:
            kept.append(v)
            kinds.add(type(v))
    return kept  # (an error's index is then one of the cut list)


def _check(schema, key, instance, where):
    instance = _compact(instance)
    errors = sorted(validator(schema, key).iter_errors(instance), key=lambda e: list(e.absolute_path))
    if not errors:
        return []
    shown = []
    for e in errors[:3]:
        # allOf/oneOf errors are vague: show the deepest cause.
        deepest = max([e, *e.context], key=lambda c: len(list(c.absolute_path))) if e.context else e
        path = "/".join(str(p) for p in deepest.absolute_path) or "(root)"
        shown.append(f"{path}: {deepest.message[:300]}")
    return [f"{where}: " + "; ".join(shown)]


def _resolve(node):
    while "$ref" in node:
        parts = node["$ref"].lstrip("#/").split("/")
        node = OPENAPI
        for p in parts:
            node = node[p.replace("~1", "/").replace("~0", "~")]
    return node


def _templates():
    out = []
    for template in OPENAPI["paths"]:
        regex = "^" + re.sub(r"\\\{[^}]+\\\}", "[^/]+", re.escape(template)) + "$"
        out.append((template.count("{"), re.compile(regex), template))
    out.sort(key=lambda t: t[0])  # a literal path wins over a template
    return out


_TEMPLATES = _templates()
# Statuses that any request may get before the route is known (the HTTP layer, auth, memory).
_ANY_REQUEST = {"400", "401", "403", "405", "413", "414", "431", "500", "503"}


def template_of(path):
    for _, regex, template in _TEMPLATES:
        if regex.match(path):
            return template
    return None


def check_http(method, url, status, headers, body):
    """The problems of one HTTP exchange against the OpenAPI document ([] when it conforms)."""
    path = urlsplit(url).path
    if not (path == API_PREFIX or path.startswith(API_PREFIX + "/")):
        return []  # the tablet UI's static files: not part of the API
    sub = path[len(API_PREFIX):] or "/"
    method = method.lower()
    status = str(status)
    where = f"{method.upper()} {path} -> {status}"
    ctype = headers.get("Content-Type", "").split(";")[0].strip().lower()
    template = template_of(sub)
    item = OPENAPI["paths"].get(template, {}) if template else {}
    operation = item.get(method) if method in HTTP_METHODS else None
    if operation is None:
        # Not a documented operation: only an Error with a status the document promises for those.
        allowed = {"404"} | _ANY_REQUEST if template is None else _ANY_REQUEST
        if status not in allowed:
            return [f"{where}: {'no such path' if template is None else 'no such method'} in openapi.json, "
                    f"yet status {status}"]
        if ctype != "application/json":
            return [f"{where}: an error answered as {ctype!r}, not application/json"]
        instance = _json(body, where)
        if isinstance(instance, ContractError):
            return [str(instance)]
        return _check({"$ref": "#/components/schemas/Error"}, "Error", instance, where)
    responses = operation["responses"]
    if status not in responses:
        return [f"{where}: status {status} is not documented for {method.upper()} {template} "
                f"(documented: {', '.join(responses)})"]
    if status == "404" and "no such endpoint" in body.decode(errors="replace"):
        return [f"{where}: openapi.json documents {method.upper()} {template}, the server has no such endpoint"]
    with _lock:
        seen.add((method, template, status))
    response = _resolve(responses[status])
    content = response.get("content")
    if not content:
        return []
    if ctype not in content:
        return [f"{where}: media type {ctype!r} is not documented (documented: {', '.join(content)})"]
    schema = content[ctype]["schema"]
    if ctype == "application/json":
        instance = _json(body, where)
        if isinstance(instance, ContractError):
            return [str(instance)]
        return _check(schema, f"{method} {template} {status} {ctype}", instance, where)
    if schema.get("type") == "string":
        try:
            body.decode("utf-8")
        except UnicodeDecodeError:
            return [f"{where}: the {ctype} body is not UTF-8 text"]
    return []


def _json(body, where):
    try:
        return json.loads(body)
    except ValueError:
        return ContractError(f"{where}: the body is not JSON: {body[:200]!r}")


def check_ws(text, pending):
    """The problems of one message the server sent on a WebSocket; `pending` maps the ids of the
    client's requests to their methods."""
    try:
        msg = json.loads(text)
    except ValueError:
        return [f"WebSocket: a message that is not JSON: {text[:200]!r}"]
    where = "WebSocket " + (msg.get("method") or f"answer to id {msg.get('id')!r}" if isinstance(msg, dict) else "?")
    problems = _check({"$ref": "#/$defs/ServerMessage"}, "ws", msg, where)
    if problems or not isinstance(msg, dict) or "result" not in msg:
        return problems
    method = pending.get(json.dumps(msg.get("id")))
    results = WS_SCHEMA["$defs"]["results"]
    if method not in results:
        return [f"{where}: a result for a request the client did not make (or of an unknown method)"]
    return _check({"$ref": f"#/$defs/results/{method}"}, f"ws result {method}", msg["result"], where)


def report(problems):
    if not problems:
        return
    with _lock:
        violations.extend(problems)
    raise ContractError("contract (docs/openapi.json, docs/ws-schema.json): " + " | ".join(problems))


def _check_response(response):
    request = response.request
    report(check_http(request.method, request.url, response.status_code, response.headers, response.content))


_installed = False


def install():
    """Hooks requests and websocket-client, once per process."""
    global _installed
    if _installed:
        return
    _installed = True
    import requests
    import websocket

    send = requests.Session.send

    def checked_send(self, request, **kwargs):
        response = send(self, request, **kwargs)
        if not kwargs.get("stream"):
            _check_response(response)
        return response

    requests.Session.send = checked_send

    ws_send, ws_recv_data = websocket.WebSocket.send, websocket.WebSocket.recv_data

    def checked_ws_send(self, payload, *args, **kwargs):
        try:
            msg = json.loads(payload)
            if isinstance(msg, dict) and "id" in msg and isinstance(msg.get("method"), str):
                self.__dict__.setdefault("_contract_pending", {})[json.dumps(msg["id"])] = msg["method"]
        except (TypeError, ValueError, RecursionError):
            pass  # a test sending something that is not JSON (or a nesting bomb) on purpose
        return ws_send(self, payload, *args, **kwargs)

    def checked_ws_recv_data(self, *args, **kwargs):
        # At the frame level: a close frame (recv() then returns '') is not a message, but an
        # empty text message from the server is one and is checked.
        opcode, data = ws_recv_data(self, *args, **kwargs)
        if opcode == websocket.ABNF.OPCODE_TEXT:
            report(check_ws(data.decode("utf-8", "replace"),
                            self.__dict__.get("_contract_pending", {})))
        return opcode, data

    websocket.WebSocket.send = checked_ws_send
    websocket.WebSocket.recv_data = checked_ws_recv_data

