"""The browser landmarking tool (issue #10): its session and API, and the page in Chromium.

The browser test drives the real page in headless Debian Chromium through Selenium and
chromedriver (installed by ``.ci/provision_browser.sh``); it skips, saying why, where
they are absent. It saves a screenshot to ``/tmp/annotate_screenshot.png``.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import urllib.error
import urllib.request
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from browser import headless_chrome
from synthetic_config import micro_raw

from fourdface.cli import build_parser
from fourdface.config import resolve_config, synth_config
from fourdface.errors import FourDFaceError
from fourdface.io.landmarks import N_LANDMARKS, read_landmark_track, read_landmarks
from fourdface.io.manifest import Manifest, annotation_path, frame_files, write_manifest
from fourdface.io.obj import read_obj
from fourdface.landmarks.session import AnnotationSession
from fourdface.landmarks.view import ViewParams
from fourdface.mesh.surface import closest_surface_points
from fourdface.stages.synth import synth_sequence
from fourdface.synth.generate import planned_sequence

ANNOTATED, NEW = "A_D_closed_01", "C_D_open_01"
SCREENSHOT = Path("/tmp/annotate_screenshot.png")


@pytest.fixture(scope="module")
def data_root(tmp_path_factory) -> Path:
    """A data root of two micro synthetic psych sequences; only the first is annotated."""
    config = resolve_config(micro_raw(), "micro")
    config["synth"]["vertices"] = 1500
    root = tmp_path_factory.mktemp("root")
    sequences = [planned_sequence(synth_config(config), "psych", name) for name in (ANNOTATED, NEW)]
    for seq in sequences:
        synth_sequence(
            synth_config(config),
            seq.dataset,
            seq.sequence,
            root / seq.path,
            annotation_path(root, seq),
            root / "truth" / seq.dataset / seq.sequence,
        )
    annotation_path(root, sequences[1]).unlink()
    write_manifest(
        Manifest(fps=config["synth"]["fps"], subjects=["A", "C"], sequences=sequences), root
    )
    return root


def _truth(root: Path, sequence: str, frame: int) -> np.ndarray:
    return read_landmarks(root / "truth" / "psych" / sequence / "landmarks.csv", frame=frame)


# ---------------------------------------------------------------- session and API, no browser
def test_pick_returns_the_surface_point_under_a_projected_pixel(data_root) -> None:
    session = AnnotationSession(data_root)
    view, path = session.view("psych", NEW, 0)
    mesh = read_obj(path, load_texture=False)
    truth = _truth(data_root, NEW, 0)
    # the centroids of the faces under the true landmarks: points well inside a triangle
    faces = closest_surface_points(truth, mesh.vertices, mesh.faces)[0].face
    on_surface = mesh.vertices[mesh.faces[faces]].mean(axis=1)
    for params in (
        ViewParams(),
        ViewParams(yaw=25, pitch=-10, zoom=1.6, pan_x=0.1, width=500, height=400),
    ):
        rendered = view.render(params, on_surface)
        assert rendered["image"].startswith("data:image/jpeg;base64,")
        front = [k for k, p in enumerate(rendered["projected"]) if p[2]]
        assert len(front) >= 20  # a frontal-ish view sees most landmarks
        for k in front:
            x, y, _ = rendered["projected"][k]
            hit = view.pick(params, x, y)
            assert hit is not None
            # the picked point is on the mesh and projects back onto the same pixel (exactly,
            # unless the ray meets a sliver thinner than a pixel, which the id buffer misses)
            assert (
                closest_surface_points(np.array([hit["point"]]), mesh.vertices, mesh.faces)[1][0]
                < 1e-6
            )
            back = view.project(params, np.array([hit["point"]]))[0]
            assert np.hypot(back[0] - x, back[1] - y) < 0.5
    # the background has no surface
    assert view.pick(ViewParams(), 1.0, 1.0) is None


def test_save_is_atomic_in_the_pipeline_format_and_reopening_resumes(data_root) -> None:
    session = AnnotationSession(data_root)
    status = {(r["dataset"], r["sequence"]): r["annotated"] for r in session.sequences()}
    assert status == {("psych", ANNOTATED): True, ("psych", NEW): False}
    opened = session.open("psych", NEW)
    assert opened["status"] == "new" and opened["points"] == [None] * N_LANDMARKS
    truth = _truth(data_root, NEW, 3)
    points = truth.tolist()
    with pytest.raises(FourDFaceError, match=r"1 landmark.*not placed yet: chin"):
        session.save("psych", NEW, 3, [*points[:-1], None])
    target = annotation_path(data_root, session.sequence("psych", NEW))
    assert not target.exists()
    try:
        session.save("psych", NEW, 3, points)
        frames, saved, _ = read_landmark_track(target)
        assert frames.tolist() == [3]
        np.testing.assert_allclose(saved[0], truth)
        assert [p.name for p in target.parent.iterdir() if p.name.startswith(".")] == []
        reopened = session.open("psych", NEW)
        assert reopened["status"] == "saved" and reopened["frame"] == 3
        np.testing.assert_allclose(reopened["points"], truth)
        with pytest.raises(FourDFaceError, match=r"frames 0\.\.9, not 12"):
            session.save("psych", NEW, 12, points)
        with pytest.raises(FourDFaceError, match="no sequence psych/nope"):
            session.open("psych", "nope")
    finally:
        target.unlink(missing_ok=True)


def test_auto_initialisation_starts_from_another_annotated_sequence(data_root) -> None:
    session = AnnotationSession(data_root)
    proposal = session.auto("psych", NEW, 0)
    assert proposal["diagnostics"]["init_reference"] == f"psych/{ANNOTATED} frame 0"
    truth = _truth(data_root, NEW, 0)
    iod = np.linalg.norm(truth[4] - truth[0])
    error = np.linalg.norm(np.asarray(proposal["points"]) - truth, axis=1)
    assert np.median(error) < 0.1 * iod
    # the only annotated sequence is itself: the synthetic template face is the reference
    alone = session.auto("psych", ANNOTATED, 0)
    assert alone["diagnostics"]["init_reference"] == "the synthetic template face"
    truth = _truth(data_root, ANNOTATED, 0)
    error = np.linalg.norm(np.asarray(alone["points"]) - truth, axis=1)
    assert np.median(error) < 0.1 * np.linalg.norm(truth[4] - truth[0])


def test_cleaned_frames_are_shown_where_the_workflow_wrote_them(data_root, tmp_path) -> None:
    clean = tmp_path / "clean"
    chunk = clean / "psych" / NEW / "0000"
    chunk.mkdir(parents=True)
    raw = frame_files(data_root, AnnotationSession(data_root).sequence("psych", NEW))
    for k in (0, 1):
        shutil.copy(raw[k], chunk / raw[k].name)
    # frame 2 failed cleaning and is replaced by frame 1 (thesis 4.7)
    (clean / "psych" / NEW / "qc.csv").write_text(
        "frame,chunk,ok,source_frame,source_chunk\n0,0000,True,0,0000\n"
        "1,0000,True,1,0000\n2,0000,False,1,0000\n"
    )
    session = AnnotationSession(data_root, clean_dir=clean)
    seq = session.sequence("psych", NEW)
    assert session.frame_path(seq, 0) == chunk / "frame_00000.obj"
    assert session.frame_path(seq, 2) == chunk / "frame_00001.obj"
    assert session.frame_path(seq, 3) == raw[3]  # not cleaned: the raw frame
    other = session.sequence("psych", ANNOTATED)
    assert session.frame_path(other, 0) == frame_files(data_root, other)[0]
    with pytest.raises(FourDFaceError, match=r"has frames 0\.\.9, not 10"):
        session.frame_path(seq, 10)


def test_cli_parses_annotate() -> None:
    args = build_parser().parse_args(["annotate", "root", "--port", "0"])
    assert args.func.__name__ == "cmd_annotate" and args.port == 0 and args.clean_dir is None


# ---------------------------------------------------------------- the page in Chromium
@dataclass(frozen=True)
class Server:
    """A running ``fourdface annotate``: the URL it printed, its origin and its token."""

    url: str  # http://127.0.0.1:PORT/?token=...
    base: str  # http://127.0.0.1:PORT/
    token: str


@pytest.fixture
def server(data_root):
    process = subprocess.Popen(
        [sys.executable, "-m", "fourdface.cli", "annotate", str(data_root), "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        line = process.stdout.readline()
        assert "serving" in line, line + process.stdout.read()
        url = line.strip().rsplit(" ", 1)[-1]
        base, _, token = url.partition("?token=")
        assert base.startswith("http://127.0.0.1:") and len(token) >= 32, url
        yield Server(url, base, token)
    finally:
        process.terminate()
        process.wait(timeout=10)


@pytest.fixture
def browser(tmp_path):
    with headless_chrome(tmp_path / "profile", "1500,900", flags=["--disable-quic"]) as chrome:
        yield chrome


def _call(server: Server, path: str, body: bytes | None = None) -> tuple[int, dict]:
    """An API call as the page makes it: the token header; a POST with JSON from the page's
    own origin (test_landmarks_server_security.py sends the ones that are refused)."""
    headers = {"X-FourDFace-Token": server.token}
    if body is not None:
        headers |= {"Content-Type": "application/json", "Origin": server.base.rstrip("/")}
    request = urllib.request.Request(
        server.base + path, data=body, headers=headers, method="GET" if body is None else "POST"
    )
    try:
        with urllib.request.urlopen(request, timeout=30) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as error:
        return error.code, json.loads(error.read())


def test_the_http_api_answers_and_names_bad_requests(server) -> None:
    status, listing = _call(server, "api/sequences")
    assert status == 200 and len(listing["sequences"]) == 2
    status, scheme = _call(server, "api/scheme")
    assert status == 200 and len(scheme["landmarks"]) == N_LANDMARKS
    with urllib.request.urlopen(server.url, timeout=30) as response:
        page = response.read().decode()
    assert "fourdface annotate" in page and "/static/app.js" in page
    assert f'<meta name="fourdface-token" content="{server.token}">' in page
    open_new = json.dumps({"dataset": "psych", "sequence": NEW, "frame": 0})
    status, answer = _call(server, "api/save", open_new.encode())
    assert status == 400 and "expected 28 landmarks" in answer["error"]
    status, answer = _call(server, "api/pick", b"{not json")
    assert status == 400 and "bad request to /api/pick" in answer["error"]
    status, answer = _call(server, "api/render", json.dumps({"dataset": "x"}).encode())
    assert status == 400 and "no sequence x/" in answer["error"]
    status, answer = _call(server, "api/nothing")
    assert status == 404


def _wait(browser, condition: str, timeout: float = 60.0):
    """Wait until the page is idle and the JS ``condition`` holds; returns its value."""
    from selenium.webdriver.support.ui import WebDriverWait

    script = f"return (window.fourdface && window.fourdface.idle() && ({condition})) || null;"
    return WebDriverWait(browser, timeout, poll_frequency=0.05).until(
        lambda d: d.execute_script(script)
    )


def _state(browser) -> dict:
    return browser.execute_script("return window.fourdface.state();")


def _click(browser, x: float, y: float) -> None:
    from selenium.webdriver import ActionChains

    image = browser.find_element("id", "view")
    ActionChains(browser).move_to_element_with_offset(
        image, int(x) - 320, int(y) - 320
    ).click().perform()


def _drag(browser, start: tuple[int, int], end: tuple[int, int]) -> None:
    from selenium.webdriver import ActionChains

    image = browser.find_element("id", "view")
    chain = ActionChains(browser).move_to_element_with_offset(image, start[0] - 320, start[1] - 320)
    chain.click_and_hold()
    for step in (1, 2, 3, 4):
        chain.move_to_element_with_offset(
            image,
            start[0] - 320 + (end[0] - start[0]) * step // 4,
            start[1] - 320 + (end[1] - start[1]) * step // 4,
        )
    chain.release().perform()


def _project(mesh, point: np.ndarray) -> np.ndarray:
    """Pixel of a model point in the page's default 640 x 640 view (the camera re-derived
    here: orthographic along -z, centred on the mesh's bounding box, 1.02 x its radius)."""
    corners = mesh.vertices[np.unique(mesh.faces)]
    centre = 0.5 * (corners.min(axis=0) + corners.max(axis=0))
    radius = np.linalg.norm(corners - centre, axis=1).max() * 1.02
    q = (point - centre) / radius
    return np.array([(q[0] + 1) * 320, (1 - q[1]) * 320])


def test_annotate_a_sequence_in_the_browser(data_root, server, browser) -> None:
    browser.get(server.url)  # the URL the server printed, with its token
    _wait(browser, "document.querySelectorAll('#sequences tbody tr').length == 2")
    assert browser.current_url == server.base  # the page took the token out of the URL
    rows = browser.find_elements("css selector", "#sequences tbody tr")
    status = {
        r.find_elements("tag name", "td")[0].text: r.find_elements("tag name", "td")[2].text
        for r in rows
    }
    assert status == {f"psych/{ANNOTATED}": "annotated", f"psych/{NEW}": "to do"}
    rows[1].click()
    _wait(
        browser, "window.fourdface.state().seq && window.fourdface.state().projected !== undefined"
    )
    state = _state(browser)
    assert state["seq"]["sequence"] == NEW and state["current"] == 0
    assert all(p is None for p in state["points"])

    # where the true landmarks appear: click near the first three, in scheme order
    session = AnnotationSession(data_root)
    mesh = read_obj(frame_files(data_root, session.sequence("psych", NEW))[0], load_texture=False)
    truth = _truth(data_root, NEW, 0)
    # (at the centroid of the face under each: the true point may sit on a hole's rim)
    faces = closest_surface_points(truth, mesh.vertices, mesh.faces)[0].face
    centroids = mesh.vertices[mesh.faces[faces]].mean(axis=1)
    clicks = {k: np.round(_project(mesh, centroids[k])).astype(int) for k in range(3)}
    for k in range(3):
        _click(browser, *clicks[k])
        _wait(browser, f"window.fourdface.state().states[{k}] == 'placed'")
    state = _state(browser)
    assert state["states"][:4] == ["placed", "placed", "placed", "none"] and state["current"] == 3

    # saving before all 28 are placed is refused, and nothing is written
    browser.find_element("id", "save").click()
    _wait(browser, "document.getElementById('status').textContent.startsWith('not saved')")
    assert "25 landmark(s) not placed" in browser.find_element("id", "status").text
    target = data_root / "annotations" / "psych" / f"{NEW}.csv"
    assert not target.exists()

    # the automatic initialisation proposes the other 25, keeping the placed three
    before = _state(browser)["points"][:3]
    browser.find_element("id", "auto").click()
    _wait(browser, "window.fourdface.state().states.every(s => s != 'none')", timeout=120)
    state = _state(browser)
    assert state["states"][:3] == ["placed"] * 3 and set(state["states"][3:]) == {"auto"}
    assert state["points"][:3] == before

    # move landmark 1 by dragging it; delete landmark 2 and place it again elsewhere
    marker = np.round(state["projected"][1][:2]).astype(int)
    clicks[1] = marker + np.array([9, 6])
    _drag(browser, tuple(marker), tuple(clicks[1]))
    _wait(browser, f"window.fourdface.state().points[1][0] != {before[1][0]!r}")
    row = browser.find_elements("css selector", "#landmarks li")[2]
    row.find_element("css selector", "button.delete").click()
    _wait(
        browser,
        "window.fourdface.state().states[2] == 'none' && window.fourdface.state().current == 2",
    )
    clicks[2] = clicks[2] + np.array([-5, 4])
    _click(browser, *clicks[2])
    _wait(browser, "window.fourdface.state().states[2] == 'placed'")

    # a rotation is a view change: the page renders it
    renders = len(browser.execute_script("return window.fourdface.stats.renders;"))
    _drag(browser, (40, 600), (120, 590))
    _wait(browser, "window.fourdface.state().view.yaw != 0")
    stats = browser.execute_script("return window.fourdface.stats;")
    assert len(stats["renders"]) > renders
    browser.find_element("id", "reset-view").click()
    _wait(browser, "window.fourdface.state().view.yaw == 0")

    browser.find_element("id", "save").click()
    _wait(browser, "document.getElementById('status').textContent.startsWith('saved')")
    state = _state(browser)
    # "Frame landmarks" zooms onto them: they then fill the middle of the view
    browser.find_element("id", "frame-landmarks").click()
    _wait(browser, "window.fourdface.state().view.zoom > 1.5")
    framed = np.array([p[:2] for p in _state(browser)["projected"]])
    span = framed.max(axis=0) - framed.min(axis=0)
    assert 0.5 * 640 < span.max() < 0.7 * 640
    assert np.all(np.abs(0.5 * (framed.max(axis=0) + framed.min(axis=0)) - 320) < 10)
    browser.save_screenshot(str(SCREENSHOT))

    # the file holds the page's points, in the pipeline's format, for the frame shown
    frames, saved, _ = read_landmark_track(target)
    assert frames.tolist() == [0]
    np.testing.assert_allclose(saved[0], np.asarray(state["points"]), rtol=0, atol=1e-9)
    # the clicked and dragged points lie on the surface, under the pixels clicked
    _, distance = closest_surface_points(saved[0], mesh.vertices, mesh.faces)
    assert distance.max() < 1e-5
    for k, pixel in clicks.items():
        assert np.hypot(*(_project(mesh, saved[0, k]) - (pixel + 0.0))) < 1.0, (k, pixel)
    # and the list now says so
    _wait(browser, "document.querySelectorAll('#sequences tbody tr td.annotated').length == 2")

    # reopening resumes from the file (the page at / again: the cookie holds the token)
    browser.refresh()
    _wait(browser, "document.querySelectorAll('#sequences tbody tr').length == 2")
    browser.find_elements("css selector", "#sequences tbody tr")[1].click()
    _wait(browser, "window.fourdface.state().seq && window.fourdface.state().points[0] !== null")
    resumed = _state(browser)
    np.testing.assert_allclose(np.asarray(resumed["points"]), saved[0], atol=1e-9)
    assert set(resumed["states"]) == {"placed"}
    ms = [r["ms"] for r in stats["renders"]]
    print(f"\nbrowser round trip per view change: median {np.median(ms):.0f} ms over {len(ms)}")
    assert np.median(ms) < 1000.0
    target.unlink()


def _serve_page(html: str):
    """A second origin on the loopback (another port): a stdlib server of one page."""
    import http.server
    import threading

    class Page(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            body = html.encode()
            self.send_response(200)
            self.send_header("Content-Type", "text/html; charset=utf-8")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args) -> None:
            pass

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Page)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    return httpd


def test_another_page_in_the_browser_cannot_save(data_root, server, browser) -> None:
    """Issue #22: a page of another origin, in the browser that holds the tool's cookie,
    sends what it can (a no-cors text/plain POST, a POST with a guessed token header, a
    text/plain form): none of it reaches the file, and it cannot read the API."""
    target = annotation_path(data_root, AnnotationSession(data_root).sequence("psych", ANNOTATED))
    before = target.read_bytes()
    frames, points, _ = read_landmark_track(target)
    body = json.dumps(
        {
            "dataset": "psych",
            "sequence": ANNOTATED,
            "frame": int(frames[0]),
            "points": (points[0] + 1.0).tolist(),
        }
    )
    browser.get(server.url)  # the annotator has the tool open: its cookie is set
    _wait(browser, "document.querySelectorAll('#sequences tbody tr').length == 2")
    attacker = _serve_page(
        f"""<!doctype html><html><body>
<form id="form" method="POST" action="{server.base}api/save" enctype="text/plain">
<input name='{body[:-1]}, "x": "' value='"}}'></form>
<script>
const body = {json.dumps(body)};
window.results = {{}};
(async () => {{
  try {{
    await fetch("{server.base}api/save", {{method: "POST", mode: "no-cors",
      credentials: "include", headers: {{"Content-Type": "text/plain"}}, body}});
    window.results.simple = "sent";
  }} catch (err) {{ window.results.simple = "error"; }}
  try {{
    const r = await fetch("{server.base}api/save", {{method: "POST", credentials: "include",
      headers: {{"Content-Type": "application/json", "X-FourDFace-Token": "guess"}}, body}});
    window.results.preflighted = "status " + r.status;
  }} catch (err) {{ window.results.preflighted = "blocked"; }}
  try {{
    const r = await fetch("{server.base}api/sequences", {{credentials: "include"}});
    window.results.read = await r.text();
  }} catch (err) {{ window.results.read = "blocked"; }}
  window.results.done = true;
}})();
</script></body></html>"""
    )
    try:
        browser.get(f"http://127.0.0.1:{attacker.server_address[1]}/")
        from selenium.webdriver.support.ui import WebDriverWait

        results = WebDriverWait(browser, 30).until(
            lambda d: d.execute_script(
                "return window.results && window.results.done && window.results"
            )
        )
        assert results["simple"] == "sent"  # it went out (opaque answer) ...
        assert results["preflighted"] == "blocked"  # the preflight is refused
        assert results["read"] == "blocked"  # no CORS headers: nothing to read
        assert target.read_bytes() == before  # ... and changed nothing
        browser.find_element("id", "form").submit()  # a form: the browser shows the refusal
        WebDriverWait(browser, 30).until(lambda d: "refused" in d.page_source)
        assert "refused" in browser.find_element("tag name", "body").text
        assert target.read_bytes() == before
    finally:
        attacker.shutdown()
        attacker.server_close()
