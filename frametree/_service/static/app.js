// The frametree web viewer: the live scene of `frametree serve` in 3-D.
//
// The modules: model.js (the frames and their poses in the fixed frame), view.js (the
// three.js scene, camera and labels), geometry.js (frames' shapes, made by shapes.js),
// timeline.js (time: scrub, play, the live edge), trails.js, liveness.js (live frames that
// go quiet fade), panels.js (the side panel), stream.js (the snapshot and GET /events).
// This one wires the page's controls to them and exposes `window.frametreeViewer` (the
// page's state and actions, for tests and for the curious).

import { check, onAges, setTimeoutSeconds, wireLiveness } from "./liveness.js";
import { meshCounts } from "./meshes.js";
import { ageOf, drawnPose, fixedFrame, invalidate, originOf, state } from "./model.js";
import { select, showAges, showPose, syncLists } from "./panels.js";
import { connect } from "./stream.js";
import { onTimeChange, pause, play, refreshTrailNow, setSpeed, setTime, timeShown, wireTimeline } from "./timeline.js";
import { refreshTrail } from "./trails.js";
import { $, setToken } from "./util.js";
import * as view from "./view.js";

/** Draw poses in frame `name` (null: the first root); the view is fitted to it again. */
function setFixed(name) {
  state.fixed = name || null;
  $("fixed-frame").value = state.fixed ?? "";
  invalidate();
  view.refit();
  view.scheduleRebuild();
  return refreshTrailNow();
}

/** Keep frame `name` in view (null: stop following). */
function setFollow(name) {
  state.follow = name || null;
  $("follow-frame").value = state.follow ?? "";
  view.scheduleRebuild();
}

/** The trail of frame `name` (null: none) over the last `window` seconds (kept when omitted). */
function setTrail(name, window) {
  state.trail.frame = name || null;
  if (window !== undefined) {
    if (!(window > 0)) throw new Error(`trail window: expected a positive number of seconds, got ${window}`);
    state.trail.window = window;
  }
  $("trail-frame").value = state.trail.frame ?? "";
  $("trail-window").value = String(state.trail.window);
  return refreshTrail(timeShown());
}

function wire() {
  let down = null;
  const canvas = $("scene");
  canvas.addEventListener("pointerdown", (e) => { down = [e.clientX, e.clientY]; });
  canvas.addEventListener("pointerup", (e) => {
    if (down && Math.hypot(e.clientX - down[0], e.clientY - down[1]) < 5) pick(e.clientX, e.clientY);
    down = null;
  });
  $("tree").addEventListener("click", (e) => {
    const name = e.target.dataset?.frame;
    if (!name) return;
    select(name);
    view.centre(name);  // found by name: bring it to the middle
  });
  $("search").addEventListener("input", syncListsNow);
  $("pose-ref").addEventListener("change", (e) => { state.ref = e.target.value; showPose(); });
  $("fixed-frame").addEventListener("change", (e) => setFixed(e.target.value));
  $("follow-frame").addEventListener("change", (e) => setFollow(e.target.value));
  $("trail-frame").addEventListener("change", (e) => setTrail(e.target.value));
  $("trail-window").addEventListener("change", (e) => {
    const v = Number(e.target.value);
    if (v > 0) setTrail(state.trail.frame, v);
    else e.target.value = String(state.trail.window);
  });
  for (const box of document.querySelectorAll("#show input[type=checkbox]")) {
    box.checked = state.show[box.dataset.show];
    box.addEventListener("change", () => view.setShown(box.dataset.show, box.checked));
  }
  $("token-form").addEventListener("submit", (e) => {
    e.preventDefault();
    setToken($("token").value.trim());
    connect();
  });
  window.addEventListener("hashchange", () => { setToken(null); connect(); });
  window.addEventListener("resize", view.requestRender);
  wireTimeline();
  wireLiveness();
  onAges(showAges);
  onTimeChange(() => { if (state.selected) showPose(); });
}

function syncListsNow() {
  state.structure++;  // (the search changed the rows, not the frames)
  syncLists();
}

function pick(clientX, clientY) {
  const name = view.frameAt(clientX, clientY);
  if (name !== null) select(name);
  return name;
}

view.afterRebuild(syncLists);  // the lists again when frames came or went

window.frametreeViewer = {
  state,
  /** frame name -> {parent, translation, rotation [w, x, y, z], origin [x, y, z] and matrix
   * (16 numbers, column-major) in the fixed frame (null if not drawn), drawn, age, stale} */
  frames() {
    return Object.fromEntries(state.names.map((n) => {
      const m = drawnPose(n);
      return [n, { ...state.frames.get(n), origin: m && originOf(n).toArray(), matrix: m && m.toArray(),
        drawn: m !== null, age: ageOf(n), stale: state.stale.has(n), label: view.labelOf(n) }];
    }));
  },
  screenOf: view.screenOf,
  select,
  pick,
  /** the time line: {range, at (null: live), live, shown (the time drawn), playing, speed, moving} */
  time() {
    return { range: state.range, at: state.at, live: state.at === null, shown: timeShown(),
      drawnAt: state.shownAt, playing: state.playing, speed: state.speed, moving: Object.fromEntries(state.moving) };
  },
  setTime,
  play,
  pause,
  setSpeed,
  setFixed,
  fixedFrame,
  setFollow,
  setTrail,
  /** the trail: {frame, window, times, points [[x, y, z], ...] in `fixed`} */
  trail: () => ({ ...state.trail }),
  setFadeTimeout: setTimeoutSeconds,
  checkAges: check,
  setShown: view.setShown,
  /** show or hide "axes", "names", "links", "visual" or "collision", as the checkboxes do */
  show: view.setShown,
  /** every shape drawn: {frame, role, shape, visible, color [r, g, b] | null (a wire frame),
   * matrix (16 numbers, column-major) in the fixed frame (null when hidden)} */
  shapes: view.shapesDrawn,
  /** the mesh files: how many are {loading, loaded, failed} (a failed one is in the console) */
  meshes: meshCounts,
  /** requestAnimationFrame timing over `n` frames, each redrawing every pose (see view.measure) */
  measure: view.measure,
  /** the camera's target (where it looks) in the fixed frame */
  target: () => view.controls.target.toArray(),
};

wire();
connect();
