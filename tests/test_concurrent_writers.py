"""Several writers on one scene file: nothing acknowledged is lost, no one's edit is overwritten.

The CLI runs in forked child processes (the real ``frametree`` entry point, ``main``,
without paying the interpreter start-up per command), so each round has truly
concurrent processes. The service runs as a real ``frametree serve`` on loopback.
"""

from __future__ import annotations

import os
import random
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest
from service_helpers import ServiceProcess, wait_until

import frametree as ft
from frametree._cli import main

WAREHOUSE = "frametree: 1\nunits: {angle: deg, length: m}\nframes:\n  warehouse: {}\n"


def _fork_cli(argv: list[str], out: Path) -> int:
    """Start ``frametree ARGV`` in a forked child whose stdout and stderr go to ``out``; its pid."""
    pid = os.fork()
    if pid == 0:  # the child: run the command, never return into pytest
        code = 70
        try:
            sys.stdout = sys.stderr = open(out, "w")  # noqa: SIM115 - closed by the flush and exit below
            code = main(argv)
        finally:
            sys.stdout.flush()
            os._exit(code)
    return pid


def _served(http: httpx.Client) -> set[str]:
    return {f["name"] for f in http.get("/frames").json()["frames"]}


def _wait(pid: int) -> int:
    return os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])


def test_cli_and_cli_lose_no_added_frame(tmp_path):
    path = tmp_path / "w.yaml"
    path.write_text(WAREHOUSE)
    added = []
    for i in range(50):
        children = [(name, _fork_cli(["set", str(path), name, "--parent", "warehouse",
                                      "--translation", str(i), "0", "0"], tmp_path / f"{name}.out"))
                    for name in (f"A{i}", f"B{i}")]
        for name, pid in children:
            code = _wait(pid)
            said = (tmp_path / f"{name}.out").read_text()
            assert code == 0, said  # the lock serialises them: neither has to give up
            assert f"added {name!r}" in said
            added.append(name)
    tree = ft.load_scene(path)
    assert [n for n in added if n not in tree] == []
    assert len(tree) == 1 + 2 * 50


def test_cli_gives_up_in_cli_terms_when_the_file_keeps_changing(tmp_path, monkeypatch, capsys):
    path = tmp_path / "w.yaml"
    path.write_text(WAREHOUSE)
    real_open = ft.SceneFile.open
    edits = iter(range(100))

    def open_then_someone_saves(*args, **kwargs):
        scene = real_open(*args, **kwargs)
        with open(path, "a") as fh:  # an editor that ignores the lock saves after every read
            fh.write(f"  by_hand{next(edits)}: {{parent: warehouse}}\n")
        return scene

    monkeypatch.setattr(ft.SceneFile, "open", open_then_someone_saves)
    assert main(["set", "mine", "--scene", str(path), "--parent", "warehouse"]) == 3
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "kept changing" in err and "reload" not in err, err
    tree = ft.load_scene(path)
    assert "mine" not in tree and len([n for n in tree if n.startswith("by_hand")]) == 5  # all theirs kept


def test_cli_retries_on_the_new_text(tmp_path, monkeypatch, capsys):
    path = tmp_path / "w.yaml"
    path.write_text(WAREHOUSE)
    real_open = ft.SceneFile.open
    calls = []

    def open_then_someone_saves_once(*args, **kwargs):
        scene = real_open(*args, **kwargs)
        if not calls:
            with open(path, "a") as fh:
                fh.write("  by_hand: {parent: warehouse}\n")
        calls.append(1)
        return scene

    monkeypatch.setattr(ft.SceneFile, "open", open_then_someone_saves_once)
    assert main(["set", "mine", "--scene", str(path), "--parent", "warehouse"]) == 0
    assert "added 'mine'" in capsys.readouterr().out
    tree = ft.load_scene(path)
    assert {"by_hand", "mine"} <= set(tree) and len(calls) == 2


def test_service_and_cli_lose_no_acknowledged_write(tmp_path):
    path = tmp_path / "w.yaml"
    path.write_text(WAREHOUSE)
    acked, added = [], []
    with ServiceProcess(path) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:
        for i in range(50):
            name = f"c{i}"
            pid = _fork_cli(["set", str(path), name, "--parent", "warehouse"], tmp_path / "cli.out")
            for j in range(2):
                r = http.put(f"/frames/p{i}_{j}", json={"parent": "warehouse", "translation": [i, j, 0]})
                assert r.status_code in (201, 503), r.text  # 503: nothing saved, said so
                if r.status_code == 201:
                    acked.append(f"p{i}_{j}")
            assert _wait(pid) == 0, (tmp_path / "cli.out").read_text()
            added.append(name)
        on_disk = ft.load_scene(path)
        assert [n for n in acked + added if n not in on_disk] == []
        wait_until(lambda: set(acked + added) <= _served(http), timeout=10)
        served = _served(http)
    assert len(acked) >= 5, puts0  # most PUTs went through
    assert set(served) == set(ft.load_scene(path))


def _frames_line(name: str) -> str:
    return f"  {name}: {{parent: scene, translation: [1, 2, 3]}}  # typed by a person\n"


def _save_in_place_in_chunks(path: Path, text: str, rng: random.Random) -> None:
    data = text.encode()
    with open(path, "r+b") as fh:  # what some editors do: same file, written piece by piece
        fh.truncate(0)
        for start in range(0, len(data), 512):
            fh.write(data[start:start + 512])
            fh.flush()
            time.sleep(rng.uniform(0.001, 0.01))


@pytest.mark.parametrize("how", ["rename", "in-place"])
def test_a_person_saving_behind_the_service_is_never_overwritten(tmp_path, how):
    path = tmp_path / "scene.yaml"
    path.write_text("frametree: 1\nunits: {angle: deg, length: m}\nframes:\n  scene: {}\n"
                    + "".join(f"  base{k}: {{parent: scene, translation: [{k}, 0, 0]}}\n" for k in range(150)))
    rng = random.Random(7)
    windows: list[tuple[float, float]] = []  # when the person read and wrote: PUTs then are theirs to lose
    puts: list[tuple[str, float, float, int]] = []
    mine: list[str] = []
    stop = threading.Event()
    with ServiceProcess(path) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:

        def stream() -> None:
            with httpx.Client(base_url=srv.url, timeout=30) as client:
                n = 0
                while not stop.is_set():
                    sent = time.monotonic()
                    r = client.put(f"/frames/api{n}", json={"parent": "scene", "translation": [n, 1, 0]})
                    puts.append((f"api{n}", sent, time.monotonic(), r.status_code))
                    n += 1

        def acked() -> list[str]:  # PUTs acknowledged while the person was not between read and write
            return [name for name, sent, done, status in list(puts) if status == 201
                    and not any(sent <= end and done >= start for start, end in windows)]

        writer = threading.Thread(target=stream)
        writer.start()
        try:
            for k in range(40):  # 10 saves, more while too few PUTs fell outside them (a PUT waits for
                if k >= 10 and len(acked()) >= 5:  # the person's file to settle, so under load it may not)
                    break
                time.sleep(rng.uniform(0.2, 0.4))
                began = time.monotonic()
                text = path.read_text()
                present = ft.loads_scene(text)
                assert [n for n in mine if n not in present] == []  # nothing of mine was written over
                new = [f"hand{k}_{j}" for j in range(3)]
                text += "".join(_frames_line(n) for n in new)
                if how == "rename":
                    tmp = path.with_name("scene.yaml.edit")
                    tmp.write_text(text)
                    os.replace(tmp, path)
                else:
                    _save_in_place_in_chunks(path, text, rng)
                windows.append((began, time.monotonic()))
                mine += new
            time.sleep(0.5)
        finally:
            stop.set()
            writer.join(60)
        assert all(status in (201, 503) for *_, status in puts), {s for *_, s in puts}
        theirs = acked()
        assert len(theirs) >= 5, puts
        final = ft.load_scene(path)
        assert [n for n in mine if n not in final] == []
        assert [n for n in theirs if n not in final] == []
        wait_until(lambda: set(mine + theirs) <= _served(http), timeout=10)


def test_a_pause_mid_line_in_an_in_place_save_is_not_taken_for_the_end(tmp_path):
    # An editor writing in place stops for longer than the settle time right after
    # "  lamp:", a prefix that is valid on its own (a root frame named lamp). If the service
    # took it for the whole file, the next PUT would rename a new file over it and the rest
    # of the person's text, written to the old file, would be lost.
    path = tmp_path / "scene.yaml"
    path.write_text("frametree: 1\nframes:\n  scene: {}\n")
    whole = "frametree: 1\nframes:\n  scene: {}\n  lamp:\n    parent: scene\n    translation: [0, 0, 2]\n"
    cut = whole.index("  lamp:") + len("  lamp:")
    with ServiceProcess(path) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:
        with open(path, "r+b") as fh:
            fh.truncate(0)
            fh.write(whole[:cut].encode())
            fh.flush()
            replies: list[int] = []
            client = threading.Thread(target=lambda: replies.append(
                http.put("/frames/api", json={"parent": "scene", "translation": [1, 0, 0]}).status_code))
            client.start()  # a write arrives while the person's editor is paused
            time.sleep(0.5)  # longer than SETTLE_SECONDS, shorter than four of them
            fh.write(whole[cut:].encode())
            fh.flush()
        client.join(30)
        assert replies and replies[0] in (201, 503)
        if replies[0] != 201:  # refused while the file was unsettled: send it again now
            wait_until(lambda: http.put("/frames/api", json={"parent": "scene", "translation": [1, 0, 0]})
                       .status_code == 201, timeout=10)
        final = ft.load_scene(path)
        assert final.parent("lamp") == "scene", "the rest of the person's in-place save was lost"
        assert "api" in final
        wait_until(lambda: {"lamp", "api"} <= _served(http), timeout=10)
