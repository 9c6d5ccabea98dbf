"""The browser landmarking tool behind ``fourdface annotate DATA_ROOT`` (thesis 5.5.3).

The thesis annotated one frame per sequence in Blender (5.5.3) after a projected 2D tool
proved too slow and too limiting (5.5.2). This tool keeps what made the 3D approach work,
full control of the view (rotate, zoom, pan) while the 28 points are placed in scheme
order, and needs nothing but a browser: a local HTTP server (standard library,
``127.0.0.1`` only) serves one page and a small JSON API.

Rendering happens on the server, through the library's rendering core
(:mod:`fourdface.render.gl`: the one shared EGL context, Mesa's llvmpipe where there is no
GPU, and its textured-mesh program): each view change renders the textured frame into a
colour buffer and the program's *face-id buffer* (``gl_PrimitiveID``) and returns a
JPEG plus the screen positions and visibility of the landmarks. A click is turned into a
surface point by reading the face id under the cursor and intersecting the viewing ray
with that triangle (exact barycentric coordinates, so the saved point lies on the mesh).
The page needs no WebGL, which makes it work the same in a headless browser without a
GPU. The frame on the GPU is :class:`fourdface.landmarks.view.FrameView`, the state and
files :class:`fourdface.landmarks.session.AnnotationSession`; this module is the server.

Which mesh is shown
    The frame's raw OBJ from the data root (always there), or with ``--clean-dir`` the
    cleaned frame the workflow wrote (``work/<preset>/clean``), following ``qc.csv``'s
    ``source_chunk/source_frame`` for a replaced frame. Cleaning never moves a vertex, so
    points placed on either lie on the same surface in the same millimetre coordinates.

What is saved
    ``annotations/<dataset>/<sequence>.csv`` in the data root, the format the pipeline
    reads (:func:`fourdface.io.landmarks.write_landmark_track` with one frame: columns
    ``frame, landmark, x, y, z``), written to a temporary file in the same folder, read
    back and checked, then renamed over the old file (atomic). Opening the sequence again
    resumes from it.

The automatic initialisation
    :func:`fourdface.landmarks.initialise_landmarks` from a reference: ``--reference`` OBJ
    with ``--reference-landmarks`` CSV, or else the annotated frame of another sequence of
    the data root (the same subject's first, if there is one), or, while nothing is
    annotated, the synthetic template face
    (:func:`fourdface.landmarks.init.template_reference`). Its points appear as proposals
    (drawn hollow) to accept or correct; only unplaced landmarks are filled.

API (all JSON)
    ``GET /api/scheme``, ``GET /api/sequences``, ``GET /api/sequence?dataset=&sequence=``,
    ``POST /api/render``, ``POST /api/pick``, ``POST /api/auto``, ``POST /api/save``.

Who may call it
    Listening on ``127.0.0.1`` only keeps other machines out, but not the other web pages
    open in the same browser: any of them can send requests to a loopback port (a form or
    a ``text/plain`` "simple" request needs no CORS preflight), and a page whose name is
    rebound to 127.0.0.1 (DNS rebinding) can even read the answers. As Jupyter does, the
    server therefore checks every request:

    - ``Host`` must be the server's own address: ``127.0.0.1:PORT`` or ``localhost:PORT``
      (it listens on IPv4 only, so ``[::1]`` never reaches it). A rebound name fails here.
    - A token, new at every start (:func:`secrets.token_urlsafe`), is part of the URL the
      server prints when it starts: ``http://127.0.0.1:PORT/?token=...``. The page is
      served only with that token, in the query or in the cookie ``fourdface-annotate-PORT``
      that opening the URL sets (``HttpOnly``, ``SameSite=Strict``; it lets ``/`` be
      reopened in the same browser). The served page holds the token in
      ``<meta name="fourdface-token">`` and its script removes it from the address bar.
    - Every API call (``/api/...``, ``GET`` or ``POST``) must send the token in the header
      ``X-FourDFace-Token``; the cookie alone is not enough. Only the page's own script
      sets it: another origin cannot read the token, and sending a custom header from
      another origin needs a CORS preflight, which is refused (the server never sends CORS
      headers).
    - Every ``POST`` (the state-changing requests) must also carry an ``Origin`` (without
      one, a ``Referer``) of this server, ``http://127.0.0.1:PORT`` or
      ``http://localhost:PORT``, and ``Content-Type: application/json``.
    - ``dataset`` and ``sequence`` must be manifest names (letters, digits, ``_``, ``-``),
      and every frame read and annotation written must lie inside the data root (or the
      ``--clean-dir``); a static file is one of the page's own files, named without a path.

    A refusal answers ``403`` with a JSON body ``{"error": "refused: ...", "refused":
    true}`` (``404`` for a static path that is not one of the page's files), is logged as
    a warning and reads or writes no file. Every answer forbids framing
    (``frame-ancestors 'none'``), so no other page can overlay the tool to steer clicks.
"""

from __future__ import annotations

import hmac
import html
import json
import logging
import re
import secrets
from concurrent.futures import ThreadPoolExecutor
from http import HTTPStatus
from http.cookies import CookieError, SimpleCookie
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, unquote, urlsplit

import numpy as np

from fourdface.errors import FourDFaceError
from fourdface.io.landmarks import (
    landmark_scheme,
)
from fourdface.landmarks.errors import AnnotateError, RefusedError
from fourdface.landmarks.session import AnnotationSession, check_name
from fourdface.landmarks.view import ViewParams
from fourdface.synth.chart import LANDMARK_ST

log = logging.getLogger(__name__)
STATIC = "landmarks/static"
"""The page's files inside the ``fourdface`` package."""
_CONTENT_TYPES = {".html": "text/html", ".js": "text/javascript", ".css": "text/css"}
_STATIC_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*\.(?:html|js|css)")
"""A static file's name: no folder, no dot-dot, one of the served suffixes."""
TOKEN_HEADER = "X-FourDFace-Token"
"""The request header every API call carries the session's token in."""
TOKEN_META = "__FOURDFACE_TOKEN__"
"""The placeholder in ``index.html`` the server replaces with the token."""
MAX_BODY = 16 * 1024 * 1024
"""The largest request body accepted, bytes."""
_SECURITY_HEADERS = {
    "Content-Security-Policy": (
        "default-src 'self'; img-src 'self' data:; object-src 'none'; base-uri 'none'; "
        "form-action 'none'; frame-ancestors 'none'"
    ),
    "X-Frame-Options": "DENY",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "same-origin",
}


def scheme_payload() -> dict[str, Any]:
    """The scheme for the page: names, groups, descriptions and diagram positions.

    The diagram places each landmark at its point of the synthetic generator's canonical
    face chart (:data:`fourdface.synth.chart.LANDMARK_ST`, a frontal layout of the face in
    -1..1), so it shows where each point goes on a schematic frontal face.
    """
    scheme = landmark_scheme()
    return {
        "landmarks": [
            {
                "index": int(row["index"]),
                "name": row["name"],
                "group": row["group"],
                "description": row["description"],
                "diagram": [float(LANDMARK_ST[i, 0]), float(LANDMARK_ST[i, 1])],
            }
            for i, row in scheme.iterrows()
        ]
    }


def _static(name: str) -> bytes | None:
    """A file of the page (``index.html``, ``app.js``, ...), or ``None`` for any other name
    (a path, ``..``, a file that is not there): never a file outside the static folder."""
    if not _STATIC_NAME.fullmatch(name):
        return None
    folder = resources.files("fourdface") / STATIC
    if name not in {entry.name for entry in folder.iterdir() if entry.is_file()}:
        return None
    return (folder / name).read_bytes()


def _post(session: AnnotationSession, path: str, body: dict[str, Any]) -> Any:
    """The JSON answer to ``POST path`` (runs on the session's one GL thread)."""
    dataset, sequence = str(body.get("dataset", "")), str(body.get("sequence", ""))
    frame = int(body.get("frame", 0))
    if path == "/api/render":
        view, _ = session.view(dataset, sequence, frame)
        points = body.get("points") or []
        array = np.array(
            [p if p is not None else [np.nan] * 3 for p in points], dtype=np.float64
        ).reshape(-1, 3)
        return view.render(ViewParams.from_json(body.get("view")), array)
    if path == "/api/pick":
        view, _ = session.view(dataset, sequence, frame)
        params = ViewParams.from_json(body.get("view"))
        return {"hit": view.pick(params, float(body["x"]), float(body["y"]))}
    if path == "/api/auto":
        return session.auto(dataset, sequence, frame)
    if path == "/api/save":
        return session.save(dataset, sequence, frame, body.get("points"))
    raise FileNotFoundError(f"no such call {path}")


def _get(session: AnnotationSession, path: str, query: dict[str, str]) -> Any:
    """The JSON answer to ``GET path`` (runs on the session's one GL thread)."""
    if path == "/api/scheme":
        return scheme_payload()
    if path == "/api/sequences":
        return {"root": str(session.root), "sequences": session.sequences()}
    if path == "/api/sequence":
        return session.open(query.get("dataset", ""), query.get("sequence", ""))
    raise FileNotFoundError(f"no such page {path}")


def make_handler(
    session: AnnotationSession, worker: ThreadPoolExecutor, token: str
) -> type[BaseHTTPRequestHandler]:
    """The request handler class serving ``session`` to callers that hold ``token``.

    Connections are handled on threads of their own (a browser's idle pre-connections
    cannot block the page), but every API call runs on ``worker``, one thread, which owns
    the OpenGL context and the session's state. What a request must carry is in the
    module's docstring ("Who may call it"); the checks run before anything is read.
    """

    class Handler(BaseHTTPRequestHandler):
        server_version = "fourdface-annotate"
        _body_read = False  # set once a request's body has been read

        def log_message(self, format: str, *args: Any) -> None:
            log.debug("%s " + format, self.address_string(), *args)

        def parse_request(self) -> bool:
            self._body_read = False  # a new request on the connection
            return super().parse_request()

        # -- answers ------------------------------------------------------------------
        def _send(
            self,
            status: int,
            body: bytes,
            content_type: str,
            headers: dict[str, str] | None = None,
        ) -> None:
            self.send_response(status)
            self.send_header("Content-Type", content_type)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            for name, value in {**_SECURITY_HEADERS, **(headers or {})}.items():
                self.send_header(name, value)
            self.end_headers()
            self.wfile.write(body)

        def _json(
            self,
            payload: Any,
            status: int = HTTPStatus.OK,
            headers: dict[str, str] | None = None,
        ) -> None:
            body = json.dumps(payload).encode("utf-8")
            self._send(status, body, "application/json", headers)

        def _refuse(self, reason: str, status: int = HTTPStatus.FORBIDDEN) -> None:
            """Answer a refused request (nothing read or written) and log it."""
            log.warning(
                "refused %s %r from %s: %s",
                self.command,
                self.path[:300],
                self.client_address[0],
                reason,
            )
            # the body is read (a small one) only to be dropped: closing a socket with
            # unread data resets the connection and could lose the answer
            try:
                length = int(self.headers.get("Content-Length") or 0)
            except ValueError:
                length = 0
            if 0 < length <= 1 << 20 and not self._body_read:
                self.rfile.read(length)
            self._body_read = True
            self.close_connection = True
            self._json(
                {"error": f"refused: {reason}", "refused": True},
                status,
                {"Connection": "close"},
            )

        def _answer(self, job: Any) -> None:
            try:
                self._json(worker.submit(job).result())
            except FileNotFoundError as exc:
                self._json({"error": str(exc)}, HTTPStatus.NOT_FOUND)
            except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
                problem = AnnotateError(f"bad request to {urlsplit(self.path).path}: {exc}")
                self._json({"error": str(problem)}, HTTPStatus.BAD_REQUEST)
            except RefusedError as exc:
                self._refuse(str(exc))
            except FourDFaceError as exc:
                self._json({"error": str(exc)}, HTTPStatus.BAD_REQUEST)

        # -- checks -------------------------------------------------------------------
        def _own_hosts(self) -> set[str]:
            port = self.server.server_address[1]
            return {f"127.0.0.1:{port}", f"localhost:{port}"}

        def _host_problem(self) -> str | None:
            hosts = self.headers.get_all("Host") or []
            if len(hosts) != 1:
                return f"expected one Host header, got {len(hosts)}"
            own = sorted(self._own_hosts())
            if hosts[0].strip().lower() not in own:
                return f"Host {hosts[0]!r} is not this server ({' or '.join(own)})"
            return None

        def _token_ok(self, given: str | None) -> bool:
            if not given:
                return False
            return hmac.compare_digest(given.encode("utf-8", "replace"), token.encode("ascii"))

        def _api_token_problem(self) -> str | None:
            given = self.headers.get_all(TOKEN_HEADER) or []
            if not given:
                return f"no {TOKEN_HEADER} header (open the URL with ?token= printed at start)"
            if len(given) != 1 or not self._token_ok(given[0]):
                return f"wrong {TOKEN_HEADER}"
            return None

        def _cookie_token(self) -> str | None:
            cookie = SimpleCookie()
            try:
                cookie.load("; ".join(self.headers.get_all("Cookie") or []))
            except CookieError:
                return None
            morsel = cookie.get(_cookie_name(self.server.server_address[1]))
            return morsel.value if morsel is not None else None

        def _origin_problem(self) -> str | None:
            own = self._own_hosts()
            origins = self.headers.get_all("Origin") or []
            if origins:
                origin = origins[0].strip().lower()
                if len(origins) == 1 and origin in {f"http://{h}" for h in own}:
                    return None
                return f"Origin {origins[0]!r} is not this server's"
            referer = self.headers.get("Referer")
            if referer is None:
                return "a POST needs an Origin or Referer of this server"
            parts = urlsplit(referer.strip())
            if parts.scheme.lower() == "http" and parts.netloc.lower() in own:
                return None
            return f"Referer {referer[:200]!r} is not this server's"

        def _content_type_problem(self) -> str | None:
            raw = self.headers.get("Content-Type")
            if raw is None or raw.split(";", 1)[0].strip().lower() != "application/json":
                return f"Content-Type {raw!r} is not application/json"
            return None

        # -- methods ------------------------------------------------------------------
        def do_GET(self) -> None:
            problem = self._host_problem()
            if problem:
                self._refuse(problem)
                return
            url = urlsplit(self.path)
            if url.path in ("/", "/index.html"):
                self._page(url.query)
            elif url.path.startswith("/static/"):
                name = unquote(url.path[len("/static/") :])
                body = _static(name)
                if body is None:
                    self._refuse(f"no such file {url.path!r}", HTTPStatus.NOT_FOUND)
                    return
                content_type = _CONTENT_TYPES[Path(name).suffix]
                self._send(HTTPStatus.OK, body, content_type)
            elif url.path == "/favicon.ico":
                self._send(HTTPStatus.NO_CONTENT, b"", "image/x-icon")
            elif url.path.startswith("/api/"):
                problem = self._api_token_problem()
                if problem:
                    self._refuse(problem)
                    return
                query = {k: v[0] for k, v in parse_qs(url.query).items()}
                try:
                    check_name("dataset", query.get("dataset", ""))
                    check_name("sequence", query.get("sequence", ""))
                except RefusedError as exc:
                    self._refuse(str(exc))
                    return
                self._answer(lambda: _get(session, url.path, query))
            else:
                self._json({"error": f"no such page {url.path}"}, HTTPStatus.NOT_FOUND)

        def _page(self, query: str) -> None:
            """The page, for the token in the query (which also sets the cookie) or in
            the cookie."""
            given = parse_qs(query).get("token")
            headers = {}
            if given is not None:
                if len(given) != 1 or not self._token_ok(given[0]):
                    self._refuse("wrong token in the URL")
                    return
                name = _cookie_name(self.server.server_address[1])
                headers["Set-Cookie"] = f"{name}={token}; Path=/; HttpOnly; SameSite=Strict"
            elif not self._token_ok(self._cookie_token()):
                self._refuse(
                    "no token: open the URL with ?token= that `fourdface annotate` printed"
                )
                return
            page = _static("index.html") or b""
            page = page.replace(TOKEN_META.encode(), html.escape(token).encode("ascii"))
            self._send(HTTPStatus.OK, page, "text/html; charset=utf-8", headers)

        def do_POST(self) -> None:
            problem = (
                self._host_problem()
                or self._api_token_problem()
                or self._origin_problem()
                or self._content_type_problem()
            )
            if problem:
                self._refuse(problem)
                return
            path = urlsplit(self.path).path
            try:
                length = int(self.headers.get("Content-Length", "0"))
                if not 0 <= length <= MAX_BODY:
                    raise ValueError(f"Content-Length {length} outside 0..{MAX_BODY}")
                raw, self._body_read = self.rfile.read(length), True
                body = json.loads(raw or b"{}")
            except (ValueError, json.JSONDecodeError) as exc:
                self.close_connection = True
                self._json({"error": f"bad request to {path}: {exc}"}, HTTPStatus.BAD_REQUEST)
                return
            if not isinstance(body, dict):
                self._json(
                    {"error": f"bad request to {path}: the body must be a JSON object"},
                    HTTPStatus.BAD_REQUEST,
                )
                return
            try:
                check_name("dataset", str(body.get("dataset", "")))
                check_name("sequence", str(body.get("sequence", "")))
            except RefusedError as exc:
                self._refuse(str(exc))
                return
            self._answer(lambda: _post(session, path, body))

        def _not_allowed(self) -> None:
            self._refuse(f"method {self.command} not allowed (no CORS)")

        do_OPTIONS = do_PUT = do_PATCH = do_DELETE = _not_allowed

    return Handler


def _cookie_name(port: int) -> str:
    """The token cookie of the server on ``port`` (cookies are shared between the ports
    of a host: one name per port)."""
    return f"fourdface-annotate-{port}"


class AnnotateServer(ThreadingHTTPServer):
    """The tool's HTTP server on ``127.0.0.1:port`` (``port=0``: any free port).

    Parameters
    ----------
    session
        What it serves.
    port
        The loopback port.
    token
        The session's token (module docstring, "Who may call it"); ``None`` draws a new
        one (:func:`secrets.token_urlsafe`, 32 bytes).

    API calls run one at a time on one worker thread (the OpenGL context is created and
    used there only); :meth:`server_close` stops it.
    """

    daemon_threads = True

    def __init__(
        self, session: AnnotationSession, port: int = 8765, *, token: str | None = None
    ) -> None:
        self.token = token if token else secrets.token_urlsafe(32)
        if not re.fullmatch(r"[A-Za-z0-9_-]{16,}", self.token):
            raise AnnotateError("the token must be 16 or more letters, digits, '_' or '-'")
        self.worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="fourdface-annotate-gl")
        self.session = session
        super().__init__(("127.0.0.1", port), make_handler(session, self.worker, self.token))

    @property
    def port(self) -> int:
        """The port it listens on."""
        return int(self.server_address[1])

    @property
    def url(self) -> str:
        """The URL to open: the page with the token."""
        return f"http://127.0.0.1:{self.port}/?token={self.token}"

    def server_close(self) -> None:
        super().server_close()
        self.worker.shutdown(wait=True)


def remote_hint(port: int | str) -> str:
    """How to open the tool of a remote machine (it listens on its loopback only): an SSH
    tunnel from one's own machine with the same port on both sides (the server checks
    ``Host``), then the printed URL there."""
    return (
        f"on a remote machine, run `ssh -L {port}:localhost:{port} HOST` on your own "
        "computer (the same port on both sides) and open the URL there"
    )


def serve(
    session: AnnotationSession,
    port: int = 8765,
    *,
    announce: bool = True,
    token: str | None = None,
) -> None:
    """Serve the tool on ``127.0.0.1:port`` until interrupted (``port=0``: any free port).

    With ``announce`` it prints ``fourdface annotate: serving ROOT on URL``, the URL to
    open with the session's token (``http://127.0.0.1:PORT/?token=...``, as Jupyter
    prints its own), and how to reach it from another machine (:func:`remote_hint`);
    ``token=None`` draws a new one. API calls run one at a time on one
    worker thread (the OpenGL context is created and used there only); the page keeps at
    most one render in flight.
    """
    httpd = AnnotateServer(session, port, token=token)
    if announce:
        print(f"fourdface annotate: serving {session.root} on {httpd.url}", flush=True)
        print(f"fourdface annotate: {remote_hint(httpd.port)}", flush=True)
    else:
        log.info("serving %s on http://127.0.0.1:%d/", session.root, httpd.port)
    try:
        httpd.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        httpd.server_close()
