// The frametree web viewer: the live scene of `frametree serve` in 3-D.
//
// Start-up joins the change stream without a gap: open GET /events, wait for its first
// comment (the subscription is live), then fetch GET /viewer/snapshot (every frame's pose
// in its parent and the seq of the last event) and apply the buffered events newer than
// it. Every later event moves one frame; a "reloaded" event fetches the snapshot again.
// Reads carry `Authorization: Bearer TOKEN` when the user gave a token (a field, or
// #token=... in the address); /events is read with fetch for that reason (EventSource
// cannot send headers).
//
// Conventions: quaternions arrive as [w, x, y, z] (frametree's order); three.js wants
// (x, y, z, w). A frame's pose in its root is its parent's pose times its own edge.
// Moving frames (edge histories): the snapshot gives each one's newest sample and the
// time range of its samples. When there are any, a slider spans their common range, its
// last notch "live" (the newest samples). Setting a time fetches the moving frames' edges
// at it (POST /poses, one request per parent) and GET /pose of the clicked frame with `at`.
// Geometry: the snapshot gives a frame's shapes, drawn by shapes.js in their frames; each
// kind (and the axes and names) toggled in the "show" box.

import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { addLights, buildShapes, placeShapes, shapeInfo } from "./shapes.js";

const AXIS_COLORS = [0xd62728, 0x2ca02c, 0x1f5fd6];
const $ = (id) => document.getElementById(id);

// ------------------------------------------------------------------ state (also for tests)
const state = {
  status: "starting",  // starting | live | reconnecting | needs-token | error
  names: [],           // frame names in the service's order (GET /frames)
  frames: new Map(),   // name -> {parent, translation: [x, y, z], rotation: [w, x, y, z]}
  world: new Map(),    // name -> THREE.Matrix4: the frame's pose in its root
  seq: 0,              // seq of the last change applied
  unit: "",
  selected: null,      // the clicked frame
  ref: null,           // the frame its pose is shown in
  pose: null,          // the last GET /pose reply shown
  axisLength: 1,
  loads: 0,            // snapshots loaded
  drawn: -1,           // seq of the scene last drawn (-1 before the first drawing)
  moving: new Map(),   // moving frame -> [first, last] stamp of its samples (null: none)
  range: null,         // [start, end] every moving frame has data for; null: none
  at: null,            // the slider's time in seconds; null: live (each frame's newest sample)
  timed: 0,            // edges at `at` received (a counter, for tests)
  shapes: new Map(),   // name -> the frame's geometry from the snapshot (frames that have some)
  show: { axes: true, names: true, visual: true, collision: false },
};
const STEPS = 1000;    // slider notches over the range; notch STEPS + 1 is "live"
const tokenInAddress = () => new URLSearchParams(location.hash.slice(1)).get("token") || "";
let token = tokenInAddress();

function authHeaders() {
  return token ? { Authorization: `Bearer ${token}` } : {};
}

function setStatus(kind, text) {
  state.status = kind;
  const el = $("status");
  el.dataset.state = kind;
  el.textContent = text;
}

/** `fn` wrapped so that any number of calls before the next animation frame run it once;
 * `.pending` says whether a run is waiting for that frame. */
function oncePerFrame(fn) {
  const run = () => {
    if (!run.pending) {
      run.pending = true;
      requestAnimationFrame(() => { run.pending = false; fn(); });
    }
  };
  run.pending = false;
  return run;
}
const scheduleRebuild = oncePerFrame(() => rebuild());
const requestRender = oncePerFrame(() => render());

// ------------------------------------------------------------------ three.js scene
const canvas = $("scene");
const labelCanvas = $("labels");
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
renderer.setClearColor(0xffffff);
const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(45, 1, 0.001, 1000);
camera.up.set(0, 0, 1);  // z up, as in the scene files
const controls = new OrbitControls(camera, canvas);
controls.addEventListener("change", requestRender);

function lineSegments() {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.Float32BufferAttribute([], 3));
  return geometry;
}
const triads = new THREE.LineSegments(lineSegments(), new THREE.LineBasicMaterial({ vertexColors: true }));
const links = new THREE.LineSegments(lineSegments(),
  new THREE.LineDashedMaterial({ color: 0x8a8a8a, dashSize: 1, gapSize: 1 }));
const origins = new THREE.Points(lineSegments(), new THREE.PointsMaterial({ color: 0x333333, size: 4, sizeAttenuation: false }));
const marker = new THREE.Points(lineSegments(), new THREE.PointsMaterial({ color: 0xffa000, size: 11, sizeAttenuation: false }));
const grid = new THREE.Group();
const solids = new THREE.Group();  // the frames' shapes, instanced (matrices set in rebuild)
scene.add(grid, links, triads, origins, marker, solids);
addLights(scene);
function worldOf(name) {
  // iterative, so a 10 000-deep chain does not overflow the stack
  const chain = [];
  let at = name;
  while (at !== null && at !== undefined && !state.world.has(at)) {
    chain.push(at);
    at = state.frames.get(at)?.parent ?? null;
  }
  let m = at === null || at === undefined ? new THREE.Matrix4() : state.world.get(at);
  for (let i = chain.length - 1; i >= 0; i--) {
    const f = state.frames.get(chain[i]);
    const [w, x, y, z] = f.rotation;
    const local = new THREE.Matrix4().compose(new THREE.Vector3(...f.translation),
      new THREE.Quaternion(x, y, z, w), new THREE.Vector3(1, 1, 1));
    m = f.parent === null ? local : m.clone().multiply(local);
    state.world.set(chain[i], m);
  }
  return state.world.get(name);
}

function originOf(name) {
  return new THREE.Vector3().setFromMatrixPosition(worldOf(name));
}

let fitted = false;

function rebuild() {
  state.world = new Map();
  const n = state.names.length;
  const points = new Float32Array(3 * n);
  const box = new THREE.Box3();
  state.names.forEach((name, i) => {
    const p = originOf(name);
    p.toArray(points, 3 * i);
    box.expandByPoint(p);
  });
  const side = n ? Math.max(...box.getSize(new THREE.Vector3()).toArray()) || 1 : 1;
  const linkLengths = [];
  const linkPos = [];
  for (const name of state.names) {
    const parent = state.frames.get(name).parent;
    if (parent !== null && state.frames.has(parent)) {
      const a = originOf(parent), b = originOf(name);
      linkPos.push(a.x, a.y, a.z, b.x, b.y, b.z);
      const d = a.distanceTo(b);
      if (d > 1e-9 * side) linkLengths.push(d);
    }
  }
  linkLengths.sort((a, b) => a - b);
  const median = linkLengths.length ? linkLengths[Math.floor(linkLengths.length / 2)] : Infinity;
  const length = Math.min(0.08 * side, 0.6 * median);
  state.axisLength = length;

  const pos = new Float32Array(18 * n);
  const col = new Float32Array(18 * n);
  const colors = AXIS_COLORS.map((c) => new THREE.Color(c));
  const axis = new THREE.Vector3();
  state.names.forEach((name, i) => {
    const m = worldOf(name);
    const o = new THREE.Vector3().setFromMatrixPosition(m);
    for (let k = 0; k < 3; k++) {
      axis.setFromMatrixColumn(m, k).multiplyScalar(length).add(o);
      pos.set([o.x, o.y, o.z, axis.x, axis.y, axis.z], 18 * i + 6 * k);
      col.set([...colors[k].toArray(), ...colors[k].toArray()], 18 * i + 6 * k);
    }
  });
  triads.geometry.setAttribute("position", new THREE.BufferAttribute(pos, 3));
  triads.geometry.setAttribute("color", new THREE.BufferAttribute(col, 3));
  triads.geometry.computeBoundingSphere();
  links.geometry.setAttribute("position", new THREE.Float32BufferAttribute(linkPos, 3));
  links.material.dashSize = links.material.gapSize = length / 4;
  links.computeLineDistances();
  links.geometry.computeBoundingSphere();
  origins.geometry.setAttribute("position", new THREE.BufferAttribute(points, 3));
  origins.geometry.computeBoundingSphere();
  updateMarker();
  triads.visible = state.show.axes;
  placeShapes(solids, (frame) => state.frames.has(frame), worldOf, state.show);

  if (!fitted && n) {
    if (solids.children.some((m) => m.visible)) box.union(new THREE.Box3().setFromObject(solids));
    fitted = true;
    fit(box, side);
  }
  renderTree();
  requestRender();
}

function fit(box, side) {
  const center = box.getCenter(new THREE.Vector3());
  const elev = THREE.MathUtils.degToRad(22), azim = THREE.MathUtils.degToRad(-58);
  const dir = new THREE.Vector3(Math.cos(elev) * Math.cos(azim), Math.cos(elev) * Math.sin(azim), Math.sin(elev));
  camera.near = side / 1000;
  camera.far = side * 100;
  camera.position.copy(center).addScaledVector(dir, side * 1.85);
  camera.updateProjectionMatrix();
  controls.target.copy(center);
  controls.update();
  grid.clear();
  const step = 10 ** Math.floor(Math.log10(side / 2));
  const size = Math.ceil(side * 1.1 / step) * step;
  const helper = new THREE.GridHelper(size, Math.round(size / step), 0xc8c8c8, 0xe6e6e6);
  helper.rotation.x = Math.PI / 2;  // onto the x-y plane
  helper.position.set(Math.round(center.x / step) * step, Math.round(center.y / step) * step, box.min.z);
  grid.add(helper);
  $("unit").textContent = `grid ${step} ${state.unit} · axes ${state.axisLength.toPrecision(2)} ${state.unit}`;
}

function updateMarker() {
  const p = state.selected && state.frames.has(state.selected) ? originOf(state.selected).toArray() : [];
  marker.geometry.setAttribute("position", new THREE.Float32BufferAttribute(p, 3));
  marker.geometry.computeBoundingSphere();
}

// ------------------------------------------------------------------ drawing

function resize() {
  const { clientWidth: w, clientHeight: h } = canvas;
  if (canvas.width !== Math.floor(w * renderer.getPixelRatio()) || canvas.height !== Math.floor(h * renderer.getPixelRatio())) {
    renderer.setSize(w, h, false);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
  }
}

function screenOf(name) {
  const rect = canvas.getBoundingClientRect();
  const p = originOf(name).project(camera);
  return { x: rect.left + (p.x + 1) / 2 * rect.width, y: rect.top + (1 - p.y) / 2 * rect.height, inFront: p.z < 1 };
}

function render() {
  resize();
  renderer.render(scene, camera);
  drawLabels();
  if (!scheduleRebuild.pending && state.loads) state.drawn = state.seq;
}

function drawLabels() {
  // names beside their origins, thinned on a screen grid so they stay readable
  const ratio = window.devicePixelRatio || 1;
  const w = labelCanvas.clientWidth, h = labelCanvas.clientHeight;
  labelCanvas.width = w * ratio;
  labelCanvas.height = h * ratio;
  const g = labelCanvas.getContext("2d");
  g.scale(ratio, ratio);
  g.font = "12px system-ui, sans-serif";
  g.textBaseline = "middle";
  const rect = canvas.getBoundingClientRect();
  const taken = [];
  if (!state.show.names) return;
  const order = state.selected ? [state.selected, ...state.names] : state.names;
  let drawn = 0;
  for (const name of order) {
    if (drawn >= 400) break;
    if (!state.frames.has(name)) continue;
    const s = screenOf(name);
    const x = s.x - rect.left + 6, y = s.y - rect.top - 7;
    if (!s.inFront || x < -50 || y < 0 || x > w || y > h) continue;
    const width = g.measureText(name).width;
    const box = [x - 2, y - 8, x + width + 2, y + 8];
    if (taken.some((b) => box[0] < b[2] && box[2] > b[0] && box[1] < b[3] && box[3] > b[1])) continue;
    taken.push(box);
    g.fillStyle = "rgba(255, 255, 255, 0.75)";
    g.fillRect(box[0], box[1], box[2] - box[0], box[3] - box[1]);
    g.fillStyle = name === state.selected ? "#b05a00" : "#222";
    g.fillText(name, x, y);
    drawn++;
  }
}

// ------------------------------------------------------------------ picking
const raycaster = new THREE.Raycaster();
let down = null;
canvas.addEventListener("pointerdown", (e) => { down = [e.clientX, e.clientY]; });
canvas.addEventListener("pointerup", (e) => {
  if (down && Math.hypot(e.clientX - down[0], e.clientY - down[1]) < 5) pick(e.clientX, e.clientY);
  down = null;
});

function pick(clientX, clientY) {
  const rect = canvas.getBoundingClientRect();
  const ndc = new THREE.Vector2((clientX - rect.left) / rect.width * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
  raycaster.setFromCamera(ndc, camera);
  // a click within ~8 px of an origin: the threshold is a world distance at the target's depth
  const perPixel = 2 * Math.tan(THREE.MathUtils.degToRad(camera.fov / 2)) * camera.position.distanceTo(controls.target) / rect.height;
  raycaster.params.Points.threshold = 8 * perPixel;
  const hits = raycaster.intersectObject(origins);
  if (!hits.length) return null;
  hits.sort((a, b) => a.distanceToRay - b.distanceToRay);
  const name = state.names[hits[0].index];
  select(name);
  return name;
}

// ------------------------------------------------------------------ panels
function renderTree() {
  const query = $("search").value.trim().toLowerCase();
  const list = $("tree");
  const items = [];
  const depth = new Map();
  const children = new Map();
  for (const name of state.names) {
    const p = state.frames.get(name).parent;
    const key = p !== null && state.frames.has(p) ? p : null;
    if (!children.has(key)) children.set(key, []);
    children.get(key).push(name);
  }
  if (query) {
    for (const name of state.names) if (name.toLowerCase().includes(query)) items.push([name, 0]);
  } else {
    const stack = (children.get(null) || []).slice().reverse().map((n) => [n, 0]);
    while (stack.length) {
      const [name, d] = stack.pop();
      items.push([name, d]);
      for (const c of (children.get(name) || []).slice().reverse()) stack.push([c, d + 1]);
    }
  }
  list.replaceChildren(...items.slice(0, 2000).map(([name, d]) => {
    const li = document.createElement("li");
    li.textContent = name;
    li.dataset.frame = name;
    li.style.paddingLeft = `${6 + 12 * d}px`;
    if (name === state.selected) li.classList.add("selected");
    return li;
  }));
  const ref = $("pose-ref");
  if (ref.options.length !== state.names.length || [...ref.options].some((o, i) => o.value !== state.names[i])) {
    const keep = state.ref;
    ref.replaceChildren(...state.names.map((n) => new Option(n, n)));
    if (keep && state.frames.has(keep)) ref.value = keep;
  }
}

$("tree").addEventListener("click", (e) => {
  const name = e.target.dataset?.frame;
  if (!name) return;
  select(name);
  controls.target.copy(originOf(name));  // found by name: bring it to the middle
  controls.update();
});
$("search").addEventListener("input", renderTree);
for (const kind of Object.keys(state.show)) {
  $(`show-${kind}`).addEventListener("change", (e) => { state.show[kind] = e.target.checked; scheduleRebuild(); });
}
$("pose-ref").addEventListener("change", (e) => { state.ref = e.target.value; showPose(); });

function rootOf(name) {
  while (state.frames.get(name)?.parent != null) name = state.frames.get(name).parent;
  return name;
}

function select(name) {
  state.selected = name;
  if (!state.ref || !state.frames.has(state.ref)) state.ref = rootOf(name);
  $("pose-ref").value = state.ref;
  updateMarker();
  renderTree();
  requestRender();
  return showPose();
}

function fmt(v) {
  const r = Math.abs(v) < 5e-13 ? 0 : v;
  return Number(r.toPrecision(6)).toString();
}

let poseRequest = 0;
async function showPose() {
  const frame = state.selected, ref = state.ref;
  if (!frame || !state.frames.has(frame) || !ref) { $("pose").hidden = true; return; }
  const mine = ++poseRequest;
  const query = new URLSearchParams({ frame, relative_to: ref });
  if (state.at !== null) query.set("at", String(state.at));
  const resp = await fetch(`pose?${query}`, { headers: authHeaders(), cache: "no-store" });
  const body = await resp.json();
  if (mine !== poseRequest) return;
  $("pose").hidden = false;
  $("pose-frame").textContent = state.at === null ? frame : `${frame} at t=${fmt(state.at)} s`;
  const rows = [];
  if (!resp.ok) {
    state.pose = null;
    rows.push(["", body.detail || resp.statusText]);
    $("pose-path").textContent = "";
  } else {
    state.pose = body;
    const q = body.rotation;
    rows.push(["translation", `(${body.translation.map(fmt).join(", ")}) ${state.unit}`]);
    rows.push(["rotation", `w=${fmt(q.w)}  x=${fmt(q.x)}\ny=${fmt(q.y)}  z=${fmt(q.z)}`]);
    const fixed = (v) => (Math.abs(v) < 5e-5 ? 0 : v).toFixed(4);  // a matrix to read; state.pose has it all
    const cells = body.matrix.map((r) => r.map(fixed));
    const widths = [0, 1, 2, 3].map((j) => Math.max(...cells.map((r) => r[j].length)));
    rows.push(["matrix", cells.map((r) => r.map((c, j) => c.padStart(widths[j])).join(" ")).join("\n")]);
    $("pose-path").textContent = `path: ${body.path.join(" → ")}`;
  }
  $("pose-table").replaceChildren(...rows.map(([k, v]) => {
    const tr = document.createElement("tr");
    const th = document.createElement("th"), td = document.createElement("td");
    th.textContent = k;
    td.textContent = v;
    td.style.whiteSpace = "pre";
    tr.append(th, td);
    return tr;
  }));
}

// ------------------------------------------------------------------ live data
function load(snapshot) {
  state.names = snapshot.frames.map((f) => f.name);
  state.frames = new Map(snapshot.frames.map((f) => [f.name, { parent: f.parent, translation: f.translation, rotation: f.rotation }]));
  state.moving = new Map(snapshot.frames.filter((f) => "time_range" in f).map((f) => [f.name, f.time_range]));
  state.shapes = new Map(snapshot.frames.filter((f) => f.geometry).map((f) => [f.name, f.geometry]));
  buildShapes(solids, state.shapes);
  updateRange();
  state.world = new Map();
  state.seq = snapshot.seq;
  state.unit = snapshot.length_unit;
  state.loads++;
  if (state.selected && !state.frames.has(state.selected)) state.selected = null;
}

function apply(event) {
  if (event.seq <= state.seq) return false;
  state.seq = event.seq;
  state.world = new Map();
  const { kind, frame } = event;
  if (kind === "deleted") {
    state.frames.delete(frame);
    state.names = state.names.filter((n) => n !== frame);
  } else if (kind === "created" || kind === "replaced") {
    if (!state.frames.has(frame)) state.names.push(frame);
    const t = event.transform;
    state.frames.set(frame, { parent: event.parent, translation: t.translation,
      rotation: [t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z] });
  } else if (kind === "samples") {
    if (event.declared?.length) return true;  // new live frames: read the snapshot again
    for (const [name, { stamps, dual_quaternions: dqs }] of Object.entries(event.frames || {})) {
      const f = state.frames.get(name);
      if (!f || !stamps.length) continue;
      let first = 0, last = 0;
      stamps.forEach((t, i) => { if (t < stamps[first]) first = i; if (t > stamps[last]) last = i; });
      const span = state.moving.get(name) || [stamps[first], stamps[last]];
      state.moving.set(name, [Math.min(span[0], stamps[first]), Math.max(span[1], stamps[last])]);
      if (stamps[last] >= span[1] && state.at === null) state.frames.set(name, { ...f, ...edgeOf(dqs[last]) });
    }
    updateRange();
  }
  return kind === "reloaded" || kind === "bulk" || kind === "resync";  // read the snapshot again
}

// ------------------------------------------------------------------ time (moving frames)
function updateRange() {
  const spans = [...state.moving.values()];
  const start = Math.max(...spans.map((s) => (s ? s[0] : Infinity)));
  const end = Math.min(...spans.map((s) => (s ? s[1] : -Infinity)));
  state.range = spans.length && start <= end ? [start, end] : null;
  $("time").hidden = state.range === null;
  if (state.range === null) state.at = null;
  showTime();
}

function showTime() {
  const slider = $("time-slider");
  if (state.range === null) return;
  const [start, end] = state.range;
  slider.value = state.at === null ? STEPS + 1 : Math.round((state.at - start) / ((end - start) || 1) * STEPS);
  $("time-value").textContent = state.at === null ? `live (newest samples)` : `t = ${fmt(state.at)} s`;
  $("time-range").textContent = `${fmt(start)} … ${fmt(end)} s`;
}

function edgeOf(dq) {
  // a unit dual quaternion [w, x, y, z, dw, dx, dy, dz] -> translation t = 2 d r* and rotation r
  const [a, b, c, d, e, f, g, h] = dq;
  const t = [2 * (-e * b + f * a - g * d + h * c), 2 * (-e * c + f * d + g * a - h * b), 2 * (-e * d - f * c + g * b + h * a)];
  return { translation: t, rotation: [a, b, c, d] };
}

let timeRequest = 0;
async function fetchEdgesAt(at) {
  // the moving frames' edges at `at` (null: their newest samples), one POST /poses per parent
  const mine = ++timeRequest;
  const byParent = new Map();
  for (const name of state.moving.keys()) {
    const parent = state.frames.get(name)?.parent;
    if (parent == null) continue;
    if (!byParent.has(parent)) byParent.set(parent, []);
    byParent.get(parent).push(name);
  }
  const replies = await Promise.all([...byParent].map(async ([parent, frames]) => {
    const body = at === null ? { frames, relative_to: parent } : { frames, relative_to: parent, at };
    const resp = await fetch("poses", { method: "POST", headers: { ...authHeaders(), "Content-Type": "application/json" },
      body: JSON.stringify(body), cache: "no-store" });
    return resp.ok ? (await resp.json()).poses : [];
  }));
  if (mine !== timeRequest) return;
  for (const { frame, dual_quaternion } of replies.flat()) {
    const f = state.frames.get(frame);
    if (f) state.frames.set(frame, { ...f, ...edgeOf(dual_quaternion) });
  }
  state.world = new Map();
  state.timed++;
  scheduleRebuild();
}

/** Show the scene at time `at` in seconds (null: live); resolves once the edges are in. */
async function setTime(at) {
  state.at = at === null || state.range === null ? null : Math.min(Math.max(at, state.range[0]), state.range[1]);
  showTime();
  const edges = fetchEdgesAt(state.at);
  if (state.selected) showPose();
  await edges;
}

$("time-slider").addEventListener("input", (e) => {
  const v = Number(e.target.value);
  if (state.range === null) return;
  const [start, end] = state.range;
  setTime(v > STEPS ? null : start + (end - start) * v / STEPS);
});
$("time-live").addEventListener("click", () => setTime(null));

async function fetchSnapshot(signal) {
  const resp = await fetch("viewer/snapshot", { headers: authHeaders(), cache: "no-store", signal });
  if (resp.status === 401) throw Object.assign(new Error("unauthorized"), { unauthorized: true });
  if (!resp.ok) throw new Error(`snapshot: ${resp.status} ${resp.statusText}`);
  return resp.json();
}

function* sseEvents(buffer) {
  // complete "\n\n"-terminated blocks of `buffer.text`; the rest stays for the next chunk
  let cut;
  while ((cut = buffer.text.search(/\r?\n\r?\n/)) >= 0) {
    const block = buffer.text.slice(0, cut);
    buffer.text = buffer.text.slice(cut).replace(/^\r?\n\r?\n/, "");
    const data = [];
    let comment = false;
    for (const line of block.split(/\r?\n/)) {
      if (line.startsWith(":")) comment = true;
      else if (line.startsWith("data:")) data.push(line.slice(5).replace(/^ /, ""));
    }
    yield data.length ? JSON.parse(data.join("\n")) : (comment ? "comment" : null);
  }
}

let connection = null;
async function connect() {
  connection?.abort();
  const controller = new AbortController();
  connection = controller;
  const { signal } = controller;
  let synced = false;
  let pending = [];
  const resync = async () => {
    synced = false;
    const snap = await fetchSnapshot(signal);
    load(snap);
    if (state.at !== null) await fetchEdgesAt(state.at);  // the snapshot's edges are the newest samples
    const later = pending;
    pending = [];
    synced = true;
    let again = false;
    for (const ev of later) again = apply(ev) || again;
    scheduleRebuild();
    if (state.selected) showPose();
    if (again) await resync();
  };
  try {
    const resp = await fetch("events", { headers: { ...authHeaders(), Accept: "text/event-stream" }, cache: "no-store", signal });
    if (resp.status === 401) throw Object.assign(new Error("unauthorized"), { unauthorized: true });
    if (!resp.ok || !resp.body) throw new Error(`events: ${resp.status} ${resp.statusText}`);
    const reader = resp.body.pipeThrough(new TextDecoderStream()).getReader();
    const buffer = { text: "" };
    let subscribed = false;
    for (;;) {
      const { value, done } = await reader.read();
      if (done) break;
      buffer.text += value;
      for (const item of sseEvents(buffer)) {
        if (item === "comment") {
          if (!subscribed) {  // the stream is live: now the snapshot cannot miss a change
            subscribed = true;
            await resync();
            setStatus("live", `live · ${state.names.length} frames`);
          }
        } else if (item && !synced) {
          pending.push(item);
        } else if (item) {
          if (apply(item)) { await resync(); }
          scheduleRebuild();
          if (state.selected) schedulePose();
          setStatus("live", `live · ${state.names.length} frames`);
        }
      }
    }
    if (signal.aborted) return;
    setStatus("reconnecting", "stream ended; reconnecting…");
  } catch (err) {
    if (signal.aborted) return;
    if (err.unauthorized) {
      state.names = [];
      state.frames = new Map();
      state.selected = null;
      scheduleRebuild();
      setStatus("needs-token", token ? "wrong token" : "reads need a token: enter it above");
      return;
    }
    setStatus("reconnecting", "connection lost; reconnecting…");
  }
  setTimeout(() => { if (connection === controller) connect(); }, 1000);
}

let poseTimer = null;
function schedulePose() {
  clearTimeout(poseTimer);
  poseTimer = setTimeout(showPose, 50);
}

$("token-form").addEventListener("submit", (e) => {
  e.preventDefault();
  token = $("token").value.trim();
  connect();
});
window.addEventListener("hashchange", () => { token = tokenInAddress(); connect(); });
window.addEventListener("resize", requestRender);

window.frametreeViewer = {
  state,
  /** frame name -> {parent, translation, rotation [w, x, y, z], origin [x, y, z] in its root} */
  frames() {
    return Object.fromEntries(state.names.map((n) => [n, { ...state.frames.get(n), origin: originOf(n).toArray() }]));
  },
  screenOf,
  select,
  pick,
  /** the slider: {range: [start, end] | null, at: seconds | null (live), moving: {frame: [first, last]}} */
  time() {
    return { range: state.range, at: state.at, live: state.at === null, moving: Object.fromEntries(state.moving) };
  },
  setTime,
  /** every shape drawn: {frame, role, shape, visible, color [r, g, b] | null (a wire frame)} */
  shapes() {
    return solids.children.flatMap(shapeInfo);
  },
  /** show or hide "axes", "names", "visual" or "collision", as the checkboxes do */
  show(kind, on) {
    $(`show-${kind}`).checked = on;
    state.show[kind] = on;
    scheduleRebuild();
  },
};

connect();
