"""HTTPS: ``serve --tls-cert/--tls-key`` (and ``--tls-client-ca``, mutual TLS) with certificates
made in the test; the client, the async client, a mirror and the CLI's ``--url`` over it; plain
HTTP, a wrong CA and a missing client certificate refused; a token beyond loopback refused
without TLS."""

from __future__ import annotations

import asyncio
import ssl
import subprocess

import httpx
import numpy as np
import pytest
from service_helpers import SERVE, ServiceProcess, free_port
from tls_helpers import Pki, make_pki

import frametree as ft

TOKEN = "tls-test-token"


@pytest.fixture(scope="module")
def pki(tmp_path_factory: pytest.TempPathFactory) -> Pki:
    return make_pki(tmp_path_factory.mktemp("pki"))


def _tls_flags(pki: Pki, *, client_ca: bool = False) -> list[str]:
    flags = ["--tls-cert", str(pki.server_cert), "--tls-key", str(pki.server_key)]
    return [*flags, "--tls-client-ca", str(pki.ca)] if client_ca else flags


def _translation(t: list[float]) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = t
    return m


def _prop_in_scene() -> np.ndarray:
    """The seed scene's prop in scene, as 4x4 matrices: container (30 degrees about y), then 100 cm up."""
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    tilt = np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]])
    return tilt @ _translation([0, 0, 100])


def _oracle_subject(pki: Pki, port: int) -> str:
    """The served certificate's subject, read by the standard library's own handshake."""
    context = ssl.create_default_context(cafile=str(pki.ca))
    import socket
    with socket.create_connection(("127.0.0.1", port), timeout=10) as raw, \
            context.wrap_socket(raw, server_hostname="127.0.0.1") as tls:
        return dict(x[0] for x in tls.getpeercert()["subject"])["commonName"]


def test_client_async_client_and_mirror_over_https(scene, pki):
    with ServiceProcess(scene, token=TOKEN, extra=_tls_flags(pki), verify=pki.ca) as srv:
        assert srv.url.startswith("https://")
        assert _oracle_subject(pki, srv.port) == "127.0.0.1"
        with ft.Client(srv.url, token=TOKEN, verify=pki.ca) as client:
            assert np.allclose(client.pose("prop", relative_to="scene").as_matrix(), _prop_in_scene())
            with client.mirror() as mirror, client.events(timeout=10) as stream:
                client.set_frame("tool", parent="prop", transform=ft.Transform.from_translation([0, 0, 1]))
                assert next(stream).frame == "tool"
                got = mirror.wait_for_transform("tool", relative_to="scene", timeout=10)
                assert np.allclose(got.as_matrix(), _prop_in_scene() @ _translation([0, 0, 1]))
                assert "tool" in ft.load_scene(scene)

        async def async_read() -> list[str]:
            async with ft.AsyncClient(srv.url, verify=str(pki.ca)) as client:
                return list(await client.frames())

        assert "tool" in asyncio.run(async_read())
        # the CLI's --url with --ca
        out = subprocess.run([*SERVE[:-1], "where", "tool", "--in", "scene", "--url", srv.url, "--ca", str(pki.ca)],
                             capture_output=True, text=True, timeout=60, env=srv.env)
        assert out.returncode == 0, out.stderr
        assert "translation" in out.stdout


def test_plain_http_and_a_wrong_ca_are_refused(scene, pki):
    with ServiceProcess(scene, extra=_tls_flags(pki), verify=pki.ca) as srv:
        plain = srv.url.replace("https://", "http://")
        with ft.Client(plain) as client, pytest.raises(ft.FrameTreeError, match="try https://") as err:
            client.frames()
        assert err.value.error == "unreachable"
        with ft.Client(srv.url, verify=pki.other_ca) as client, pytest.raises(ft.FrameTreeError,
                                                                               match="CERTIFICATE_VERIFY_FAILED.*--ca"):
            client.frames()
        with ft.Client(srv.url) as client, pytest.raises(ft.FrameTreeError, match="CERTIFICATE_VERIFY_FAILED"):
            client.frames()  # the system's CAs do not know the test CA
        out = subprocess.run([*SERVE[:-1], "monitor", "--once", "--url", srv.url, "--ca", str(pki.other_ca)],
                             capture_output=True, text=True, timeout=60, env=srv.env)
        assert out.returncode != 0 and "CERTIFICATE_VERIFY_FAILED" in out.stderr and "Traceback" not in out.stderr
        with pytest.raises(ft.FrameTreeError, match="verify: expected a readable CA bundle"):
            ft.Client(srv.url, verify=scene.with_name("missing.pem"))


def test_mutual_tls_refuses_a_client_without_a_certificate(scene, pki):
    with ServiceProcess(scene, extra=_tls_flags(pki, client_ca=True), verify=pki.ca,
                        cert=(pki.client_cert, pki.client_key)) as srv:
        with ft.Client(srv.url, verify=pki.ca, cert=(pki.client_cert, pki.client_key)) as client:
            assert "prop" in client.frames()
        with ft.Client(srv.url, verify=pki.ca) as client, pytest.raises(ft.FrameTreeError) as err:
            client.frames()
        assert err.value.error == "unreachable"
        context = ssl.create_default_context(cafile=str(pki.ca))  # (httpx, independently of the client)
        with pytest.raises(httpx.HTTPError):
            httpx.get(srv.url + "/frames", verify=context, timeout=10)


def _serve_cli(scene, *flags: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*SERVE, "--scene", str(scene), "--port", str(free_port()), *flags],
                          capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)


def test_a_token_beyond_loopback_needs_tls_or_insecure_http(scene, pki):
    # 192.0.2.1 is TEST-NET-1: no machine has it, so nothing ever listens beyond loopback here.
    out = _serve_cli(scene, "--host", "192.0.2.1", "--token", TOKEN)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert "plain HTTP" in out.stderr and "--tls-cert" in out.stderr and "--insecure-http" in out.stderr
    assert TOKEN not in out.stderr
    # with TLS, or told --insecure-http, it goes on (to the bind, which fails: exit 5)
    for flags in (_tls_flags(pki), ["--insecure-http"]):
        out = _serve_cli(scene, "--host", "192.0.2.1", "--token", TOKEN, *flags)
        assert out.returncode == 5 and "plain HTTP" not in out.stderr, out.stderr
    with pytest.raises(ft.FrameTreeError, match="plain HTTP"):
        ft.serve(scene, host="0.0.0.0", port=free_port(), token=TOKEN)


@pytest.mark.parametrize("flags, expected", [
    (["--tls-cert", "CERT"], "--tls-key: expected --tls-cert and --tls-key together"),
    (["--tls-cert", "CERT", "--tls-key", "CERT"], "--tls-cert/--tls-key: expected a PEM certificate and its"),
    (["--tls-cert", "CERT", "--tls-key", "KEY", "--tls-client-ca", "KEY"], "--tls-client-ca: expected a PEM"),
    (["--tls-client-ca", "CERT"], "--tls-client-ca: expected --tls-cert and --tls-key"),
    (["--tls-cert", "CERT", "--tls-key", "KEY", "--ros2"], "--ros2: expected a service on plain HTTP"),
])
def test_bad_tls_flags_are_one_line(scene, pki, flags, expected):
    files = {"CERT": str(pki.server_cert), "KEY": str(pki.server_key)}
    out = _serve_cli(scene, *[files.get(f, f) for f in flags])
    assert out.returncode == 2 and expected in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr
