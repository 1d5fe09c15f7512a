// Small helpers every module of the viewer shares: the DOM, numbers as text, the token,
// and requests to the service.

export const $ = (id) => document.getElementById(id);

const tokenInAddress = () => new URLSearchParams(location.hash.slice(1)).get("token") || "";
let token = tokenInAddress();

/** The token reads carry: `null` to take it from the address again (#token=...). */
export function setToken(value) {
  token = value === null ? tokenInAddress() : value;
}

export function hasToken() {
  return token !== "";
}

export function authHeaders() {
  return token ? { Authorization: `Bearer ${token}` } : {};
}

/** A number for reading: six significant digits, tiny values as 0. */
export function fmt(v) {
  const r = Math.abs(v) < 5e-13 ? 0 : v;
  return Number(r.toPrecision(6)).toString();
}

/** A time in seconds: wall-clock stamps (large) with milliseconds, others as `fmt`. */
export function fmtTime(t) {
  return Math.abs(t) >= 1e5 ? t.toFixed(3) : fmt(t);
}

/** An age in seconds, as a person reads it: "0.4 s", "12 s", "3 min 5 s". */
export function fmtAge(seconds) {
  if (seconds < 10) return `${seconds.toFixed(1)} s`;
  if (seconds < 60) return `${Math.round(seconds)} s`;
  return `${Math.floor(seconds / 60)} min ${Math.round(seconds % 60)} s`;
}

/** `fn` wrapped so that any number of calls before the next animation frame run it once;
 * `.pending` says whether a run is waiting for that frame (set it false to drop that run:
 * `fn` was called directly meanwhile). */
export function oncePerFrame(fn) {
  const run = () => {
    if (!run.pending) {
      run.pending = true;
      requestAnimationFrame(() => { if (run.pending) { run.pending = false; fn(); } });
    }
  };
  run.pending = false;
  return run;
}

/** `POST /poses` with `body` ({frames, relative_to, at?}): its `poses`, or `null` if refused. */
export async function postPoses(body) {
  const resp = await fetch("poses", { method: "POST", headers: { ...authHeaders(), "Content-Type": "application/json" },
    body: JSON.stringify(body), cache: "no-store" });
  return resp.ok ? (await resp.json()).poses : null;
}

/** `work()` run again and again, one run at a time: `run()` starts it, or, while a run is
 * under way, marks that another must follow it (the newest request wins; none pile up).
 * `run()` resolves when the run that sees this request's state is done. */
export function latestOnly(work) {
  let busy = null, again = false;
  const run = async () => {
    if (busy) { again = true; while (busy) await busy; return; }
    do {
      again = false;
      busy = work();
      try { await busy; } finally { busy = null; }
    } while (again);
  };
  return run;
}
