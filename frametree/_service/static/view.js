// The 3-D view: the three.js scene drawn in the fixed frame (axis triads, dashed links to
// parents, origins to click, the selected frame's marker, a trail, frames' shapes), the camera
// (fitted once, then the user's; following the followed frame), and names on a 2-D canvas.
// Drawing is on demand: `scheduleRebuild()` after poses change, `requestRender()` after
// the camera moves; each runs at most once per animation frame.

import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { drawGeometry, geometryInfo, hasGeometry, shownBox } from "./geometry.js";
import { ageOf, drawnPose, fixedFrame, invalidate, originOf, state } from "./model.js";
import { addLights } from "./shapes.js";
import { $, fmtAge, oncePerFrame } from "./util.js";

const AXIS_COLORS = [0xd62728, 0x2ca02c, 0x1f5fd6];
const FADED = 0.8;  // a faded frame's colours: this much of the way to the white background

export const scheduleRebuild = oncePerFrame(() => rebuild());
export const requestRender = oncePerFrame(() => render());

const canvas = $("scene");
const labelCanvas = $("labels");
// Made at the first drawing: antialiased unless the scene is big (in software rendering,
// Chromium's SwiftShader, antialiasing 1 000 frames' lines costs about 3 times the frame, and
// a 50-link robot's meshes' triangles as much): each visual mesh counts as MESH_FRAMES frames.
const ANTIALIAS_FRAMES = 300;
const MESH_FRAMES = 20;
let renderer = null;

function makeRenderer(frames) {
  let meshes = 0;
  for (const list of state.shapes.values()) meshes += list.filter((s) => s.shape === "mesh" && s.role === "visual").length;
  renderer = new THREE.WebGLRenderer({ canvas, antialias: frames + MESH_FRAMES * meshes <= ANTIALIAS_FRAMES });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setClearColor(0xffffff);
}
const scene = new THREE.Scene();
export const camera = new THREE.PerspectiveCamera(45, 1, 0.001, 1000);
camera.up.set(0, 0, 1);  // z up, as in the scene files
export const controls = new OrbitControls(camera, canvas);
controls.addEventListener("change", requestRender);

function emptyGeometry() {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.Float32BufferAttribute([], 3));
  return geometry;
}
const triads = new THREE.LineSegments(emptyGeometry(), new THREE.LineBasicMaterial({ vertexColors: true }));
const links = new THREE.LineSegments(emptyGeometry(),
  new THREE.LineDashedMaterial({ color: 0x8a8a8a, dashSize: 1, gapSize: 1 }));
const origins = new THREE.Points(emptyGeometry(), new THREE.PointsMaterial({ vertexColors: true, size: 4, sizeAttenuation: false }));
const marker = new THREE.Points(emptyGeometry(), new THREE.PointsMaterial({ color: 0xffa000, size: 11, sizeAttenuation: false }));
const trail = new THREE.Line(emptyGeometry(), new THREE.LineBasicMaterial({ color: 0xe07000 }));
/** What `drawGeometry` (geometry.js) draws into: frames' shapes, posed in the fixed frame. */
const geometry = new THREE.Group();
const grid = new THREE.Group();
scene.add(grid, geometry, links, triads, origins, marker, trail);
addLights(scene);  // (for the shaded shapes; lines and points ignore it)
let picked = [];  // the frame of each point of `origins` (frames not drawn are left out)

/** Give `object` new vertex data, `{position: [...], color: [...], lineDistance: [...]}`: written
 * into its buffers when their sizes match, else into new ones (the old freed on the GPU). */
function setBuffers(object, buffers) {
  let geometry = object.geometry;
  const sizes = { position: 3, color: 3, lineDistance: 1 };
  const same = Object.entries(buffers).every(([k, v]) => geometry.getAttribute(k)?.array.length === v.length);
  if (same) {
    for (const [k, v] of Object.entries(buffers)) {
      const attribute = geometry.getAttribute(k);
      attribute.array.set(v);
      attribute.needsUpdate = true;
    }
  } else {
    geometry.dispose();
    geometry = object.geometry = new THREE.BufferGeometry();
    for (const [k, v] of Object.entries(buffers)) geometry.setAttribute(k, new THREE.BufferAttribute(Float32Array.from(v), sizes[k]));
  }
  geometry.computeBoundingSphere();
}

function setPoints(object, values) {
  setBuffers(object, { position: values });
}

function colorOf(hex, faded) {
  const c = new THREE.Color(hex);
  return faded ? c.lerp(new THREE.Color(0xffffff), FADED) : c;
}

/** The axis length: 8 % of the scene's size, at most 0.6 of the median link. */
function axisLength(names, side) {
  const lengths = [];
  for (const name of names) {
    const parent = state.frames.get(name).parent;
    const a = state.frames.has(parent) ? originOf(parent) : null;
    const d = a === null ? 0 : a.distanceTo(originOf(name));
    if (d > 1e-9 * side) lengths.push(d);
  }
  lengths.sort((a, b) => a - b);
  const median = lengths.length ? lengths[Math.floor(lengths.length / 2)] : Infinity;
  return Math.min(0.08 * side, 0.6 * median);
}

function drawTriads(names, length) {
  const pos = new Float32Array(18 * names.length);
  const col = new Float32Array(18 * names.length);
  const axis = new THREE.Vector3(), o = new THREE.Vector3();
  names.forEach((name, i) => {
    const m = drawnPose(name);
    o.setFromMatrixPosition(m);
    const faded = state.stale.has(name);
    for (let k = 0; k < 3; k++) {
      axis.setFromMatrixColumn(m, k).multiplyScalar(length).add(o);
      pos.set([o.x, o.y, o.z, axis.x, axis.y, axis.z], 18 * i + 6 * k);
      const c = colorOf(AXIS_COLORS[k], faded).toArray();
      col.set([...c, ...c], 18 * i + 6 * k);
    }
  });
  setBuffers(triads, { position: pos, color: col });
}

function drawLinks(names, length) {
  const position = [], lineDistance = [];  // (each segment's dashes start at its parent)
  for (const name of names) {
    const parent = state.frames.get(name).parent;
    if (!state.frames.has(parent) || drawnPose(parent) === null) continue;
    const a = originOf(parent), b = originOf(name);
    position.push(...a.toArray(), ...b.toArray());
    lineDistance.push(0, a.distanceTo(b));
  }
  setBuffers(links, { position, lineDistance });
  links.material.dashSize = links.material.gapSize = length / 4;
}

function drawOrigins(names) {
  const pos = new Float32Array(3 * names.length), col = new Float32Array(3 * names.length);
  names.forEach((name, i) => {
    originOf(name).toArray(pos, 3 * i);
    colorOf(0x333333, state.stale.has(name)).toArray(col, 3 * i);
  });
  setBuffers(origins, { position: pos, color: col });
  picked = names;
}

/** The selected frame's marker. */
export function drawMarker() {
  const p = state.selected && state.frames.has(state.selected) ? originOf(state.selected) : null;
  setPoints(marker, p === null ? [] : p.toArray());
}

/** The trail (state.trail.points, in the fixed frame they were asked in). */
export function drawTrail() {
  const t = state.trail;
  setPoints(trail, t.frame && t.fixed === fixedFrame() ? t.points.flat() : []);
  requestRender();
}

const rebuilt = [];  // called after every drawing of new poses

/** Call `fn()` after every drawing of new poses. */
export function afterRebuild(fn) {
  rebuilt.push(fn);
}

let fitted = false;
let followed = null;  // the followed frame's origin when last drawn

/** Fit the camera and the grid to the scene again at the next drawing (a new fixed frame). */
export function refit() {
  fitted = false;
}

function rebuild() {
  const names = state.names.filter((n) => drawnPose(n) !== null);
  if (renderer === null && state.loads) makeRenderer(names.length);
  const box = new THREE.Box3();
  for (const name of names) box.expandByPoint(originOf(name));
  const side = names.length ? Math.max(...box.getSize(new THREE.Vector3()).toArray()) || 1 : 1;
  const length = axisLength(names, side);
  state.axisLength = length;
  drawTriads(names, length);
  drawLinks(names, length);
  drawOrigins(names);
  drawMarker();
  drawGeometry(geometry, { state, drawnPose, loaded: scheduleRebuild });
  $("show-geometry").hidden = !hasGeometry(geometry);  // (its toggles, once there is some)
  if (!fitted && names.length) {
    fitted = true;
    const shown = shownBox(geometry);
    if (shown !== null) box.union(shown);
    fit(box, side);
    followed = null;
  }
  keepFollowed();
  for (const fn of rebuilt) fn();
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

/** Bring `name`'s origin to the middle of the view, the camera keeping its direction and distance. */
export function centre(name) {
  const p = originOf(name);
  if (p === null) return;
  camera.position.add(p.clone().sub(controls.target));
  controls.target.copy(p);
  controls.update();
}

function keepFollowed() {
  // the camera moves with the followed frame's origin (its position, not its turning)
  const p = state.follow && state.frames.has(state.follow) ? originOf(state.follow) : null;
  if (p === null) { followed = null; return; }
  if (followed === null) centre(state.follow);
  else {
    const delta = p.clone().sub(followed);
    camera.position.add(delta);
    controls.target.add(delta);
    controls.update();
  }
  followed = p;
}

/** Show or hide one kind of thing drawn: "axes", "names", "links", "visual" or "collision"
 * (shapes), as its checkbox does (ticked to match). */
export function setShown(kind, on) {
  if (!(kind in state.show)) throw new Error(`show: expected one of ${Object.keys(state.show).join(", ")}, got ${kind}`);
  state.show[kind] = on;
  $(`show-${kind}`).checked = on;
  triads.visible = state.show.axes;
  links.visible = state.show.links;
  if (kind === "visual" || kind === "collision") scheduleRebuild();  // (the shapes placed again)
  else requestRender();
}

/** Every shape drawn: {frame, role, shape, visible, color [r, g, b] | null (a wire frame), matrix},
 * meshes with their file, index, status and box (see meshInfo in meshes.js). */
export function shapesDrawn() {
  return geometryInfo(geometry);
}

function resize() {
  const { clientWidth: w, clientHeight: h } = canvas;
  if (canvas.width !== Math.floor(w * renderer.getPixelRatio()) || canvas.height !== Math.floor(h * renderer.getPixelRatio())) {
    renderer.setSize(w, h, false);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
  }
}

/** Where `name`'s origin is on the page (client pixels), and whether it is in front of the camera. */
export function screenOf(name) {
  const rect = canvas.getBoundingClientRect();
  const o = originOf(name);
  if (o === null) return null;
  const p = o.project(camera);
  return { x: rect.left + (p.x + 1) / 2 * rect.width, y: rect.top + (1 - p.y) / 2 * rect.height, inFront: p.z < 1 };
}

function render() {
  if (renderer === null) return;
  requestRender.pending = false;  // (a drawing asked for before this one is this one)
  resize();
  renderer.render(scene, camera);
  drawLabels();
  state.frameCount++;
  if (!scheduleRebuild.pending && state.loads) state.drawn = state.seq;
}

/** A frame's label: its name, and for a faded live frame how old its last sample is. */
export function labelOf(name) {
  if (!state.stale.has(name)) return name;
  const age = ageOf(name);
  return age === null ? `${name} (no samples)` : `${name} (${fmtAge(age)} ago)`;
}

function drawLabels() {
  // names beside their origins, thinned on a screen grid so they stay readable
  const ratio = window.devicePixelRatio || 1;
  const w = labelCanvas.clientWidth, h = labelCanvas.clientHeight;
  labelCanvas.width = w * ratio;
  labelCanvas.height = h * ratio;
  if (!state.show.names) return;
  const g = labelCanvas.getContext("2d");
  g.scale(ratio, ratio);
  g.font = "12px system-ui, sans-serif";
  g.textBaseline = "middle";
  const rect = canvas.getBoundingClientRect();
  const taken = [];
  const order = state.selected ? [state.selected, ...picked] : picked;
  let drawn = 0;
  for (const name of order) {
    if (drawn >= 400) break;
    const s = state.frames.has(name) ? screenOf(name) : null;
    if (s === null) continue;
    const x = s.x - rect.left + 6, y = s.y - rect.top - 7;
    if (!s.inFront || x < -50 || y < 0 || x > w || y > h) continue;
    const text = labelOf(name);
    const width = g.measureText(text).width;
    const box = [x - 2, y - 8, x + width + 2, y + 8];
    if (taken.some((b) => box[0] < b[2] && box[2] > b[0] && box[1] < b[3] && box[3] > b[1])) continue;
    taken.push(box);
    g.fillStyle = "rgba(255, 255, 255, 0.75)";
    g.fillRect(box[0], box[1], box[2] - box[0], box[3] - box[1]);
    g.fillStyle = name === state.selected ? "#b05a00" : state.stale.has(name) ? "#9a9a9a" : "#222";
    g.fillText(text, x, y);
    drawn++;
  }
}

const raycaster = new THREE.Raycaster();

/** The frame whose origin is within ~8 px of the page point, or null. */
export function frameAt(clientX, clientY) {
  const rect = canvas.getBoundingClientRect();
  const ndc = new THREE.Vector2((clientX - rect.left) / rect.width * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
  raycaster.setFromCamera(ndc, camera);
  // the threshold is a world distance at the target's depth
  const perPixel = 2 * Math.tan(THREE.MathUtils.degToRad(camera.fov / 2)) * camera.position.distanceTo(controls.target) / rect.height;
  raycaster.params.Points.threshold = 8 * perPixel;
  const hits = raycaster.intersectObject(origins);
  if (!hits.length) return null;
  hits.sort((a, b) => a.distanceToRay - b.distanceToRay);
  return picked[hits[0].index];
}

/** Draw `n` animation frames back to back, with every pose recomputed and drawn each time
 * (`poses`, the worst case: everything moved) or only the picture again (the camera moved);
 * resolves to the times between frames and the work of each, in milliseconds
 * (requestAnimationFrame timing). */
export function measure(n, poses = true) {
  return new Promise((resolve) => {
    const intervals = [], work = [];
    let last = null;
    const step = (now) => {
      if (last !== null) intervals.push(now - last);
      last = now;
      if (intervals.length >= n) { resolve({ intervals, work }); return; }
      const t0 = performance.now();
      if (poses) { invalidate(); rebuild(); }
      else camera.position.applyAxisAngle(camera.up, 0.01);  // (an orbit's step)
      render();
      work.push(performance.now() - t0);
      requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
  });
}
