"""Guarded: a token for writes (and optionally reads), loopback by default, a warning
when binding elsewhere without a token."""

from __future__ import annotations

import subprocess

import httpx
import pytest
from service_helpers import ServiceProcess

import frametree as ft

TOKEN = "s3cret-token"
WRITE = {"parent": "scene", "translation": [1, 2, 3]}


def test_token_guards_writes_and_leaves_reads_open(scene):
    with ServiceProcess(scene, token=TOKEN) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:
        _assert_loopback_only(srv.port)  # no --host: 127.0.0.1 and nothing else
        before = scene.read_bytes()
        for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": f"Basic {TOKEN}"},
                        {"Authorization": "Bearer"}, {"Authorization": f"Bearer {TOKEN}x"}):
            for method, path, kw in (("PUT", "/frames/t", {"json": WRITE}), ("DELETE", "/frames/prop", {})):
                r = http.request(method, path, headers=headers, **kw)
                assert r.status_code == 401, (headers, r.text)
                assert r.json()["error"] == "unauthorized" and r.json()["detail"]
                assert r.headers["www-authenticate"].startswith("Bearer")
        # a 401 comes before the body is even looked at
        assert http.put("/frames/t", content=b"{not json").status_code == 401
        assert scene.read_bytes() == before
        # reads stay open
        assert http.get("/frames").status_code == 200
        assert http.get("/pose", params={"frame": "prop", "relative_to": "scene"}).status_code == 200
        assert http.post("/transform", json={"points": [[0, 0, 0]], "from_frame": "prop",
                                             "to_frame": "scene"}).status_code == 200
        assert http.get("/scene").status_code == 200
        # the right token writes
        r = http.put("/frames/t", json=WRITE, headers={"Authorization": f"Bearer {TOKEN}"})
        assert r.status_code == 201
        assert "t" in ft.load_scene(scene)
        # the client sends it; without it the client raises FrameTreeError with status 401
        with ft.Client(srv.url, token=TOKEN) as client:
            client.remove_frame("t")
        with ft.Client(srv.url) as anonymous, pytest.raises(ft.FrameTreeError, match="token") as err:
            anonymous.set_frame("u", parent="scene")
        assert err.value.status == 401
        assert "u" not in ft.load_scene(scene)


def test_token_reads_guards_reads_too_and_the_token_may_come_from_the_environment(scene):
    with ServiceProcess(scene, token_reads=True, env={"FRAMETREE_TOKEN": TOKEN}) as srv, \
            httpx.Client(base_url=srv.url, timeout=30) as http:
        assert http.put("/frames/e", json=WRITE).status_code == 401
        for path in ("/frames", "/frames/prop", "/scene", "/events"):
            assert http.get(path).status_code == 401, path
        assert http.get("/pose", params={"frame": "prop", "relative_to": "scene"}).status_code == 401
        assert http.post("/transform", json={"points": [], "from_frame": "prop", "to_frame": "scene"}
                         ).status_code == 401
        assert http.get("/health").status_code == 200  # liveness stays open
        auth = {"Authorization": f"Bearer {TOKEN}"}
        assert http.get("/frames", headers=auth).status_code == 200
        with ft.Client(srv.url, token=TOKEN) as client:
            assert client.pose("prop", "scene").translation[0] == pytest.approx(50)
            with client.events(timeout=5) as stream:
                client.set_frame("x", parent="scene")
                assert next(stream).frame == "x"


def _assert_loopback_only(port: int) -> None:
    addresses = _listening_addresses(port)
    if addresses:  # (empty where /proc/net/tcp cannot be read)
        assert addresses == {"0100007F"}, addresses  # 127.0.0.1


def _listening_addresses(port: int) -> set[str]:
    """Local addresses of listening TCP sockets on ``port``, from /proc (no traffic sent)."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, hexport = local.split(":")
            if int(hexport, 16) == port and state == "0A":  # LISTEN
                found.add(addr)
    return found


def _start_on(scene, host: str, *extra: str) -> subprocess.Popen[str]:
    proc = ServiceProcess(scene, host=host, extra=extra)
    return subprocess.Popen(proc.args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=proc.env,
                            stdin=subprocess.DEVNULL)


def test_warns_when_binding_beyond_loopback_without_a_token(scene):
    # 192.0.2.1 is TEST-NET-1: no machine has it, so the bind fails after the warning and no
    # socket is ever opened beyond loopback.
    loud, quiet = _start_on(scene, "192.0.2.1"), _start_on(scene, "192.0.2.1", "--token", TOKEN)
    _, loud_err = loud.communicate(timeout=60)
    _, quiet_err = quiet.communicate(timeout=60)
    assert "warning" in loud_err and "without a token" in loud_err and "192.0.2.1" in loud_err
    assert loud.returncode != 0 and "Traceback" not in loud_err
    assert "without a token" not in quiet_err and quiet.returncode != 0


def test_token_reads_without_a_token_is_refused(scene):
    proc = ServiceProcess(scene, extra=["--token-reads"])
    out = subprocess.run(proc.args, capture_output=True, text=True, timeout=60, env=proc.env)
    assert out.returncode != 0 and "token" in out.stderr and "Traceback" not in out.stderr


def test_a_broken_scene_fails_fast_with_its_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("frametree: 1\nframes:\n  a: {parent: ghost}\n")
    proc = ServiceProcess(bad)
    out = subprocess.run(proc.args, capture_output=True, text=True, timeout=60, env=proc.env)
    assert out.returncode != 0 and "ghost" in out.stderr and "bad.yaml:3" in out.stderr
    assert "Traceback" not in out.stderr
