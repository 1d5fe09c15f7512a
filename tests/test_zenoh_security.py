"""Who may publish to ``serve --zenoh``: zenoh's own TLS with client certificates (mutual TLS)
through ``--zenoh-config``, with certificates made in the test; ``--zenoh-accept PREFIX``
dropping (and logging once) the frames outside it; the one-line warning for a bridge that
reaches beyond loopback without TLS. Real zenoh sessions on loopback, every wait bounded."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from service_helpers import SEED_SCENE, ServiceProcess, free_port, wait_until
from tls_helpers import Pki, make_pki

import frametree as ft

pytest.importorskip("zenoh", reason="the zenoh extra is not installed: pip install 'frametree[zenoh]'")

WAIT = 10.0  # seconds: the bound on every wait for the bus


def _config(path: Path, **config: object) -> str:
    path.write_text(json.dumps(config))
    return str(path)


def _bridge_config(folder: Path, pki: Pki, port: int) -> str:
    """The service's side, as docs/security.md shows it: a TLS listener that asks for a client
    certificate signed by the CA."""
    return _config(folder / "bridge.json5", mode="peer", listen={"endpoints": [f"tls/127.0.0.1:{port}"]},
                   scouting={"multicast": {"enabled": False}},
                   transport={"link": {"tls": {"root_ca_certificate": str(pki.ca), "enable_mtls": True,
                                               "listen_certificate": str(pki.server_cert),
                                               "listen_private_key": str(pki.server_key)}}})


def _publisher_config(folder: Path, pki: Pki, port: int, *, certificate: bool) -> str:
    tls: dict[str, object] = {"root_ca_certificate": str(pki.ca)}
    if certificate:
        tls.update(enable_mtls=True, connect_certificate=str(pki.client_cert), connect_private_key=str(pki.client_key))
    return _config(folder / f"publisher-{certificate}.json5", mode="peer", scouting={"multicast": {"enabled": False}},
                   connect={"endpoints": [f"tls/127.0.0.1:{port}"]}, transport={"link": {"tls": tls}})


@pytest.fixture
def tls_bridge(tmp_path):
    pki = make_pki(tmp_path / "pki")
    port = free_port()
    scene = tmp_path / "scene.yaml"
    scene.write_text(SEED_SCENE)
    extra = ["--zenoh-config", _bridge_config(tmp_path, pki, port), "--zenoh-accept", "robot1/"]
    with ServiceProcess(scene, extra=extra) as service:
        yield service, pki, port, tmp_path


def _publish_until_seen(bus: ft.Bus, client: ft.Client, frame: str) -> None:
    def send() -> bool:
        bus.publish(frame, ft.Transform.from_translation([1, 2, 3]), time.time(), parent="scene")
        return frame in client
    wait_until(send, WAIT, interval=0.1)


def test_zenoh_over_tls_lets_in_only_a_publisher_with_a_certificate(tls_bridge):
    service, pki, port, folder = tls_bridge
    with ft.Client(service.url) as client:
        with ft.Bus(config=_publisher_config(folder, pki, port, certificate=True)) as bus:
            wait_until(lambda: list(bus.session.info.peers_zid()), WAIT)
            _publish_until_seen(bus, client, "robot1/arm")
            pose = client.pose("robot1/arm", relative_to="scene")
            assert pose.translation.tolist() == [1.0, 2.0, 3.0]
        with ft.Bus(config=_publisher_config(folder, pki, port, certificate=False)) as stranger:
            time.sleep(1.0)  # (a bounded chance to connect; mutual TLS refuses the handshake)
            assert list(stranger.session.info.peers_zid()) == []
            for _ in range(5):
                stranger.publish("robot1/sneaky", ft.Transform.identity(), time.time(), parent="scene")
            time.sleep(0.5)
            assert "robot1/sneaky" not in client
    assert "beyond loopback without TLS" not in service.log()


def test_frames_outside_zenoh_accept_are_dropped_and_logged_once(tls_bridge):
    service, pki, port, folder = tls_bridge
    with ft.Client(service.url) as client, \
            ft.Bus(config=_publisher_config(folder, pki, port, certificate=True)) as bus:
        wait_until(lambda: list(bus.session.info.peers_zid()), WAIT)
        for _ in range(5):
            bus.publish("intruder", ft.Transform.identity(), time.time(), parent="scene")
        _publish_until_seen(bus, client, "robot1/base")  # (published after them: they have arrived too)
        wait_until(lambda: "ignored bus samples of 'intruder'" in service.log(), WAIT)
        assert "intruder" not in client
    assert service.log().count("ignored bus samples of 'intruder'") == 1
    assert "expected a frame under --zenoh-accept robot1/" in service.log()


def test_a_bridge_beyond_loopback_without_tls_says_so_in_one_line(tmp_path):
    from frametree._service.bus import plain_endpoints

    assert plain_endpoints({"listen": ["tcp/127.0.0.1:7447", "tls/0.0.0.0:7448", "quic/[::]:7449"],
                            "connect": ["tcp/localhost:7447", "unixsock-stream//tmp/z.sock"], "multicast": False}) == []
    plain = ["tcp/0.0.0.0:7447", "udp/[::]:7447", "tcp/10.0.0.2:7447#iface=eth0"]
    assert plain_endpoints({"listen": plain[:2], "connect": plain[2:], "multicast": True}) == [
        *plain, "multicast scouting"]
    scene = tmp_path / "scene.yaml"
    scene.write_text(SEED_SCENE)
    # 192.0.2.1 is TEST-NET-1: nobody answers, nothing is sent beyond this machine
    extra = ["--zenoh-listen", f"tcp/127.0.0.1:{free_port()}", "--zenoh-connect", "tcp/192.0.2.1:7447"]
    with ServiceProcess(scene, extra=extra) as service:
        wait_until(lambda: "beyond loopback without TLS" in service.log(), WAIT)
        line, = [ln for ln in service.log().splitlines() if "beyond loopback without TLS" in ln]
        assert "tcp/192.0.2.1:7447" in line and "127.0.0.1" not in line and "--zenoh-accept" in line
