"""Tokens with scopes (``serve --token-file``): each route's scope, 401 and 403 with the scene
file unchanged, the file read again while serving, located errors for a bad line, the token's
name as the ``source`` of events and in the log, and no token text in the log, the events or
an error."""

from __future__ import annotations

import hashlib
import subprocess

import httpx
import pytest
from service_helpers import SERVE, ServiceProcess, free_port, wait_until

import frametree as ft
from frametree._service.tokens import parse_tokens

VIEWER, ROBOT, EDITOR, ADMIN = "viewer-3f9c1e0b7a52", "robot-5e8848#98da28", "editor-9b2d51f4e07c", "admin-c6a83d2e"
TOKEN_FILE = f"""\
# name    scopes               token (or sha256:)
viewer    read                 {VIEWER}
robot     read,samples         {ROBOT}   # a '#' inside a token is kept
editor    write                {EDITOR}
admin     read,write,samples   sha256:{hashlib.sha256(ADMIN.encode()).hexdigest()}
"""
SAMPLES = {"declare": [{"frame": "arm", "parent": "scene"}],
           "samples": [{"frame": "arm", "stamp": 1.0, "translation": [1, 0, 0]}]}
WRITE = {"parent": "scene", "translation": [1, 2, 3]}


def _auth(token: str | None) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"} if token else {}


@pytest.fixture
def served(scene):
    tokens = scene.with_name("tokens.txt")
    tokens.write_text(TOKEN_FILE)
    with ServiceProcess(scene, token_reads=True, extra=["--token-file", str(tokens)]) as srv:
        yield srv, tokens


#: (method, path, body, the scope it needs)
ROUTES = [
    ("GET", "/frames", None, "read"),
    ("GET", "/pose?frame=prop&relative_to=scene", None, "read"),
    ("GET", "/scene", None, "read"),
    ("GET", "/snapshot", None, "read"),
    ("GET", "/joints", None, "read"),
    ("PUT", "/frames/new", WRITE, "write"),
    ("DELETE", "/frames/prop", None, "write"),
    ("PUT", "/joints", {"positions": {}}, "write"),
    ("POST", "/samples", SAMPLES, "samples"),
    ("DELETE", "/samples?frame=arm", None, "samples"),
]
HOLDERS = {VIEWER: {"read"}, ROBOT: {"read", "samples"}, EDITOR: {"write"}}


def test_each_route_needs_its_scope_and_refusals_change_nothing(served):
    srv, _ = served
    before = srv.scene.read_bytes()
    with httpx.Client(base_url=srv.url, timeout=30) as http:
        for method, path, body, scope in ROUTES:
            if method == "GET" or scope == "samples":
                continue  # (reads change nothing; samples are in memory)
            for token in (None, "not-a-known-token", *HOLDERS):
                if token in HOLDERS and scope in HOLDERS[token]:
                    continue
                r = http.request(method, path, json=body, headers=_auth(token))
                expected = 403 if token in HOLDERS else 401
                assert r.status_code == expected, (method, path, token, r.text)
                if expected == 403:
                    assert r.json()["error"] == "forbidden" and r.json()["scope"] == scope
                    assert f"lacks the {scope!r} scope" in r.json()["detail"]
        assert srv.scene.read_bytes() == before, "a refused write changed the file"
        for method, path, body, scope in ROUTES:
            for token, scopes in HOLDERS.items():
                r = http.request(method, path, json=body, headers=_auth(token))
                if scope in scopes:
                    assert r.status_code < 300, (method, path, token, r.text)
                else:
                    assert r.status_code == 403 and r.json()["scope"] == scope, (method, path, token, r.text)
        assert http.get("/health").json() == {"status": "ok"}  # (no read token: only that)
        assert "frames" in http.get("/health", headers=_auth(VIEWER)).json()
    # the hashed token has every scope; the library client raises with the status
    with ft.Client(srv.url, token=ADMIN) as admin:
        admin.set_frame("by-admin", parent="scene")
    with ft.Client(srv.url, token=VIEWER) as viewer, pytest.raises(ft.FrameTreeError, match="'write' scope") as err:
        viewer.set_frame("by-viewer", parent="scene")
    assert err.value.status == 403 and err.value.error == "forbidden"
    assert "by-admin" in ft.load_scene(srv.scene) and "by-viewer" not in ft.load_scene(srv.scene)


def test_the_token_file_is_read_again_while_serving(served):
    srv, tokens = served
    late = "late-token-0c41b7e2"
    with httpx.Client(base_url=srv.url, timeout=30) as http:
        assert http.get("/frames", headers=_auth(late)).status_code == 401
        tokens.write_text(TOKEN_FILE + f"late read,write {late}\n")
        wait_until(lambda: http.get("/frames", headers=_auth(late)).status_code == 200, timeout=10)
        assert http.put("/frames/late", json=WRITE, headers=_auth(late)).status_code == 201
        # a version that does not load keeps the tokens before it, and says so in the log once
        tokens.write_text(TOKEN_FILE + "broken line\n")
        wait_until(lambda: http.get("/frames", headers=_auth(late)).status_code == 200
                   and "token file not reloaded" in srv.log(), timeout=10)  # (looked at on a guarded request)
        assert http.get("/frames", headers=_auth(late)).status_code == 200
        assert f"{tokens}:6:" in srv.log()
        # removing a line revokes its token
        tokens.write_text(TOKEN_FILE.replace(f"viewer    read                 {VIEWER}\n", ""))
        wait_until(lambda: http.get("/frames", headers=_auth(VIEWER)).status_code == 401, timeout=10)
        assert http.get("/frames", headers=_auth(ROBOT)).status_code == 200


def test_writes_and_samples_carry_the_token_name_and_no_token_text_anywhere(served):
    srv, _ = served
    with ft.Client(srv.url, token=ADMIN) as reader, reader.events(timeout=10) as stream, \
            httpx.Client(base_url=srv.url, timeout=30) as http:
        assert http.put("/frames/tool", json=WRITE, headers=_auth(EDITOR)).status_code == 201
        assert http.post("/samples?source=arm-driver", json=SAMPLES, headers=_auth(ROBOT)).status_code == 200
        assert http.delete("/frames/tool", headers=_auth(EDITOR)).status_code == 204
        for token in (VIEWER, "wrong-token-text"):  # refusals: their replies carry no token text
            r = http.put("/frames/x", json=WRITE, headers=_auth(token))
            assert token not in r.text and token not in str(r.headers)
        events = [next(stream) for _ in range(3)]
        raw = [e.data for e in events]
        assert [(e.kind, e.frame, e.source) for e in events] == [
            ("created", "tool", "editor"), ("samples", None, "robot"), ("deleted", "tool", "editor")]
        assert events[1].data["publisher"] == "arm-driver"
        stats = http.get("/stats", headers=_auth(VIEWER)).json()
        assert {f["frame"]: f["publisher"] for f in stats["frames"]}["arm"] == "arm-driver (robot)"
        monitor = subprocess.run([*SERVE[:-1], "monitor", "--once", "--url", srv.url, "--token", VIEWER],
                                 capture_output=True, text=True, timeout=60, env=srv.env)
        assert monitor.returncode == 0 and "arm-driver (robot)" in monitor.stdout, monitor.stderr
        assert http.delete("/samples", headers=_auth(ROBOT)).status_code == 200
        cleared = next(stream)
        assert (cleared.kind, cleared.source) == ("cleared", "robot")
        raw.append(cleared.data)
        wait_until(lambda: "DELETE /samples by robot" in srv.log(), timeout=10)
        log = srv.log()
        for line in ("PUT /frames/tool by editor", "samples of arm from robot", "DELETE /frames/tool by editor"):
            assert line in log
    for token in (VIEWER, ROBOT, EDITOR, ADMIN, "wrong-token-text"):
        assert token not in log and token not in repr(raw)
        assert hashlib.sha256(token.encode()).hexdigest() not in log


def test_a_service_without_tokens_names_its_changes_local(server, http):
    with ft.Client(server.url) as client, client.events(timeout=10) as stream:
        client.set_frame("by-local", parent="scene")
        event = next(stream)
    assert (event.frame, event.source) == ("by-local", "local")
    wait_until(lambda: "PUT /frames/by-local by local" in server.log(), timeout=10)


@pytest.mark.parametrize("line, expected", [
    ("viewer read", "F:1:12: expected three fields (name, scopes, token or sha256:HASH), got 2"),
    ("viewer read tok extra", "F:1:17: expected three fields"),
    ("view/er read tok", "F:1:1: expected a name of letters, digits"),
    ("bus read tok", "F:1:1: expected a unique name, got 'bus' (taken by an event source)"),
    ("viewer read,admin tok", "F:1:8: expected scopes from read, write, samples separated by commas, got 'admin'"),
    ("viewer read sha256:abc", "F:1:13: expected sha256: and 64 hex digits, got sha256: and 3 characters"),
    ("a read tok\n  # note\nb write tok", "F:3:9: expected a token of its own, got the token of 'a' again"),
    ("a read tok1\na write tok2", "F:2:1: expected a unique name, got 'a' (given on an earlier line)"),
])
def test_a_bad_line_is_located_and_never_echoes_a_token(line, expected):
    with pytest.raises(ft.FrameTreeError) as err:
        parse_tokens(line, "F")
    assert str(err.value).startswith(expected), str(err.value)
    assert "tok1" not in str(err.value) and "tok2" not in str(err.value) and "'tok'" not in str(err.value)


def test_a_bad_token_file_is_one_line_before_anything_listens(scene):
    tokens = scene.with_name("tokens.txt")
    tokens.write_text("# ok\nviewer read,rite s3cret-token-text\n")
    for flags in (["--token-file", str(tokens)], ["--token-file", str(scene.with_name("missing.txt"))]):
        out = subprocess.run([*SERVE, "--scene", str(scene), "--port", str(free_port()), *flags],
                             capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
        assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
        assert "s3cret-token-text" not in out.stderr and "Traceback" not in out.stderr
    assert f"{tokens}:2:8: expected scopes" in subprocess.run(
        [*SERVE, "--scene", str(scene), "--port", str(free_port()), "--token-file", str(tokens)],
        capture_output=True, text=True, timeout=60).stderr
