// Live data: start-up joins the change stream without a gap: open GET /events, wait for its
// first comment (the subscription is live), then fetch GET /viewer/snapshot (every frame's
// pose in its parent and geometry, live frames' ages, and the seq of the last event) and apply the
// buffered events newer than it. Every later event moves one frame or brings samples; a
// "reloaded", "bulk", "resync" or "cleared" event, or new live frames, read the snapshot
// again. Reads carry `Authorization: Bearer TOKEN` when the user gave one; /events is read
// with fetch for that reason (EventSource cannot send headers).

import { heard, liveFrom } from "./liveness.js";
import { edgeOf, invalidate, state } from "./model.js";
import { schedulePose, setStatus, showPose } from "./panels.js";
import { refetch, refreshTrailNow, updateRange } from "./timeline.js";
import { authHeaders, hasToken } from "./util.js";
import { scheduleRebuild } from "./view.js";

function load(snapshot) {
  state.names = snapshot.frames.map((f) => f.name);
  state.frames = new Map(snapshot.frames.map((f) => [f.name, { parent: f.parent, translation: f.translation, rotation: f.rotation }]));
  state.moving = new Map(snapshot.frames.filter((f) => "time_range" in f).map((f) => [f.name, f.time_range]));
  state.shapes = new Map(snapshot.frames.filter((f) => f.geometry).map((f) => [f.name, f.geometry]));
  state.history = snapshot.history ?? null;
  liveFrom(snapshot.frames);
  updateRange();
  invalidate();
  state.structure++;
  state.seq = snapshot.seq;
  state.unit = snapshot.length_unit;
  state.loads++;
}

function applySamples(frames) {
  for (const [name, { stamps, dual_quaternions: dqs }] of Object.entries(frames || {})) {
    const f = state.frames.get(name);
    if (!f || !stamps.length) continue;
    let first = 0, last = 0;
    stamps.forEach((t, i) => { if (t < stamps[first]) first = i; if (t > stamps[last]) last = i; });
    heard(name, stamps[last]);
    const span = state.moving.get(name) || [stamps[first], stamps[last]];
    state.moving.set(name, [Math.min(span[0], stamps[first]), Math.max(span[1], stamps[last])]);
    if (stamps[last] >= span[1] && state.at === null) state.frames.set(name, { ...f, ...edgeOf(dqs[last]) });
  }
  updateRange();
}

/** Apply one event; true if the snapshot must be read again instead. */
function apply(event) {
  if (event.seq <= state.seq) return false;
  state.seq = event.seq;
  invalidate();
  const { kind, frame } = event;
  if (kind === "deleted") {
    state.frames.delete(frame);
    state.moving.delete(frame);
    state.live.delete(frame);
    state.names = state.names.filter((n) => n !== frame);
    state.structure++;
  } else if (kind === "created" || kind === "replaced") {
    if (!state.frames.has(frame) || state.frames.get(frame).parent !== event.parent) state.structure++;
    if (!state.frames.has(frame)) state.names.push(frame);
    const t = event.transform;
    state.frames.set(frame, { parent: event.parent, translation: t.translation,
      rotation: [t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z] });
  } else if (kind === "samples") {
    if (event.declared?.length) return true;  // new live frames
    applySamples(event.frames);
    if (state.at === null) refreshTrailNow();
  }
  return kind === "reloaded" || kind === "bulk" || kind === "resync" || kind === "cleared";
}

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

/** (Re)open the stream and read the scene from the start. */
export async function connect() {
  connection?.abort();
  const controller = new AbortController();
  connection = controller;
  const { signal } = controller;
  let synced = false;
  let pending = [];
  const resync = async () => {
    synced = false;
    load(await fetchSnapshot(signal));
    if (state.at !== null) await refetch();  // the snapshot's edges are the newest samples
    else refreshTrailNow();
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
      state.structure++;
      invalidate();
      scheduleRebuild();
      setStatus("needs-token", hasToken() ? "wrong token" : "reads need a token: enter it above");
      return;
    }
    setStatus("reconnecting", "connection lost; reconnecting…");
  }
  setTimeout(() => { if (connection === controller) connect(); }, 1000);
}
