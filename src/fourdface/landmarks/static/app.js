// fourdface annotate: the page of the browser landmarking tool (fourdface.landmarks.server).
// The server renders every view (moderngl) and turns clicks into surface points (face-id
// buffer); this script keeps the annotation state, draws the markers and talks to the API.
"use strict";

const N = 28;
const SIZE = 640;
const DEFAULT_VIEW = { yaw: 0, pitch: 0, zoom: 1, pan_x: 0, pan_y: 0, width: SIZE, height: SIZE };
const PICK_RADIUS = 8; // px: pressing this close to a marker grabs it
const CLICK_SLOP = 3; // px: a press that moves less than this is a click

const app = {
  scheme: [],
  seq: null, // {dataset, sequence, frame, n_frames, file}
  points: new Array(N).fill(null), // [x, y, z] mm or null
  states: new Array(N).fill("none"), // none | placed | auto
  current: 0,
  view: { ...DEFAULT_VIEW },
  projected: [],
  busy: 0,
  pending: false,
  rendering: false,
  stats: { renders: [], picks: [] },
};

const $ = (id) => document.getElementById(id);

// The session's token (the server writes it into the page it serves for the printed
// ?token= URL or the cookie that URL set): every API call sends it in this header.
const TOKEN_HEADER = "X-FourDFace-Token";
const TOKEN = document.querySelector('meta[name="fourdface-token"]')?.content ?? "";
if (new URLSearchParams(window.location.search).has("token")) {
  // keep the token out of the address bar and the history (the cookie reopens the page)
  window.history.replaceState(null, "", window.location.pathname);
}

function setStatus(text, error = false) {
  const el = $("status");
  el.textContent = text;
  el.classList.toggle("error", error);
}

async function api(path, body) {
  app.busy += 1;
  try {
    const headers = { [TOKEN_HEADER]: TOKEN };
    const options = body === undefined ? { headers } : {
      method: "POST",
      headers: { ...headers, "Content-Type": "application/json" },
      body: JSON.stringify(body),
    };
    const response = await fetch(path, { ...options, credentials: "same-origin" });
    const data = await response.json();
    if (!response.ok) throw new Error(data.error || response.statusText);
    return data;
  } finally {
    app.busy -= 1;
  }
}

// ---------------------------------------------------------------- sequences
async function loadSequences() {
  const data = await api("/api/sequences");
  $("root").textContent = data.root;
  const body = $("sequences").querySelector("tbody");
  body.innerHTML = "";
  for (const s of data.sequences) {
    const row = document.createElement("tr");
    row.dataset.dataset = s.dataset;
    row.dataset.sequence = s.sequence;
    row.innerHTML = `<td>${s.dataset}/${s.sequence}</td><td>${s.n_frames}</td>` +
      `<td class="${s.annotated ? "annotated" : "missing"}">${s.annotated ? "annotated" : "to do"}</td>`;
    row.title = s.file;
    row.addEventListener("click", () => openSequence(s.dataset, s.sequence));
    if (app.seq && app.seq.dataset === s.dataset && app.seq.sequence === s.sequence) {
      row.classList.add("selected");
    }
    body.appendChild(row);
  }
}

async function openSequence(dataset, sequence) {
  setStatus(`opening ${dataset}/${sequence} ...`);
  try {
    const data = await api(`/api/sequence?dataset=${encodeURIComponent(dataset)}&sequence=${encodeURIComponent(sequence)}`);
    app.seq = { dataset, sequence, frame: data.frame, n_frames: data.n_frames, file: data.file };
    app.points = data.points.map((p) => (p ? p.slice() : null));
    app.states = app.points.map((p) => (p ? "placed" : "none"));
    app.current = nextUnplaced(0);
    app.view = { ...DEFAULT_VIEW };
    for (const row of $("sequences").querySelectorAll("tbody tr")) {
      row.classList.toggle("selected", row.dataset.dataset === dataset && row.dataset.sequence === sequence);
    }
    $("title").textContent = `${dataset}/${sequence}`;
    const frame = $("frame");
    frame.max = data.n_frames - 1;
    frame.value = data.frame;
    for (const id of ["frame", "auto", "accept", "frame-landmarks", "reset-view", "save"]) $(id).disabled = false;
    setStatus(data.status === "saved"
      ? `resumed ${data.file} (frame ${data.frame}); showing ${data.mesh}`
      : `new annotation of frame ${data.frame}; showing ${data.mesh}`);
    updatePanel();
    await render();
  } catch (err) {
    setStatus(String(err.message || err), true);
  }
}

// ---------------------------------------------------------------- rendering
function request(extra) {
  return { dataset: app.seq.dataset, sequence: app.seq.sequence, frame: app.seq.frame, ...extra };
}

async function render() {
  if (!app.seq) return;
  if (app.rendering) { app.pending = true; return; }
  app.rendering = true;
  try {
    do {
      app.pending = false;
      const start = performance.now();
      const view = { ...app.view };
      const data = await api("/api/render", request({ view, points: app.points }));
      const img = $("view");
      img.src = data.image;
      await img.decode();
      app.projected = data.projected;
      app.renderedView = view;
      drawOverlay();
      app.stats.renders.push({ ms: performance.now() - start, server_ms: data.render_ms });
    } while (app.pending);
  } catch (err) {
    setStatus(String(err.message || err), true);
  } finally {
    app.rendering = false;
  }
}

function svg(tag, attributes) {
  const el = document.createElementNS("http://www.w3.org/2000/svg", tag);
  for (const [k, v] of Object.entries(attributes)) el.setAttribute(k, v);
  return el;
}

function drawOverlay(dragged = null) {
  const overlay = $("overlay");
  overlay.innerHTML = "";
  app.projected.forEach((p, k) => {
    let position = p;
    if (dragged && dragged.index === k) position = [dragged.x, dragged.y, true];
    if (!position || app.states[k] === "none") return;
    const classes = ["marker", app.states[k]];
    if (k === app.current) classes.push("current");
    if (!position[2]) classes.push("hidden");
    overlay.appendChild(svg("circle", { cx: position[0], cy: position[1], r: 5, class: classes.join(" "), "data-index": k }));
    const label = svg("text", { x: position[0] + 7, y: position[1] - 6, class: "marker-label" });
    label.textContent = String(k);
    overlay.appendChild(label);
  });
}

// ---------------------------------------------------------------- landmarks
function nextUnplaced(from) {
  for (let i = 0; i < N; i += 1) {
    const k = (from + i) % N;
    if (app.states[k] === "none") return k;
  }
  return from % N;
}

function setCurrent(k) {
  app.current = k;
  updatePanel();
  drawOverlay();
}

function updatePanel() {
  const lm = app.scheme[app.current];
  if (lm) {
    $("current-index").textContent = `${app.current + 1} of ${N}`;
    $("current-name").textContent = lm.name;
    $("current-description").textContent = lm.description;
  }
  const list = $("landmarks");
  list.innerHTML = "";
  app.scheme.forEach((item, k) => {
    const li = document.createElement("li");
    li.className = `${app.states[k]}${k === app.current ? " current" : ""}`;
    li.dataset.index = k;
    const state = { none: "-", placed: "placed", auto: "proposed" }[app.states[k]];
    li.innerHTML = `${item.name}<span class="state">${state}</span>`;
    if (app.states[k] !== "none") {
      const del = document.createElement("button");
      del.textContent = "delete";
      del.className = "delete";
      del.addEventListener("click", (event) => { event.stopPropagation(); removeLandmark(k); });
      li.querySelector(".state").appendChild(del);
    }
    li.addEventListener("click", () => setCurrent(k));
    list.appendChild(li);
  });
  drawDiagram();
}

function drawDiagram() {
  const diagram = $("diagram");
  diagram.innerHTML = "";
  diagram.appendChild(svg("ellipse", { cx: 0, cy: 0, rx: 0.8, ry: 0.78, class: "face" }));
  app.scheme.forEach((item, k) => {
    const [s, t] = item.diagram;
    const classes = [];
    if (app.states[k] !== "none") classes.push("done");
    if (k === app.current) classes.push("current");
    const dot = svg("circle", { cx: s, cy: -(t - 0.12), r: k === app.current ? 0.045 : 0.025, class: classes.join(" ") });
    const title = svg("title", {});
    title.textContent = `${k}: ${item.name}`;
    dot.appendChild(title);
    diagram.appendChild(dot);
  });
}

function removeLandmark(k) {
  app.points[k] = null;
  app.states[k] = "none";
  app.current = k;
  updatePanel();
  render();
}

async function pick(x, y) {
  const start = performance.now();
  const data = await api("/api/pick", request({ view: { ...app.view }, x, y }));
  app.stats.picks.push(performance.now() - start);
  return data.hit;
}

async function placeAt(x, y) {
  const k = app.current;
  const hit = await pick(x, y);
  if (!hit) { setStatus("no surface under the cursor", true); return; }
  app.points[k] = hit.point;
  app.states[k] = "placed";
  app.current = nextUnplaced(k + 1);
  setStatus(`placed ${app.scheme[k].name}`);
  updatePanel();
  await render();
}

async function moveTo(k, x, y) {
  const hit = await pick(x, y);
  if (hit) {
    app.points[k] = hit.point;
    app.states[k] = "placed";
    setStatus(`moved ${app.scheme[k].name}`);
  } else {
    setStatus("no surface there; the point stays", true);
  }
  updatePanel();
  await render();
}

// ---------------------------------------------------------------- mouse
function localPosition(event) {
  const rect = $("viewer").getBoundingClientRect();
  return [event.clientX - rect.left, event.clientY - rect.top];
}

function markerAt(x, y) {
  let best = -1;
  let bestDistance = PICK_RADIUS;
  app.projected.forEach((p, k) => {
    if (!p || !p[2] || app.states[k] === "none") return;
    const d = Math.hypot(p[0] - x, p[1] - y);
    if (d <= bestDistance) { best = k; bestDistance = d; }
  });
  return best;
}

let drag = null;

function onDown(event) {
  if (!app.seq) return;
  event.preventDefault();
  const [x, y] = localPosition(event);
  const marker = markerAt(x, y);
  let mode = "rotate";
  if (marker >= 0 && event.button === 0 && !event.shiftKey) mode = "move";
  else if (event.button === 2 || event.shiftKey) mode = "pan";
  drag = { mode, marker, x0: x, y0: y, x, y, view: { ...app.view }, moved: false };
}

function onMove(event) {
  if (!drag) return;
  const [x, y] = localPosition(event);
  drag.x = x;
  drag.y = y;
  if (Math.hypot(x - drag.x0, y - drag.y0) >= CLICK_SLOP) drag.moved = true;
  if (!drag.moved) return;
  const dx = x - drag.x0;
  const dy = y - drag.y0;
  if (drag.mode === "rotate") {
    app.view.yaw = drag.view.yaw + 0.4 * dx;
    app.view.pitch = Math.max(-89, Math.min(89, drag.view.pitch + 0.4 * dy));
    render();
  } else if (drag.mode === "pan") {
    app.view.pan_x = drag.view.pan_x + (2 * dx) / SIZE;
    app.view.pan_y = drag.view.pan_y - (2 * dy) / SIZE;
    render();
  } else {
    drawOverlay({ index: drag.marker, x, y });
  }
}

async function onUp(event) {
  if (!drag) return;
  const done = drag;
  drag = null;
  const [x, y] = localPosition(event);
  if (done.mode === "move" && done.moved) await moveTo(done.marker, x, y);
  else if (done.mode !== "pan" && !done.moved && event.button === 0) await placeAt(x, y);
}

function onWheel(event) {
  if (!app.seq) return;
  event.preventDefault();
  const factor = Math.exp(-event.deltaY * 0.0015);
  app.view.zoom = Math.max(0.3, Math.min(30, app.view.zoom * factor));
  render();
}

// ---------------------------------------------------------------- buttons
async function autoInitialise() {
  setStatus("automatic initialisation ...");
  try {
    const data = await api("/api/auto", request({}));
    let filled = 0;
    data.points.forEach((p, k) => {
      if (app.states[k] === "none") { app.points[k] = p; app.states[k] = "auto"; filled += 1; }
    });
    const d = data.diagnostics;
    setStatus(`proposed ${filled} landmarks from ${d.init_reference} (${d.init_seconds.toFixed(1)} s, ` +
      `rigid rms ${d.init_rigid_rms_mm.toFixed(2)} mm); check and correct them`);
    app.current = nextUnplaced(0);
    updatePanel();
    await render();
  } catch (err) {
    setStatus(String(err.message || err), true);
  }
}

function frameLandmarks() {
  // zoom and pan so that the placed and proposed landmarks fill the middle of the view
  const shown = app.projected.filter((p, k) => p && app.states[k] !== "none");
  if (shown.length < 2) return;
  const xs = shown.map((p) => p[0]);
  const ys = shown.map((p) => p[1]);
  const size = Math.max(Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys), 20);
  const factor = Math.min((0.6 * SIZE) / size, 30 / app.view.zoom);
  const cx = ((Math.max(...xs) + Math.min(...xs)) / SIZE) - 1; // ndc of the centre
  const cy = 1 - ((Math.max(...ys) + Math.min(...ys)) / SIZE);
  app.view.zoom *= factor;
  app.view.pan_x = -(cx - app.view.pan_x) * factor;
  app.view.pan_y = -(cy - app.view.pan_y) * factor;
  render();
}

function acceptProposals() {
  app.states = app.states.map((s) => (s === "auto" ? "placed" : s));
  updatePanel();
  drawOverlay();
}

async function save() {
  try {
    const data = await api("/api/save", request({ points: app.points }));
    app.states = app.states.map((s) => (s === "auto" ? "placed" : s));
    setStatus(`saved ${data.file} (frame ${data.frame})`);
    updatePanel();
    drawOverlay();
    await loadSequences();
  } catch (err) {
    setStatus(`not saved: ${err.message || err}`, true);
  }
}

async function changeFrame() {
  const frame = Number($("frame").value);
  if (!app.seq || !Number.isInteger(frame) || frame < 0 || frame >= app.seq.n_frames) return;
  app.seq.frame = frame;
  app.points = new Array(N).fill(null);
  app.states = new Array(N).fill("none");
  app.current = 0;
  setStatus(`frame ${frame}: landmarks cleared`);
  updatePanel();
  await render();
}

function onKey(event) {
  if (event.target.tagName === "INPUT") return;
  if ((event.key === "Delete" || event.key === "Backspace") && app.seq) removeLandmark(app.current);
}

async function start() {
  const viewer = $("viewer");
  viewer.addEventListener("mousedown", onDown);
  window.addEventListener("mousemove", onMove);
  window.addEventListener("mouseup", onUp);
  viewer.addEventListener("wheel", onWheel, { passive: false });
  viewer.addEventListener("contextmenu", (event) => event.preventDefault());
  window.addEventListener("keydown", onKey);
  $("auto").addEventListener("click", autoInitialise);
  $("accept").addEventListener("click", acceptProposals);
  $("frame-landmarks").addEventListener("click", frameLandmarks);
  $("save").addEventListener("click", save);
  $("reset-view").addEventListener("click", () => { app.view = { ...DEFAULT_VIEW }; render(); });
  $("frame").addEventListener("change", changeFrame);
  try {
    app.scheme = (await api("/api/scheme")).landmarks;
    updatePanel();
    await loadSequences();
    setStatus("choose a sequence");
  } catch (err) {
    setStatus(String(err.message || err), true);
  }
}

// read-only access for tests and scripted sessions
window.fourdface = {
  idle: () => app.busy === 0 && !app.rendering && !drag,
  state: () => ({
    seq: app.seq, points: app.points, states: app.states, current: app.current,
    view: app.renderedView || app.view, projected: app.projected,
  }),
  stats: app.stats,
};

start();
