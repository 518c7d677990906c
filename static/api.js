// The REST client: calls of the server's HTTP API (api/openapi.yaml). A
// failure is thrown as the server's JSON error, {code, message, field}, or
// one made here in the same shape (`network`, `bad_response`, `http_NNN`).
//
// A server with `--auth tokens` wants `Authorization: Bearer <token>`: the
// token the person gave is kept in this tab's session storage only (gone
// when the tab closes; never in local storage or a cookie). A 401, 403 or
// 429 is also announced as a `telar-refused` event on `window`, for the
// page to say what happened (and, on 401, to ask for a token).

const TOKEN_KEY = "telar-token";

export const token = () => sessionStorage.getItem(TOKEN_KEY);

export function setToken(t) {
  if (t) sessionStorage.setItem(TOKEN_KEY, t);
  else sessionStorage.removeItem(TOKEN_KEY);
}

export async function api(method, path, body) {
  const opts = { method, headers: {} };
  const t = token();
  if (t) opts.headers.Authorization = `Bearer ${t}`;
  if (body !== undefined) {
    opts.headers["Content-Type"] = "application/json";
    opts.body = JSON.stringify(body);
  }
  let res;
  try {
    res = await fetch(path, opts);
  } catch (e) {
    throw { code: "network", message: `cannot reach the server (${e.message})` };
  }
  const text = await res.text();
  let json = null;
  try {
    json = text ? JSON.parse(text) : null;
  } catch {
    throw { code: "bad_response", message: `HTTP ${res.status}: ${text.slice(0, 200)}` };
  }
  if (!res.ok) {
    const error = (json && json.error) || { code: `http_${res.status}`, message: text };
    if ([401, 403, 429].includes(res.status)) {
      const retry = res.headers.get("Retry-After");
      window.dispatchEvent(new CustomEvent("telar-refused", { detail: { status: res.status, error, retry } }));
    }
    throw error;
  }
  return json;
}

export const sessionPath = (id) => `/api/v1/sessions/${encodeURIComponent(id)}`;

// POST /api/v1/sessions: {spec, mode, speed, fps} -> the session.
export const createSession = (body) => api("POST", "/api/v1/sessions", body);

export const getSession = (id) => api("GET", sessionPath(id));

export const deleteSession = (id) => api("DELETE", sessionPath(id));

// GET /api/v1/runs: the catalogue, newest first.
export const listRuns = (query = "") => api("GET", `/api/v1/runs${query}`);

// POST /api/v1/sessions {replay}: session `id` again from its log.
export const replaySession = (id, mode) => api("POST", "/api/v1/sessions", mode ? { replay: id, mode } : { replay: id });

// POST /api/v1/sessions/{id}/ticket: a single-use ticket for the stream.
export const streamTicket = (id) => api("POST", `${sessionPath(id)}/ticket`, {});

// POST /api/v1/sessions/{id}/restore: a new live session from its last checkpoint.
export const restoreSession = (id) => api("POST", `${sessionPath(id)}/restore`, {});

// POST /api/v1/sessions/{id}/fork: a new live session from a frame's step.
export const forkSession = (id, atStep) => api("POST", `${sessionPath(id)}/fork`, { at_step: atStep });
