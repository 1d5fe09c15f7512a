// The scene as the page holds it: every frame's edge (its pose in its parent), and the
// poses drawn, each frame's pose in the fixed frame.
//
// Conventions: quaternions arrive as [w, x, y, z] (frametree's order); three.js wants
// (x, y, z, w). A frame's pose in its root is its parent's pose times its own edge; its
// pose in the fixed frame F is (F in the root)^-1 times that. A frame under another root
// than F's has no pose in F and is not drawn (RViz says "no transform" for it).

import * as THREE from "three";

export const state = {
  status: "starting",  // starting | live | reconnecting | needs-token | error
  names: [],           // frame names in the service's order (GET /frames)
  frames: new Map(),   // name -> {parent, translation: [x, y, z], rotation: [w, x, y, z]}
  world: new Map(),    // name -> THREE.Matrix4: the frame's pose in its root (a cache)
  drawnIn: new Map(),  // name -> THREE.Matrix4 | null: its pose in the fixed frame (a cache)
  structure: 0,        // bumped whenever the set of frames or a parent changes
  seq: 0,              // seq of the last change applied
  unit: "",
  history: null,       // seconds of samples a live frame keeps (serve --history)
  fixed: null,         // the fixed frame: poses are drawn in it
  follow: null,        // the followed frame: the camera keeps it in view (null: none)
  selected: null,      // the clicked frame
  ref: null,           // the frame its pose is shown in
  pose: null,          // the last GET /pose reply shown
  axisLength: 1,
  loads: 0,            // snapshots loaded
  drawn: -1,           // seq of the scene last drawn (-1 before the first drawing)
  frameCount: 0,       // animation frames drawn (the loop advances)
  moving: new Map(),   // moving frame -> [first, last] stamp of its samples (null: none)
  range: null,         // [start, end]: from the first sample of any moving frame to the newest
  at: null,            // the time line's time in seconds; null: live (each frame's newest sample)
  shownAt: null,       // the time of the edges drawn (null: the newest)
  playing: false,
  speed: 1,
  timed: 0,            // edges at a time received (a counter, for tests)
  live: new Map(),     // live frame -> {heard: performance.now() of its last samples, stamp}
  timeout: 15,         // seconds without samples before a live frame fades (RViz's frame timeout)
  stale: new Set(),    // live frames faded
  trail: { frame: null, window: 5, points: [], times: [], fixed: null },
  shapes: new Map(),   // name -> the frame's geometry from the snapshot (frames that have some)
  show: { axes: true, names: true, links: true, visual: true, collision: false },
};

let fixedInverse = null;  // (the fixed frame's pose in its root)^-1, cached with the rest

/** Forget the poses computed (an edge or the fixed frame changed). */
export function invalidate() {
  state.world = new Map();
  state.drawnIn = new Map();
  fixedInverse = null;
}

export function edgeOf(dq) {
  // a unit dual quaternion [w, x, y, z, dw, dx, dy, dz] -> translation t = 2 d r* and rotation r
  const [a, b, c, d, e, f, g, h] = dq;
  const t = [2 * (-e * b + f * a - g * d + h * c), 2 * (-e * c + f * d + g * a - h * b), 2 * (-e * d - f * c + g * b + h * a)];
  return { translation: t, rotation: [a, b, c, d] };
}

function localOf(f) {
  const [w, x, y, z] = f.rotation;
  return new THREE.Matrix4().compose(new THREE.Vector3(...f.translation), new THREE.Quaternion(x, y, z, w),
    new THREE.Vector3(1, 1, 1));
}

/** The frame's pose in its root (a THREE.Matrix4, cached until `invalidate`). */
export function worldOf(name) {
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
    const local = localOf(f);
    m = f.parent === null || !state.frames.has(f.parent) ? local : m.clone().multiply(local);
    state.world.set(chain[i], m);
  }
  return state.world.get(name);
}

export function rootOf(name) {
  while (state.frames.has(state.frames.get(name)?.parent)) name = state.frames.get(name).parent;
  return name;
}

/** The fixed frame in use: the one chosen, else the first frame's root. */
export function fixedFrame() {
  if (state.fixed && state.frames.has(state.fixed)) return state.fixed;
  return state.names.length ? rootOf(state.names[0]) : null;
}

/** The frame's pose in the fixed frame (a THREE.Matrix4), or null under another root. */
export function drawnPose(name) {
  if (state.drawnIn.has(name)) return state.drawnIn.get(name);
  const fixed = fixedFrame();
  let m = null;
  if (fixed !== null && state.frames.has(name) && rootOf(name) === rootOf(fixed)) {
    if (fixedInverse === null) fixedInverse = worldOf(fixed).clone().invert();
    m = fixedInverse.clone().multiply(worldOf(name));
  }
  state.drawnIn.set(name, m);
  return m;
}

/** The frame's origin in the fixed frame (a THREE.Vector3), or null under another root. */
export function originOf(name) {
  const m = drawnPose(name);
  return m === null ? null : new THREE.Vector3().setFromMatrixPosition(m);
}

/** Seconds since live frame `name` last received samples (null: not live, or none yet). */
export function ageOf(name) {
  const heard = state.live.get(name)?.heard;
  return heard == null ? null : (performance.now() - heard) / 1000;
}

/** The frames whose edges lie between `a` and `b` (each frame below their common
 * ancestor, on either side): a pose of `a` in `b` needs data of the moving ones. */
export function pathBetween(a, b) {
  const up = (n) => { const out = []; while (state.frames.has(n)) { out.push(n); n = state.frames.get(n).parent; } return out; };
  const ua = up(a), ub = up(b);
  const inB = new Set(ub);
  const common = ua.find((n) => inB.has(n));
  const cut = (list) => (common === undefined ? list : list.slice(0, list.indexOf(common)));
  return [...cut(ua), ...cut(ub)];
}

/** The span every moving edge between `a` and `b` has data for, or null (none moves, or no overlap). */
export function commonSpan(a, b) {
  const spans = pathBetween(a, b).filter((n) => state.moving.has(n)).map((n) => state.moving.get(n));
  if (!spans.length || spans.includes(null)) return null;
  const start = Math.max(...spans.map((s) => s[0])), end = Math.min(...spans.map((s) => s[1]));
  return start <= end ? [start, end] : null;
}
