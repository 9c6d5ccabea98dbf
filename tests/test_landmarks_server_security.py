"""The landmarking server refuses cross-site requests (issue #22, part 2).

A real ``fourdface annotate`` runs on a free loopback port over a small synthetic data
root; every request here is sent with :mod:`http.client` (which sends the path and the
headers exactly as written). Each refused request must answer 403 (404 for a static
path that is not one of the page's files) with a JSON error, be logged, and leave every
file of the data root, and of the folder around it, byte for byte as it was. The page's
own kind of call, JSON from its origin with the token, still saves.
"""

from __future__ import annotations

import http.client
import json
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from http.cookies import SimpleCookie
from pathlib import Path

import numpy as np
import pytest
from synthetic_config import micro_raw

from fourdface.config import resolve_config, synth_config
from fourdface.io.landmarks import read_landmark_track
from fourdface.io.manifest import Manifest, Sequence, annotation_path, write_manifest
from fourdface.landmarks.errors import RefusedError
from fourdface.landmarks.server import TOKEN_HEADER
from fourdface.landmarks.session import AnnotationSession
from fourdface.stages.synth import synth_sequence
from fourdface.synth.generate import planned_sequence

SEQUENCE = "A_D_closed_01"


@pytest.fixture(scope="module")
def area(tmp_path_factory) -> Path:
    """The folder around the data root: a traversal out of the root would write here."""
    return tmp_path_factory.mktemp("security")


@pytest.fixture(scope="module")
def data_root(area) -> Path:
    """A data root of one micro synthetic psych sequence with its annotated frame."""
    config = resolve_config(micro_raw(), "micro")
    config["synth"]["vertices"] = 600
    root = area / "data"
    seq = planned_sequence(synth_config(config), "psych", SEQUENCE)
    synth_sequence(
        synth_config(config),
        seq.dataset,
        seq.sequence,
        root / seq.path,
        annotation_path(root, seq),
        area / "truth",
    )
    write_manifest(Manifest(fps=config["synth"]["fps"], subjects=["A"], sequences=[seq]), root)
    return root


@dataclass(frozen=True)
class Running:
    """The server as started: the URL it printed, its port, token and log."""

    url: str
    port: int
    token: str
    log: Path

    @property
    def host(self) -> str:
        return f"127.0.0.1:{self.port}"

    @property
    def origin(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def refusals(self) -> int:
        return self.log.read_text().count(" refused ")


@pytest.fixture(scope="module")
def server(data_root, tmp_path_factory):
    log = tmp_path_factory.mktemp("server_log") / "annotate.log"
    with log.open("w") as out:
        process = subprocess.Popen(
            [sys.executable, "-m", "fourdface.cli", "annotate", str(data_root), "--port", "0"],
            stdout=out,
            stderr=subprocess.STDOUT,
        )
    try:
        deadline = time.monotonic() + 120
        while "serving" not in log.read_text():
            assert process.poll() is None, log.read_text()
            assert time.monotonic() < deadline, log.read_text()
            time.sleep(0.05)
        line = next(t for t in log.read_text().splitlines() if "serving" in t)
        url = line.rsplit(" ", 1)[-1]
        base, _, token = url.partition("/?token=")
        # as Jupyter does: the URL to open holds a fresh token
        assert base.startswith("http://127.0.0.1:") and len(token) >= 32, line
        yield Running(url=url, port=int(base.rsplit(":", 1)[1]), token=token, log=log)
    finally:
        process.terminate()
        process.wait(timeout=10)


def send(
    server: Running,
    method: str,
    path: str,
    body: bytes | None = None,
    headers: dict[str, str] | None = None,
    *,
    host: str | None = None,
) -> tuple[int, http.client.HTTPMessage, bytes]:
    """One request, headers exactly as given (``Host`` the server's own unless ``host``)."""
    connection = http.client.HTTPConnection("127.0.0.1", server.port, timeout=60)
    try:
        connection.putrequest(method, path, skip_host=True, skip_accept_encoding=True)
        connection.putheader("Host", server.host if host is None else host)
        for name, value in (headers or {}).items():
            connection.putheader(name, value)
        if body is not None:
            connection.putheader("Content-Length", str(len(body)))
        connection.endheaders(body)
        response = connection.getresponse()
        return response.status, response.headers, response.read()
    finally:
        connection.close()


def page_headers(server: Running) -> dict[str, str]:
    """What the page's own ``fetch`` of a POST sends."""
    return {
        TOKEN_HEADER: server.token,
        "Origin": server.origin,
        "Content-Type": "application/json",
    }


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder``, by relative path, with its bytes."""
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def target(data_root: Path) -> Path:
    return data_root / "annotations" / "psych" / f"{SEQUENCE}.csv"


def save_body(data_root: Path, shift: float = 1.0, **fields) -> bytes:
    """A valid save of the annotated frame, its points moved by ``shift`` mm: a request
    that went through would change the file."""
    frames, points, _ = read_landmark_track(target(data_root))
    body = {
        "dataset": "psych",
        "sequence": SEQUENCE,
        "frame": int(frames[0]),
        "points": (points[0] + shift).tolist(),
    }
    return json.dumps(body | fields).encode()


def assert_refused(
    server: Running, answer: tuple[int, http.client.HTTPMessage, bytes], status: int = 403
) -> str:
    """The answer is a logged refusal with a JSON error; returns the error."""
    code, headers, body = answer
    assert code == status, body
    assert headers.get_content_type() == "application/json"
    assert "Access-Control-Allow-Origin" not in headers
    payload = json.loads(body)
    assert payload["refused"] is True and payload["error"].startswith("refused: ")
    return payload["error"]


# ---------------------------------------------------------------- refused writes
Headers = Callable[[Running], dict[str, str]]


def _with(**changes: str | None) -> Headers:
    """The page's POST headers with some replaced (``None``: left out)."""

    def headers(server: Running) -> dict[str, str]:
        values = page_headers(server)
        for name, value in changes.items():
            name = {"token": TOKEN_HEADER, "content_type": "Content-Type"}.get(name, name)
            if value is None:
                values.pop(name, None)
            else:
                values[name] = value.format(port=server.port)
        return values

    return headers


EVIL = "http://evil.example"
REFUSED_POSTS: dict[str, tuple[Headers, str, str | None]] = {
    # name: (headers, what the error names, body: None = a valid JSON save)
    "cross-origin text/plain, as another page sends it": (
        lambda s: {"Origin": EVIL, "Content-Type": "text/plain;charset=UTF-8"},
        TOKEN_HEADER,
        None,
    ),
    "cross-origin text/plain with the token": (
        _with(Origin=EVIL, content_type="text/plain;charset=UTF-8"),
        "Origin",
        None,
    ),
    "cross-origin JSON with the token": (_with(Origin=EVIL), "Origin", None),
    "the origin of another loopback port": (
        _with(Origin="http://127.0.0.1:{port}1"),
        "Origin",
        None,
    ),
    "https origin of this host": (_with(Origin="https://127.0.0.1:{port}"), "Origin", None),
    "Origin null (a sandboxed page)": (_with(Origin="null"), "Origin", None),
    "form-style save without Origin": (
        lambda s: {"Content-Type": "application/x-www-form-urlencoded"},
        TOKEN_HEADER,
        "dataset=psych&sequence=" + SEQUENCE + "&frame=0&points=x",
    ),
    "form-style save without Origin, with the token": (
        _with(Origin=None, content_type="application/x-www-form-urlencoded"),
        "Origin or Referer",
        "dataset=psych&sequence=" + SEQUENCE + "&frame=0&points=x",
    ),
    "JSON without Origin or Referer": (_with(Origin=None), "Origin or Referer", None),
    "JSON with a foreign Referer, no Origin": (
        _with(Origin=None, Referer=EVIL + "/page.html"),
        "Referer",
        None,
    ),
    "same origin, text/plain": (_with(content_type="text/plain"), "Content-Type", None),
    "same origin, multipart form": (
        _with(content_type="multipart/form-data; boundary=x"),
        "Content-Type",
        None,
    ),
    "same origin, no Content-Type": (_with(content_type=None), "Content-Type", None),
    "no token": (_with(token=None), TOKEN_HEADER, None),
    "wrong token": (_with(token="0" * 43), TOKEN_HEADER, None),
}


@pytest.mark.parametrize("case", list(REFUSED_POSTS))
def test_a_refused_save_changes_nothing(server, data_root, area, case) -> None:
    headers, named, body = REFUSED_POSTS[case]
    before, refusals = snapshot(area), server.refusals()
    raw = save_body(data_root) if body is None else body.encode()
    error = assert_refused(server, send(server, "POST", "/api/save", raw, headers(server)))
    assert named in error
    assert snapshot(area) == before  # the annotation and every other file, byte for byte
    assert server.refusals() == refusals + 1  # and logged


@pytest.mark.parametrize(
    "host",
    [
        "evil.example:{port}",  # DNS rebinding: the attacker's name on our address
        "evil.example",
        "127.0.0.1:{port}1",
        "127.0.0.2:{port}",
        "127.0.0.1",
        "[::1]:{port}",  # the server listens on IPv4 only
        "",
    ],
)
def test_a_foreign_host_is_refused(server, data_root, area, host) -> None:
    host = host.format(port=server.port)
    before = snapshot(area)
    for method, path, body, headers in (
        ("POST", "/api/save", save_body(data_root), page_headers(server)),
        ("GET", "/api/sequences", None, {TOKEN_HEADER: server.token}),
        ("GET", f"/api/sequence?dataset=psych&sequence={SEQUENCE}", None, page_headers(server)),
        ("GET", "/?token=" + server.token, None, {}),
        ("GET", "/static/app.js", None, {}),
    ):
        error = assert_refused(server, send(server, method, path, body, headers, host=host))
        assert "Host" in error
    assert snapshot(area) == before


def test_two_host_headers_are_refused(server) -> None:
    headers = {TOKEN_HEADER: server.token, "Host": "evil.example"}
    assert "Host" in assert_refused(server, send(server, "GET", "/api/sequences", None, headers))


@pytest.mark.parametrize(
    "fields",
    [
        {"dataset": "../.."},
        {"sequence": "../../x"},
        {"sequence": "..\\..\\x"},
        {"dataset": "psych/../..", "sequence": SEQUENCE},
        {"sequence": f"../{SEQUENCE}"},
        {"sequence": "/etc/passwd"},
    ],
)
def test_path_traversal_in_a_save_is_refused(server, data_root, area, fields) -> None:
    before = snapshot(area)
    body = save_body(data_root, **fields)
    error = assert_refused(server, send(server, "POST", "/api/save", body, page_headers(server)))
    assert "is not a dataset or sequence name" in error
    assert snapshot(area) == before


@pytest.mark.parametrize(
    "query",
    [
        "dataset=../..&sequence=../../x",
        f"dataset=psych&sequence=../psych/{SEQUENCE}",
        "dataset=%2e%2e%2f%2e%2e&sequence=x",
        "dataset=psych&sequence=..%2F..%2Fmanifest",
        "dataset=psych&sequence=%2e%2e%5cx",
    ],
)
def test_path_traversal_in_the_query_is_refused(server, area, query) -> None:
    before = snapshot(area)
    answer = send(server, "GET", "/api/sequence?" + query, None, {TOKEN_HEADER: server.token})
    assert "is not a dataset or sequence name" in assert_refused(server, answer)
    assert snapshot(area) == before


@pytest.mark.parametrize(
    "path",
    [
        "/static/../../etc/passwd",
        "/static/../server.py",
        "/static/../../landmarks/server.py",
        "/static/%2e%2e/%2e%2e/etc/passwd",
        "/static/%2e%2e%2f%2e%2e%2fetc%2fpasswd",
        "/static/%2E%2E%2Fserver.py",
        "/static/..%2f..%2f__init__.py",
        "/static/..%5cserver.py",
        "/static/%2e%2e/init.js",
        "/static//etc/passwd",
        "/static/%2fetc%2fpasswd",
        "/static/.hidden.js",
        "/static/missing.js",
        "/static/app.js%00.css",
    ],
)
def test_static_path_traversal_is_not_served(server, path) -> None:
    answer = send(server, "GET", path)
    body = answer[2]
    assert_refused(server, answer, status=404)
    assert b"root:" not in body and b"import" not in body and b"function" not in body


def test_the_page_needs_the_printed_token(server) -> None:
    for path, headers in (
        ("/", {}),
        ("/index.html", {}),
        ("/?token=", {}),
        ("/?token=wrong", {}),
        (f"/?token={server.token}&token=wrong", {}),
        ("/", {"Cookie": f"fourdface-annotate-{server.port}=wrong"}),
        ("/", {"Cookie": f"fourdface-annotate-{server.port + 1}={server.token}"}),
    ):
        assert "token" in assert_refused(server, send(server, "GET", path, None, headers))
    # the printed URL serves the page with the token and sets the cookie ...
    code, headers, body = send(server, "GET", server.url.split(str(server.port), 1)[1])
    assert code == 200 and headers.get_content_type() == "text/html"
    assert f'<meta name="fourdface-token" content="{server.token}">'.encode() in body
    assert "frame-ancestors 'none'" in headers["Content-Security-Policy"]
    assert headers["X-Frame-Options"] == "DENY"
    cookie = SimpleCookie(headers["Set-Cookie"])[f"fourdface-annotate-{server.port}"]
    assert cookie.value == server.token and cookie["httponly"]
    assert cookie["samesite"] == "Strict" and cookie["path"] == "/"
    # ... which opens the page again without the token in the URL
    code, _, again = send(server, "GET", "/", None, {"Cookie": f"{cookie.key}={cookie.value}"})
    assert code == 200 and again == body
    # the page's own files need no token
    code, headers, script = send(server, "GET", "/static/app.js")
    assert code == 200 and headers.get_content_type() == "text/javascript"
    assert TOKEN_HEADER.encode() in script


def test_api_calls_need_the_token_header(server, area) -> None:
    before = snapshot(area)
    cookie = {"Cookie": f"fourdface-annotate-{server.port}={server.token}"}
    for path, headers in (
        ("/api/sequences", {}),
        ("/api/sequences", {TOKEN_HEADER: ""}),
        ("/api/sequences", {TOKEN_HEADER: server.token[:-1]}),
        ("/api/sequences", {TOKEN_HEADER: server.token + "x"}),
        ("/api/sequences", cookie),  # the cookie alone is not enough
        (f"/api/sequences?token={server.token}", {}),
        ("/api/scheme", {TOKEN_HEADER: server.token.upper()}),
        (f"/api/sequence?dataset=psych&sequence={SEQUENCE}", {}),
    ):
        assert TOKEN_HEADER in assert_refused(server, send(server, "GET", path, None, headers))
    for path in ("/api/render", "/api/pick", "/api/auto"):
        body = json.dumps({"dataset": "psych", "sequence": SEQUENCE, "frame": 0}).encode()
        headers = {"Origin": EVIL, "Content-Type": "text/plain"}
        assert_refused(server, send(server, "POST", path, body, headers))
    assert snapshot(area) == before
    # with the header: answered, from 127.0.0.1 and from localhost
    for host in (server.host, f"localhost:{server.port}", f"LOCALHOST:{server.port}"):
        code, _, body = send(server, "GET", "/api/sequences", None, page_headers(server), host=host)
        assert code == 200 and json.loads(body)["sequences"][0]["sequence"] == SEQUENCE


def test_a_preflight_and_other_methods_are_refused(server, data_root, area) -> None:
    before = snapshot(area)
    preflight = {
        "Origin": EVIL,
        "Access-Control-Request-Method": "POST",
        "Access-Control-Request-Headers": f"content-type,{TOKEN_HEADER.lower()}",
    }
    assert "OPTIONS" in assert_refused(server, send(server, "OPTIONS", "/api/save", b"", preflight))
    for method in ("PUT", "PATCH", "DELETE"):
        answer = send(server, method, "/api/save", save_body(data_root), page_headers(server))
        assert method in assert_refused(server, answer)
    assert snapshot(area) == before


def test_the_pages_own_save_still_writes(server, data_root, area) -> None:
    path = target(data_root)
    original = path.read_bytes()
    frames, points, _ = read_landmark_track(path)
    try:
        for shift, headers in (
            (1.0, page_headers(server)),  # what the page's fetch sends
            (2.0, _with(content_type="application/json; charset=utf-8")(server)),
            (3.0, _with(Origin=None, Referer=server.origin + "/")(server)),  # no Origin
            (4.0, _with(Origin=f"http://localhost:{server.port}")(server)),
        ):
            before = snapshot(area)
            body = json.dumps(
                {
                    "dataset": "psych",
                    "sequence": SEQUENCE,
                    "frame": int(frames[0]),
                    "points": (points[0] + shift).tolist(),
                }
            ).encode()
            code, _, answer = send(server, "POST", "/api/save", body, headers)
            assert code == 200, answer
            assert json.loads(answer)["file"] == str(path)
            saved_frames, saved, _ = read_landmark_track(path)
            assert saved_frames.tolist() == frames.tolist()
            np.testing.assert_allclose(saved[0], points[0] + shift, atol=1e-9)
            after = snapshot(area)  # that file changed, nothing else
            changed = {k for k in before.keys() | after.keys() if before.get(k) != after.get(k)}
            assert changed == {str(path.relative_to(area))}
    finally:
        path.write_bytes(original)


# ---------------------------------------------------------------- the session's own guard
def test_the_session_keeps_files_inside_the_data_root(data_root, area) -> None:
    """A sequence entry that escapes the root (the manifest reader allows none; here built
    by hand) is refused before any file is touched."""
    session = AnnotationSession(data_root)
    good = session.sequence("psych", SEQUENCE)
    for name in ("../../escape", "..", "x/../../y"):
        with pytest.raises(RefusedError):
            session.sequence("psych", name)
    escape = Sequence(dataset="..", sequence="escape", subject="A", n_frames=1, path="x")
    with pytest.raises(RefusedError, match="outside"):
        session.annotation_file(escape)
    outside = area / "outside_frames"
    outside.mkdir(exist_ok=True)
    (outside / "frame_00000.obj").write_text("")
    far = Sequence(
        dataset="psych", sequence="far", subject="A", n_frames=1, path="../outside_frames"
    )
    try:
        with pytest.raises(RefusedError, match="outside"):
            session.frame_path(far, 0)
    finally:
        shutil.rmtree(outside)
    assert session.frame_path(good, 0).is_relative_to(data_root)
