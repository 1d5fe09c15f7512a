"""Run a real frametree service in a subprocess on a free loopback port, for the tests.

``ServiceProcess`` starts ``python -m frametree serve`` (the real CLI) on 127.0.0.1 with
a scene file, waits for ``GET /health`` and stops it. Its output goes to a log file the
tests can read.
"""

from __future__ import annotations

import os
import signal
import socket
import ssl
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import httpx

SEED_SCENE = """\
# The seed example: a prop inside a container tilted about y.
frametree: 1
units: {angle: deg, length: cm}   # the seed page works in centimetres
frames:
  scene: {}                       # the root
  container:
    parent: scene
    rotation: {axis: [0, 1, 0], angle: 30}   # tilted 30 degrees
  prop:
    parent: container
    translation: [0, 0, 100]      # 1 m up in the container
    metadata: {mesh: prop.obj}
"""


def free_port() -> int:
    """A TCP port nobody listens on at the moment, on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


SERVE = [sys.executable, "-m", "frametree", "serve"]

#: Modules that shadow httptools and uvloop with an ImportError, as on a platform without their wheels.
WITHOUT_WHEELS = Path(__file__).resolve().parent / "data" / "without_wheels"


def protocol_env(protocol: str) -> dict[str, str]:
    """The environment of a service on ``protocol``: ``"httptools"`` (what is installed) or ``"h11"``
    (httptools and uvloop not importable: the service falls back to h11 and asyncio)."""
    if protocol == "httptools":
        return {}
    return {"PYTHONPATH": os.pathsep.join([str(WITHOUT_WHEELS), *filter(None, [os.environ.get("PYTHONPATH")])])}


#: The HTTP protocols the service runs on, for tests to run against each.
PROTOCOLS = ("httptools", "h11")


def wait_until(predicate: Callable[[], Any], timeout: float = 5.0, interval: float = 0.05) -> Any:
    """Poll ``predicate`` until it returns something truthy; fail after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"condition not met within {timeout} s")
        time.sleep(interval)


class ServiceProcess:
    """One service process serving ``scene``.

    Parameters
    ----------
    scene : Path
        The scene file (the test owns it, usually in ``tmp_path``).
    token, token_reads, host : as for ``frametree serve``.
    env : dict, optional
        Extra environment variables.
    open_files : int, optional
        The server's limit on open files (soft and hard), to run out of them quickly.
    verify : path, optional
        Serve HTTPS (``extra`` names the certificate): the CA bundle that checks it, for
        ``url`` (``https://``) and the wait for ``/health``.
    cert : (path, path), optional
        The client certificate the wait for ``/health`` shows (``--tls-client-ca``).
    """

    def __init__(self, scene: Path, *, token: str | None = None, token_reads: bool = False,
                 host: str | None = None, env: dict[str, str] | None = None,
                 extra: Sequence[str] = (), open_files: int | None = None,
                 verify: Any = None, cert: Any = None) -> None:
        self.open_files = open_files
        self.verify = verify
        self.cert = cert
        self.scene = Path(scene)
        self.port = free_port()
        self.host = host
        self.log_path = self.scene.with_name(f"service-{self.port}.log")
        args = [*SERVE, "--scene", str(self.scene), "--port", str(self.port)]
        if host is not None:
            args += ["--host", host]
        if token is not None:
            args += ["--token", token]
        if token_reads:
            args.append("--token-reads")
        self.args = [*args, *extra]
        inherited = {k: v for k, v in os.environ.items() if k != "FRAMETREE_TOKEN"}
        self.env = {**inherited, **(env or {})}
        self.proc: subprocess.Popen[bytes] | None = None

    @property
    def url(self) -> str:
        return f"{'https' if self.verify is not None else 'http'}://127.0.0.1:{self.port}"

    def start(self, *, wait: bool = True, timeout: float = 30.0) -> ServiceProcess:
        self._log = open(self.log_path, "ab")
        self.proc = subprocess.Popen(self.args, stdout=self._log, stderr=subprocess.STDOUT, env=self.env,
                                     stdin=subprocess.DEVNULL, preexec_fn=self._limit_files)
        if wait:
            self.wait_ready(timeout)
        return self

    def _limit_files(self) -> None:
        if self.open_files is not None:
            import resource
            resource.setrlimit(resource.RLIMIT_NOFILE, (self.open_files, self.open_files))

    def wait_ready(self, timeout: float = 30.0) -> None:
        deadline = time.monotonic() + timeout
        verify: Any = True
        if self.verify is not None:
            verify = ssl.create_default_context(cafile=str(self.verify))
            if self.cert is not None:
                verify.load_cert_chain(*map(str, self.cert))
        while time.monotonic() < deadline:
            if self.proc is not None and self.proc.poll() is not None:
                raise AssertionError(f"service exited with {self.proc.returncode}:\n{self.log()}")
            try:
                if httpx.get(self.url + "/health", timeout=1.0, verify=verify).status_code == 200:
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.05)
        raise AssertionError(f"service not ready within {timeout} s:\n{self.log()}")

    def log(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def kill(self) -> None:
        """SIGKILL: no chance to clean up."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(10)

    def stop(self) -> int | None:
        """SIGTERM, then SIGKILL after 10 s."""
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
        self._log.close()
        return self.proc.returncode

    def __enter__(self) -> ServiceProcess:
        return self.start() if self.proc is None else self

    def __exit__(self, *exc: object) -> None:
        self.stop()
