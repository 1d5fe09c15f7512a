// Trails: where a chosen frame's origin has been, in the fixed frame, over the last
// `window` seconds up to the time shown, as a line. Its points are the service's poses
// (one POST /poses with TRAIL_POINTS times), over the part of the window every moving
// edge between the two frames has data for; a frame nothing moves under has no trail.

import { commonSpan, edgeOf, fixedFrame, state } from "./model.js";
import { latestOnly, postPoses } from "./util.js";
import { drawTrail } from "./view.js";

const TRAIL_POINTS = 120;
let wanted = null;  // the time shown the trail should end at

async function compute() {
  const trail = state.trail, fixed = fixedFrame(), t = wanted;
  const span = trail.frame && state.frames.has(trail.frame) && fixed !== null && t !== null
    ? commonSpan(trail.frame, fixed) : null;
  let points = [], times = [];
  if (span !== null) {
    const end = Math.min(Math.max(t, span[0]), span[1]);
    const start = Math.max(span[0], end - trail.window);
    const n = end > start ? TRAIL_POINTS : 1;
    times = Array.from({ length: n }, (_, i) => (n === 1 ? end : start + (end - start) * i / (n - 1)));
    const poses = await postPoses({ frames: [trail.frame], relative_to: fixed, at: times }).catch(() => null);
    points = poses ? poses[0].dual_quaternion.map((dq) => edgeOf(dq).translation) : [];
    if (!poses) times = [];
  }
  Object.assign(trail, { points, times, fixed });
  drawTrail();
}

const run = latestOnly(compute);

/** Draw the trail again, ending at time `t` (null: none shown); resolves once it is drawn. */
export function refreshTrail(t) {
  wanted = t;
  return run();
}
