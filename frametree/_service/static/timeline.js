// Time: the time line over the moving frames' data (keyframes of the file, samples of live
// frames), from the first sample any of them holds to the newest. At the live edge (the
// default, `state.at === null`) each moving frame shows its newest sample and follows the
// streamed ones; scrubbing, or playing (0.25x to 4x), leaves it, and "live" (or the slider's
// last notch, or playing up to the newest time) goes back.
//
// The edges at a time are the service's (GET /viewer/edges, one request at a time: while
// playing the newest time asked wins). A frame with no data at that time (before its first
// sample, after its last) is shown at its nearest sample.

import { invalidate, state } from "./model.js";
import { refreshTrail } from "./trails.js";
import { $, authHeaders, fmt, fmtTime, latestOnly } from "./util.js";
import { scheduleRebuild } from "./view.js";

const STEPS = 1000;    // slider notches over the range; notch STEPS + 1 is "live"
export const SPEEDS = [0.25, 0.5, 1, 2, 4];
const listeners = [];  // called when the time shown changes (the pose panel)

/** Call `fn()` whenever the time shown changes. */
export function onTimeChange(fn) {
  listeners.push(fn);
}

/** The time line's range again, from `state.moving`, a live frame's span cut to its history. */
export function updateRange() {
  for (const [name, span] of state.moving) {
    if (span && state.live.has(name) && state.history !== null) span[0] = Math.max(span[0], span[1] - state.history);
  }
  const spans = [...state.moving.values()].filter((s) => s !== null);
  state.range = spans.length ? [Math.min(...spans.map((s) => s[0])), Math.max(...spans.map((s) => s[1]))] : null;
  $("time").hidden = state.range === null;
  if (state.range === null) { state.at = null; pause(); }
  showTime();
}

/** The time the scene is shown at: the time line's, or at the live edge the newest time. */
export function timeShown() {
  return state.at ?? state.range?.[1] ?? null;
}

/** The trail again, ending at the time shown (new samples, a new fixed frame). */
export function refreshTrailNow() {
  return refreshTrail(timeShown());
}

function showTime() {
  if (state.range === null) return;
  const [start, end] = state.range;
  $("time-slider").value = state.at === null ? STEPS + 1 : Math.round((state.at - start) / ((end - start) || 1) * STEPS);
  $("time-value").textContent = state.at === null ? `live · t = ${fmtTime(end)} s` : `t = ${fmtTime(state.at)} s`;
  $("time-range").textContent = `${fmtTime(start)} … ${fmtTime(end)} s (${fmt(end - start)} s)`;
  $("time-live").classList.toggle("on", state.at === null);
  $("time-play").textContent = state.playing ? "❚❚ pause" : "▶ play";
  $("time-play").setAttribute("aria-pressed", String(state.playing));
}

/** The moving frames' edges at `at` (null: their newest samples; GET /viewer/edges, each
 * frame at its nearest sample when `at` is outside its data). */
async function fetchEdges(at) {
  const query = at === null ? "" : `?${new URLSearchParams({ at: String(at) })}`;
  const resp = await fetch(`viewer/edges${query}`, { headers: authHeaders(), cache: "no-store" }).catch(() => null);
  if (resp?.ok) {
    for (const { name, translation, rotation, clamped } of (await resp.json()).edges) {
      const f = state.frames.get(name);
      if (f) state.frames.set(name, { ...f, translation, rotation, clamped });
    }
  }
  invalidate();
  state.shownAt = at;
  state.timed++;
  scheduleRebuild();
  refreshTrail(timeShown());
  for (const fn of listeners) fn();
}

const fetchLatest = latestOnly(() => fetchEdges(state.at));

/** The edges at the time line's time again (after a snapshot read while away from live). */
export function refetch() {
  return fetchLatest();
}

/** Show the scene at time `at` in seconds (null: live); resolves once the edges are in. */
export async function setTime(at) {
  state.at = at === null || state.range === null ? null : Math.min(Math.max(at, state.range[0]), state.range[1]);
  if (state.at === null) pause();
  showTime();
  await fetchLatest();
}

let loops = 0;  // the play loop under way (an older one stops)

/** Play from the time line's time (from the start when at the live edge). */
export function play() {
  if (state.range === null) return;
  if (state.at === null || state.at >= state.range[1]) state.at = state.range[0];
  state.playing = true;
  showTime();
  fetchLatest();
  const mine = ++loops;
  let last = null;
  const tick = (now) => {
    if (!state.playing || mine !== loops) return;
    const next = state.at + (last === null ? 0 : (now - last) / 1000) * state.speed;
    last = now;
    if (state.range === null || next >= state.range[1]) { setTime(null); return; }  // caught up: live
    state.at = next;
    showTime();
    fetchLatest();
    requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
}

export function pause() {
  state.playing = false;
  showTime();
}

export function setSpeed(speed) {
  if (!SPEEDS.includes(speed)) throw new Error(`speed: expected one of ${SPEEDS.join(", ")}, got ${speed}`);
  state.speed = speed;
  $("time-speed").value = String(speed);
}

export function wireTimeline() {
  $("time-slider").addEventListener("input", (e) => {
    const v = Number(e.target.value);
    if (state.range === null) return;
    const [start, end] = state.range;
    setTime(v > STEPS ? null : start + (end - start) * v / STEPS);
  });
  $("time-live").addEventListener("click", () => setTime(null));
  $("time-play").addEventListener("click", () => (state.playing ? pause() : play()));
  const speed = $("time-speed");
  speed.replaceChildren(...SPEEDS.map((s) => new Option(`${s}×`, String(s), s === 1, s === state.speed)));
  speed.addEventListener("change", () => setSpeed(Number(speed.value)));
}
