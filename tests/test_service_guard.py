"""Guarded: a token for writes (and optionally reads), loopback addresses and Host names
by default, a warning when binding elsewhere without a token, and bounds on what one
client can hold (header time and size, connections, log lines)."""

from __future__ import annotations

import importlib.util
import socket
import subprocess
import sys
import time

import httpx
import pytest
from service_helpers import PROTOCOLS, SEED_SCENE, ServiceProcess, free_port, protocol_env, wait_until

import frametree as ft

TOKEN = "s3cret-token"
WRITE = {"parent": "scene", "translation": [1, 2, 3]}


def _available(protocol: str) -> str:
    if protocol == "httptools" and importlib.util.find_spec("httptools") is None:
        pytest.skip("httptools is not installed here (no wheel for this platform)")
    return protocol


@pytest.fixture(scope="module", params=PROTOCOLS)
def server(request, tmp_path_factory):
    """The module's service, once on each HTTP protocol (its ``protocol``), over a copy of the seed scene."""
    path = tmp_path_factory.mktemp("service") / "scene.yaml"
    path.write_text(SEED_SCENE)
    with ServiceProcess(path, env=protocol_env(_available(request.param))) as proc:
        proc.protocol = request.param
        yield proc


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


def _serve_on(scene, host: str, token: str | None = None) -> subprocess.CompletedProcess[str]:
    """``frametree.serve`` (the library's, which the CLI calls) on ``host``, in a subprocess."""
    code = f"import frametree; frametree.serve({str(scene)!r}, host={host!r}, port={free_port()}, token={token!r})"
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                          stdin=subprocess.DEVNULL)


def test_warns_when_binding_beyond_loopback_without_a_token(scene):
    # 192.0.2.1 is TEST-NET-1: no machine has it, so the bind fails after the warning and no
    # socket is ever opened beyond loopback. (The CLI tries the address before it serves, so
    # there a bind that fails is one line and no warning; one that succeeds warns, in serve.)
    loud, quiet = _serve_on(scene, "192.0.2.1"), _serve_on(scene, "192.0.2.1", TOKEN)
    assert "warning" in loud.stderr and "without a token" in loud.stderr and "192.0.2.1" in loud.stderr
    assert loud.returncode != 0
    assert "without a token" not in quiet.stderr and quiet.returncode != 0
    cli = subprocess.run(ServiceProcess(scene, host="192.0.2.1").args, capture_output=True, text=True, timeout=60,
                         stdin=subprocess.DEVNULL)
    assert cli.returncode == 5 and len(cli.stderr.strip().splitlines()) == 1 and "192.0.2.1" in cli.stderr
    assert "Traceback" not in cli.stderr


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


# --------------------------------------------------------------------------- Host names
def test_only_loopback_host_names_are_served_by_default(server, http):
    port = server.port
    for host in (f"127.0.0.1:{port}", "localhost", f"LOCALHOST:{port}", f"[::1]:{port}", "127.0.0.1"):
        r = http.get("/frames", headers={"Host": host})
        assert r.status_code == 200, (host, r.text)
    before = server.scene.read_bytes()
    for host in ("attacker.example", f"attacker.example:{port}", "localhost.attacker.example", "[::2]"):
        for method, path, kw in (("PUT", "/frames/rebound", {"json": WRITE}),
                                 ("DELETE", "/frames/container", {"params": {"children": "delete"}}),
                                 ("GET", "/frames", {})):
            r = http.request(method, path, headers={"Host": host}, **kw)
            assert r.status_code == 400 and r.json()["error"] == "invalid_host", (host, r.text)
    assert server.scene.read_bytes() == before


HOSTILE_HOSTS = ("[::1]evil.com", "localhost:1@evil.com", "localhost@evil.com", "127.0.0.1:80@evil.com",
                 "[::1]:80evil.com", "[::1]:80:80", "localhost:80:80", "localhost:8o", "localhost evil.com",
                 "localhost\tx", "evil.com#localhost", "evil.com/localhost", "evil.com?localhost", "localhost%2e",
                 "localhost..", ".localhost", "[::1", "::1", "[localhost]", "[v1.evil]", "", "localhost,evil.com")


def _status_for_host(port: int, host: bytes) -> bytes:
    """The status line of ``GET /health`` sent with exactly ``Host: host`` (no client rewriting it)."""
    with socket.create_connection(("127.0.0.1", port), timeout=30) as s:
        s.sendall(b"GET /health HTTP/1.1\r\nHost: " + host + b"\r\nConnection: close\r\n\r\n")
        reply = b""
        while chunk := s.recv(4096):
            reply += chunk
    return reply


def test_a_host_header_must_parse_whole_as_host_and_port(server):
    """RFC 3986 authority: a name or a bracketed IPv6 literal, then only ``:digits``."""
    for host in HOSTILE_HOSTS:
        reply = _status_for_host(server.port, host.encode())
        assert reply.startswith(b"HTTP/1.1 400"), (host, reply[:200])
        assert b"invalid_host" in reply or host == "localhost\tx", (host, reply[:200])  # h11 refuses a tab itself
    for host in (b"localhost.", b"[0:0::1]", b"[::1]:", b"127.0.0.1:65535", b"LocalHost"):
        assert _status_for_host(server.port, host).startswith(b"HTTP/1.1 200"), host


def test_allow_host_refuses_a_name_that_is_not_a_host(scene):
    from frametree._service import create_app

    for name in ("cell-7.lan@evil.com", "[::1]evil.com", "a b", ""):
        with pytest.raises(ft.FrameTreeError, match="--allow-host: expected a host name"):
            create_app(scene, allow_hosts=[name])
    proc = ServiceProcess(scene, extra=["--allow-host", "lan:1@evil.com"])
    out = subprocess.run(proc.args, capture_output=True, text=True, timeout=60, env=proc.env)
    assert out.returncode != 0 and "--allow-host" in out.stderr and "Traceback" not in out.stderr


def test_allow_host_adds_names_and_star_allows_any(scene):
    with ServiceProcess(scene, extra=["--allow-host", "cell-7.lan", "--allow-host", "Twin.Example."]) as srv, \
            httpx.Client(base_url=srv.url, timeout=30) as http:
        for host in ("cell-7.lan", "cell-7.lan:8000", "twin.example", "127.0.0.1"):
            assert http.get("/health", headers={"Host": host}).status_code == 200, host
        assert http.get("/health", headers={"Host": "other.lan"}).status_code == 400
    with ServiceProcess(scene, extra=["--allow-host", "*"]) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:
        assert http.get("/health", headers={"Host": "anything.example"}).status_code == 200
    assert "any Host name without a token" in srv.log()  # DNS rebinding is open again: say so


def test_a_request_without_a_host_header_is_refused(server):
    with socket.create_connection(("127.0.0.1", server.port), timeout=30) as s:
        s.sendall(b"GET /frames HTTP/1.0\r\n\r\n")  # HTTP/1.0 may omit Host
        reply = b""
        while chunk := s.recv(4096):  # until the server closes (HTTP/1.0)
            reply += chunk
    assert reply.startswith(b"HTTP/1.1 400") and b"invalid_host" in reply and b"no Host header" in reply


def test_create_app_takes_allow_hosts_and_refuses_an_empty_token(scene):
    from frametree._service import create_app

    with pytest.raises(ft.FrameTreeError, match="non-empty token"):
        create_app(scene, token="")
    with pytest.raises(ft.FrameTreeError, match="token"):
        create_app(scene, token_reads=True)
    create_app(scene, allow_hosts=["cell-7.lan"])  # builds; served by the tests above through the CLI


def test_an_empty_token_is_a_usage_error(scene):
    for flags in (["--token", ""], ["--token", "  "], ["--token=", "--token-reads"]):
        proc = ServiceProcess(scene, extra=flags)
        out = subprocess.run(proc.args, capture_output=True, text=True, timeout=60, env=proc.env)
        assert out.returncode == 2, (flags, out.stderr)
        assert "--token" in out.stderr and "non-empty" in out.stderr and "Traceback" not in out.stderr


def test_token_reads_hides_health_details_and_guards_the_spec(tmp_path):
    bad_name = "secret_frame_name"
    path = tmp_path / "private-scene.yaml"
    path.write_text("frametree: 1\nframes:\n  scene: {}\n")
    with ServiceProcess(path, token=TOKEN, token_reads=True) as srv, \
            httpx.Client(base_url=srv.url, timeout=30) as http:
        path.write_text(f"frametree: 1\nframes:\n  {bad_name}: {{parent: ghost}}\n")  # broken on disk
        auth = {"Authorization": f"Bearer {TOKEN}"}
        wait_until(lambda: not http.get("/health", headers=auth).json()["file_ok"], timeout=10)
        anonymous = http.get("/health")
        assert anonymous.status_code == 200 and anonymous.json() == {"status": "ok"}
        assert bad_name not in anonymous.text and "private-scene" not in anonymous.text
        assert bad_name in http.get("/health", headers=auth).json()["file_problem"]
        assert http.get("/openapi.json").status_code == 401
        assert "/frames" in http.get("/openapi.json", headers=auth).json()["paths"]
        for page in ("/docs", "/redoc"):  # off: they would load JavaScript from a CDN
            assert http.get(page, headers=auth).status_code == 404


# --------------------------------------------------------------------------- one client cannot stall everyone
@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_connections_holding_partial_headers_do_not_stall_the_service(scene, protocol):
    # The server gets 384 open files, so 400 half-sent requests would exhaust them: the
    # oldest waiting connection makes room, and each is closed after its header deadline.
    with ServiceProcess(scene, open_files=384, env=protocol_env(_available(protocol))) as srv:
        socks = []
        try:
            for _ in range(400):
                s = socket.create_connection(("127.0.0.1", srv.port), timeout=60)
                s.sendall(b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ")
                socks.append(s)
            r = httpx.get(srv.url + "/health", timeout=30)
            assert r.status_code == 200
            r = httpx.put(srv.url + "/frames/still_writable", json=WRITE, timeout=30)
            assert r.status_code == 201
            assert socks[-1].recv(10) == b""  # closed by the server (header deadline), not by us
        finally:
            for s in socks:
                s.close()
        assert "Too many open files" not in srv.log()
        assert srv.log().count("waiting longest for its headers") <= 3  # said once, not 200 times


def test_a_kept_alive_connection_that_stalls_in_its_next_headers_is_closed(server):
    """The header deadline holds for every request of a connection, not only its first."""
    with socket.create_connection(("127.0.0.1", server.port), timeout=60) as s:
        replies = s.makefile("rb")
        for _ in range(3):
            s.sendall(b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
            assert replies.readline().startswith(b"HTTP/1.1 200")
            head = b"".join(iter(replies.readline, b"\r\n")).lower()
            replies.read(int(head.partition(b"content-length:")[2].split(b"\r\n")[0]))  # the whole reply
            time.sleep(1)  # (under the keep-alive timeout: the deadline set at the first request is moved)
        s.sendall(b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ")
        assert replies.read() == b""  # closed by the server
    wait_until(lambda: "sent no complete request headers" in server.log(), timeout=30)


def test_oversized_headers_are_refused(server):
    with socket.create_connection(("127.0.0.1", server.port), timeout=30) as s:
        s.sendall(b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Big: " + b"a" * (1 << 20))
        assert s.recv(100).startswith(b"HTTP/1.1 400")
    assert httpx.get(server.url + "/health", timeout=30).status_code == 200


def _reply_to(port: int, pieces: list[bytes]) -> bytes:
    """What the server answers to ``pieces`` sent one after the other, until it closes or stops."""
    with socket.create_connection(("127.0.0.1", port), timeout=30) as s:
        for piece in pieces:
            try:
                s.sendall(piece)
            except OSError:  # (closed by the server: its answer is read below)
                break
            time.sleep(0.001)
        return s.recv(200)


def test_headers_still_incomplete_past_16_kib_are_refused_and_smaller_ones_served(server):
    """``limits.MAX_HEADER_BYTES`` on either parser (httptools takes headers of any size itself)."""
    start = b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Big: "
    big = start + b"a" * (17 * 1024)  # no blank line: the headers are still incomplete
    assert _reply_to(server.port, [big]).startswith(b"HTTP/1.1 400"), server.protocol
    in_pieces = [big[i:i + 1024] for i in range(0, len(big), 1024)]  # a slow sender, 1 KiB at a time
    assert _reply_to(server.port, in_pieces).startswith(b"HTTP/1.1 400"), server.protocol
    fits = start + b"a" * (15 * 1024) + b"\r\nConnection: close\r\n\r\n"
    assert _reply_to(server.port, [fits[i:i + 1024] for i in range(0, len(fits), 1024)]).startswith(b"HTTP/1.1 200")
    assert httpx.get(server.url + "/health", timeout=30).status_code == 200


def test_the_service_says_which_http_parser_and_loop_it_runs(server):
    """httptools and uvloop where installed; h11 and asyncio where they are not (no wheel)."""
    expected = "with httptools on uvloop" if server.protocol == "httptools" else "with h11 on asyncio"
    assert f"HTTP: uvicorn {__import__('uvicorn').__version__} {expected}" in server.log()


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_a_flood_of_the_same_bad_request_is_logged_once(scene, protocol):
    with ServiceProcess(scene, env=protocol_env(_available(protocol))) as srv:
        for _ in range(200):
            with socket.create_connection(("127.0.0.1", srv.port), timeout=30) as s:
                s.sendall(b"NOT HTTP AT ALL\r\n\r\n")
                assert s.recv(100).startswith(b"HTTP/1.1 400")
        assert httpx.get(srv.url + "/health", timeout=30).status_code == 200
        assert 1 <= srv.log().count("Invalid HTTP request") <= 3


def test_oversized_headers_after_a_pipelined_request_in_the_same_read_are_refused(server):
    """The 16 KiB bound holds for headers that arrive complete, behind another request, in one read:
    the first request is answered, the second refused (neither parser counts it as incomplete)."""
    first = b"GET /pose?frame=prop&relative_to=scene HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
    big = b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\nX-Big: " + b"a" * (64 * 1024) + b"\r\n\r\n"
    with socket.create_connection(("127.0.0.1", server.port), timeout=30) as s:
        s.sendall(first + big)
        got = b""
        try:
            while chunk := s.recv(65536):
                got += chunk
        except ConnectionResetError:
            pass
    statuses = [line[line.index(b"HTTP/1.1 "):] for line in got.split(b"\r\n") if b"HTTP/1.1 " in line]
    assert statuses == [b"HTTP/1.1 200 OK", b"HTTP/1.1 400 Bad Request"], (server.protocol, statuses)
    assert b'"error":"headers_too_large"' in got
    assert httpx.get(server.url + "/health", timeout=30).status_code == 200


def test_two_host_headers_are_refused_whichever_comes_first(server):
    """RFC 9112 section 3.2: more than one ``Host`` is a 400 (h11 refuses it itself; httptools did
    not, and the gate read only the first, so ``Host: 127.0.0.1`` then ``Host: evil.com`` was served)."""
    for hosts in ((b"127.0.0.1", b"evil.com"), (b"evil.com", b"127.0.0.1"), (b"127.0.0.1", b"127.0.0.1")):
        with socket.create_connection(("127.0.0.1", server.port), timeout=30) as s:
            s.sendall(b"GET /pose?frame=prop&relative_to=scene HTTP/1.1\r\n"
                      + b"".join(b"Host: " + h + b"\r\n" for h in hosts) + b"Connection: close\r\n\r\n")
            got = b""
            while chunk := s.recv(4096):
                got += chunk
        assert got.startswith(b"HTTP/1.1 400"), (server.protocol, hosts, got[:200])
