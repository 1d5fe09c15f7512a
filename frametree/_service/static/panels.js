// The side panel: the status line, the frame tree (find by name; a live frame's tooltip
// says how old its last sample is), the frame lists (fixed frame, followed frame, trail,
// the pose's reference) and the pose of the clicked frame (the numbers of GET /pose, at
// the time line's time).

import { ageOf, rootOf, state } from "./model.js";
import { $, authHeaders, fmt, fmtAge, fmtTime } from "./util.js";
import { drawMarker, requestRender } from "./view.js";

export function setStatus(kind, text) {
  state.status = kind;
  const el = $("status");
  el.dataset.state = kind;
  el.textContent = text;
}

/** A live frame's tooltip: how old its last sample is. */
function ageText(name) {
  const entry = state.live.get(name);
  if (!entry) return "";
  const age = ageOf(name);
  if (age === null) return "live frame: no samples yet";
  const stamp = entry.stamp === null ? "" : `, stamped t = ${fmtTime(entry.stamp)} s`;
  return `live frame: last sample ${fmtAge(age)} ago${stamp}${state.stale.has(name) ? " (faded)" : ""}`;
}

/** The tree's rows in depth-first order (or the names matching the search), with their depth. */
function treeRows() {
  const query = $("search").value.trim().toLowerCase();
  if (query) return state.names.filter((n) => n.toLowerCase().includes(query)).map((n) => [n, 0]);
  const children = new Map();
  for (const name of state.names) {
    const p = state.frames.get(name).parent;
    const key = p !== null && state.frames.has(p) ? p : null;
    if (!children.has(key)) children.set(key, []);
    children.get(key).push(name);
  }
  const rows = [];
  const stack = (children.get(null) || []).slice().reverse().map((n) => [n, 0]);
  while (stack.length) {
    const [name, d] = stack.pop();
    rows.push([name, d]);
    for (const c of (children.get(name) || []).slice().reverse()) stack.push([c, d + 1]);
  }
  return rows;
}

export function renderTree() {
  $("tree").replaceChildren(...treeRows().slice(0, 2000).map(([name, d]) => {
    const li = document.createElement("li");
    li.textContent = name;
    li.dataset.frame = name;
    li.style.paddingLeft = `${6 + 12 * d}px`;
    if (name === state.selected) li.classList.add("selected");
    if (state.live.has(name)) li.dataset.live = "";
    return li;
  }));
  showAges();
}

/** The live frames' rows: their tooltips, and faded when they are. */
export function showAges() {
  for (const li of $("tree").querySelectorAll("li[data-live]")) {
    li.title = ageText(li.dataset.frame);
    li.classList.toggle("stale", state.stale.has(li.dataset.frame));
  }
  if (state.selected && state.live.has(state.selected)) $("pose-age").textContent = ageText(state.selected);
}

function fillSelect(id, value, none) {
  const select = $(id);
  const options = [...(none ? [new Option(none, "")] : []), ...state.names.map((n) => new Option(n, n))];
  if (select.options.length !== options.length || [...select.options].some((o, i) => o.value !== options[i].value)) {
    select.replaceChildren(...options);
  }
  select.value = value ?? "";
}

let listed = -1;  // the `state.structure` the lists show

/** The tree and the frame lists again, when frames came or went (cheap otherwise). */
export function syncLists() {
  if (listed === state.structure) return;
  listed = state.structure;
  if (state.selected && !state.frames.has(state.selected)) state.selected = null;
  for (const key of ["fixed", "follow", "ref"]) if (state[key] && !state.frames.has(state[key])) state[key] = null;
  if (state.trail.frame && !state.frames.has(state.trail.frame)) state.trail.frame = null;
  renderTree();
  fillSelect("pose-ref", state.ref);
  fillSelect("fixed-frame", state.fixed, state.names.length ? `(first root: ${rootOf(state.names[0])})` : "(first root)");
  fillSelect("follow-frame", state.follow, "(none)");
  fillSelect("trail-frame", state.trail.frame, "(none)");
}

export function select(name) {
  state.selected = name;
  if (!state.ref || !state.frames.has(state.ref)) state.ref = rootOf(name);
  $("pose-ref").value = state.ref;
  $("pose-age").textContent = ageText(name);
  drawMarker();
  renderTree();
  requestRender();
  return showPose();
}

let poseRequest = 0;

export async function showPose() {
  const frame = state.selected, ref = state.ref, at = state.at;
  if (!frame || !state.frames.has(frame) || !ref) { $("pose").hidden = true; return; }
  const mine = ++poseRequest;
  const query = new URLSearchParams({ frame, relative_to: ref });
  if (at !== null) query.set("at", String(at));
  const resp = await fetch(`pose?${query}`, { headers: authHeaders(), cache: "no-store" });
  const body = await resp.json();
  if (mine !== poseRequest) return;
  $("pose").hidden = false;
  $("pose-frame").textContent = at === null ? frame : `${frame} at t=${fmtTime(at)} s`;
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

let poseTimer = null;

/** The pose panel again soon (many changes in a row ask once). */
export function schedulePose() {
  clearTimeout(poseTimer);
  poseTimer = setTimeout(showPose, 50);
}
