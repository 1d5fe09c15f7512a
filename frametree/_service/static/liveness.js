// Live frames that go quiet: each live frame's last samples are timed (from the snapshot's
// `age`, then from the `samples` events as they come); one that has had none for
// `state.timeout` seconds (RViz's frame timeout, 15 s by default) is drawn faded, its label
// saying how long ago its last sample came. A live frame with no samples yet is faded too.

import { ageOf, state } from "./model.js";
import { $ } from "./util.js";
import { requestRender, scheduleRebuild } from "./view.js";

const CHECK_MS = 250;
const listeners = [];  // called after every check (the tree's tooltips)

/** Call `fn()` after every check of the ages. */
export function onAges(fn) {
  listeners.push(fn);
}

/** The live frames of a snapshot, each last heard `age` seconds ago. */
export function liveFrom(frames) {
  const now = performance.now();
  state.live = new Map(frames.filter((f) => f.live).map((f) => [f.name, {
    heard: f.age == null ? null : now - 1000 * f.age, stamp: f.time_range ? f.time_range[1] : null }]));
}

/** Samples of live frame `name` came in, the newest stamped `stamp`. */
export function heard(name, stamp) {
  const entry = state.live.get(name);
  if (entry) Object.assign(entry, { heard: performance.now(), stamp: Math.max(stamp, entry.stamp ?? -Infinity) });
}

/** Seconds without samples before a live frame fades. */
export function setTimeoutSeconds(seconds) {
  if (!(seconds > 0)) throw new Error(`fade timeout: expected a positive number of seconds, got ${seconds}`);
  state.timeout = seconds;
  $("fade-timeout").value = String(seconds);
  check();
}

/** Fade the live frames quiet for longer than the timeout, and show the others again. */
export function check() {
  const stale = new Set([...state.live.keys()].filter((n) => state.frames.has(n) && !(ageOf(n) <= state.timeout)));
  const changed = stale.size !== state.stale.size || [...stale].some((n) => !state.stale.has(n));
  state.stale = stale;
  if (changed) scheduleRebuild();
  else if (stale.size) requestRender();  // (the ages in the labels)
  for (const fn of listeners) fn();
}

export function wireLiveness() {
  const input = $("fade-timeout");
  input.value = String(state.timeout);
  input.addEventListener("change", () => {
    const v = Number(input.value);
    if (v > 0) setTimeoutSeconds(v);
    else input.value = String(state.timeout);
  });
  setInterval(check, CHECK_MS);
}
