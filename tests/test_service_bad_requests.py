"""Bad requests change nothing: a 4xx with ``{"error", "detail"}``, file bytes identical,
no traceback, and the server keeps serving."""

from __future__ import annotations

import httpx
import pytest


def _send(http: httpx.Client, method: str, path: str, **kw) -> httpx.Response:
    if "content" in kw:  # raw bytes are sent as JSON unless the case says otherwise
        kw["headers"] = {"Content-Type": "application/json", **kw.get("headers", {})}
    return http.request(method, path, **kw)


GOOD = {"parent": "scene", "translation": [1, 2, 3]}
LONG = "x" * 1000

# (id, method, path, request kwargs, status, error code, words the detail must hold)
CASES = [
    ("zero quaternion", "PUT", "/frames/n", {"json": {"parent": "scene", "rotation": {"wxyz": [0, 0, 0, 0]}}},
     422, "invalid_frame", ["quaternion"]),
    ("two-element translation", "PUT", "/frames/n", {"json": {"parent": "scene", "translation": [1, 2]}},
     422, "invalid_frame", ["translation", "3"]),
    ("strings for numbers", "PUT", "/frames/n", {"json": {"parent": "scene", "translation": ["1", "2", "3"]}},
     422, "invalid_frame", ["translation", "'1'"]),
    ("string angle", "PUT", "/frames/n", {"json": {"parent": "scene", "rotation": {"axis": [0, 0, 1], "angle": "90"}}},
     422, "invalid_frame", ["angle"]),
    ("typo key", "PUT", "/frames/n", {"json": {"parent": "scene", "translaton": [1, 2, 3]}},
     422, "invalid_frame", ["translaton"]),
    ("two pose forms", "PUT", "/frames/n", {"json": {"parent": "scene", "matrix": [[1, 0, 0, 0]] * 4,
                                                     "rotation": {"wxyz": [1, 0, 0, 0]}}},
     422, "invalid_frame", ["pose forms"]),
    ("reflection matrix", "PUT", "/frames/n", {"json": {"parent": "scene", "rotation": {
        "matrix": [[-1, 0, 0], [0, 1, 0], [0, 0, 1]]}}}, 422, "invalid_frame", ["reflection"]),
    ("root with a pose", "PUT", "/frames/n", {"json": {"translation": [1, 2, 3]}}, 422, "invalid_frame", ["root"]),
    ("bad units", "PUT", "/frames/n", {"json": {**GOOD, "units": {"angle": "grad"}}}, 422, "invalid_frame", ["grad"]),
    ("other length unit", "PUT", "/frames/n", {"json": {**GOOD, "units": {"length": "mm"}}},
     422, "invalid_frame", ["mm"]),
    ("malformed JSON", "PUT", "/frames/n", {"content": b'{"parent": "scene", '}, 400, "malformed_json", ["JSON"]),
    ("NaN literal", "PUT", "/frames/n", {"content": b'{"parent": "scene", "translation": [NaN, 0, 0]}'},
     400, "malformed_json", ["NaN"]),
    ("duplicate JSON keys", "PUT", "/frames/n", {"content": b'{"parent": "scene", "parent": "prop"}'},
     400, "malformed_json", ["duplicate"]),
    ("empty body", "PUT", "/frames/n", {"content": b""}, 400, "malformed_json", ["empty"]),
    ("body not an object", "PUT", "/frames/n", {"json": [1, 2, 3]}, 400, "malformed_json", ["object"]),
    ("not UTF-8", "PUT", "/frames/n", {"content": b'{"parent": "\xff"}'}, 400, "malformed_json", []),
    ("oversized body", "PUT", "/frames/n", {"content": b'{"metadata": "' + b"a" * (5 << 20) + b'"}'},
     413, "too_large", ["bytes"]),
    ("empty name", "PUT", "/frames/", {"json": GOOD}, 422, "invalid_name", ["empty"]),
    ("absurdly long name", "PUT", f"/frames/{LONG}", {"json": GOOD}, 422, "invalid_name", ["256"]),
    ("control character in name", "PUT", "/frames/a%09b", {"json": GOOD}, 422, "invalid_name", ["printable"]),
    ("unknown parent", "PUT", "/frames/n", {"json": {"parent": "ghost"}}, 404, "unknown_frame", ["ghost"]),
    ("cycle", "PUT", "/frames/container", {"json": {"parent": "prop"}}, 409, "cycle", ["container", "cycle"]),
    ("own parent", "PUT", "/frames/prop", {"json": {"parent": "prop"}}, 409, "cycle", ["prop"]),
    ("delete with children", "DELETE", "/frames/container", {}, 409, "has_children", ["container", "prop"]),
    ("delete unknown", "DELETE", "/frames/ghost", {}, 404, "unknown_frame", ["ghost"]),
    ("delete bad mode", "DELETE", "/frames/prop", {"params": {"children": "orphan"}}, 422, "invalid_request",
     ["children"]),
    ("get unknown", "GET", "/frames/ghost", {}, 404, "unknown_frame", ["ghost"]),
    ("pose unknown", "GET", "/pose", {"params": {"frame": "ghost", "relative_to": "scene"}}, 404,
     "unknown_frame", ["ghost"]),
    ("pose unknown reference", "GET", "/pose", {"params": {"frame": "prop", "relative_to": "nowhere"}}, 404,
     "unknown_frame", ["nowhere"]),
    ("pose missing parameter", "GET", "/pose", {"params": {"frame": "prop"}}, 422, "invalid_request",
     ["relative_to"]),
    ("transform short point", "POST", "/transform", {"json": {"points": [[1, 2]], "from_frame": "scene",
                                                              "to_frame": "prop"}}, 422, "invalid_transform",
     ["points[0]"]),
    ("transform string numbers", "POST", "/transform", {"json": {"points": [["1", 2, 3]], "from_frame": "scene",
                                                                 "to_frame": "prop"}}, 422, "invalid_transform",
     ["points[0]"]),
    ("transform huge integer", "POST", "/transform", {"content": b'{"points": [[1' + b"0" * 400 + b', 0, 0]], '
                                                                  b'"from_frame": "scene", "to_frame": "prop"}'},
     422, "invalid_transform", ["points[0]"]),
    ("transform overflow", "POST", "/transform", {"json": {"points": [[1.7e308, 0, 1.7e308]], "from_frame": "prop",
                                                           "to_frame": "scene"}}, 422, "invalid_transform",
     ["finite"]),
    ("huge number in a frame", "PUT", "/frames/n", {"content": b'{"parent": "scene", "translation": [1e400, 0, 0]}'},
     422, "invalid_frame", ["finite"]),
    ("transform unknown frame", "POST", "/transform", {"json": {"points": [[1, 2, 3]], "from_frame": "ghost",
                                                                "to_frame": "prop"}}, 404, "unknown_frame",
     ["ghost"]),
    ("transform no points, unknown frame", "POST", "/transform", {"json": {"points": [], "from_frame": "scene",
                                                                           "to_frame": "ghost"}}, 404,
     "unknown_frame", ["ghost"]),
    ("transform missing frame", "POST", "/transform", {"json": {"points": [[1, 2, 3]], "from_frame": "scene"}},
     422, "invalid_request", ["to_frame"]),
    ("lone surrogate in metadata", "PUT", "/frames/n", {"content": b'{"parent": "scene", "metadata": '
                                                                   b'{"note": "\\ud800"}}'},
     422, "invalid_frame", ["surrogate"]),
    ("lone surrogate in a metadata key", "PUT", "/frames/n", {"content": b'{"parent": "scene", "metadata": '
                                                                        b'{"a\\udfff": 1}}'},
     422, "invalid_frame", ["surrogate"]),
    ("1e400 in metadata", "PUT", "/frames/n", {"content": b'{"parent": "scene", "metadata": {"x": [1, -1e400]}}'},
     422, "invalid_frame", ["finite", "1e400"]),
    ("lone surrogate in a transform body", "POST", "/transform", {"content": b'{"points": [], "from_frame": '
                                                                            b'"\\ud800", "to_frame": "prop"}'},
     422, "invalid_request", ["surrogate"]),
    ("text/plain body", "PUT", "/frames/n", {"content": b'{"parent": "scene"}', "headers": {"Content-Type": "text/plain"}},
     415, "unsupported_media_type", ["application/json", "text/plain"]),
    ("form body", "POST", "/transform", {"content": b'{"points": [], "from_frame": "scene", "to_frame": "prop"}',
                                         "headers": {"Content-Type": "application/x-www-form-urlencoded"}},
     415, "unsupported_media_type", ["application/json"]),
    ("no content type", "PUT", "/frames/n", {"content": b'{"parent": "scene"}', "headers": {"Content-Type": ""}},
     415, "unsupported_media_type", ["none"]),
    ("too many points", "POST", "/transform", {"json": {"points": [[0, 0, 0]] * 100_001, "from_frame": "scene",
                                                        "to_frame": "prop"}}, 413, "too_large", ["100000"]),
    ("metadata too big", "PUT", "/frames/n", {"json": {"parent": "scene", "metadata": {"samples": list(range(20_000))}}},
     413, "too_large", ["metadata", "10000"]),
    ("foreign Host", "PUT", "/frames/n", {"json": GOOD, "headers": {"Host": "attacker.example"}},
     400, "invalid_host", ["attacker.example", "--allow-host"]),
    ("foreign Host on delete", "DELETE", "/frames/prop", {"params": {"children": "delete"},
                                                          "headers": {"Host": "attacker.example:8000"}},
     400, "invalid_host", ["attacker.example"]),
    ("foreign Host on a read", "GET", "/scene", {"headers": {"Host": "127.0.0.1.attacker.example"}},
     400, "invalid_host", []),
    ("invalid UTF-8 in a path", "PUT", "/frames/a%FFb", {"json": GOOD}, 400, "invalid_path", ["UTF-8"]),
    ("invalid UTF-8 in a read path", "GET", "/frames/%C3", {}, 400, "invalid_path", ["UTF-8"]),
    ("invalid UTF-8 in a query", "GET", "/pose?frame=%FF&relative_to=scene", {}, 400, "invalid_path", ["UTF-8"]),
    ("unknown path", "GET", "/nope", {}, 404, "not_found", ["/nope"]),
    ("wrong method", "POST", "/frames", {"json": GOOD}, 405, "method_not_allowed", []),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_request_changes_nothing(http, server, case):
    _, method, path, kwargs, status, code, words = case
    before = server.scene.read_bytes()
    frames_before = http.get("/frames").json()
    r = _send(http, method, path, **kwargs)
    assert r.status_code == status, r.text
    body = r.json()
    assert body["error"] == code, body
    assert isinstance(body["detail"], str) and body["detail"]
    for word in words:
        assert word in body["detail"], (word, body["detail"])
    assert "Traceback" not in r.text and 'File "' not in r.text
    assert server.scene.read_bytes() == before
    assert http.get("/frames").json() == frames_before
    assert http.get("/health").status_code == 200


def test_still_writable_after_all_that(http, server):
    r = http.put("/frames/after_bad", json=GOOD)
    assert r.status_code == 201
    assert "after_bad" in server.scene.read_text()
    assert server.proc.poll() is None
