// Thin client of the public REST API (docs/api-contract.md).
// The token lives in sessionStorage: it survives a reload of the tab but not
// the closing of the browser, which is what a shared lab machine needs.

const TOKEN_KEY = "railcorr.token";

export class ApiError extends Error {
  /** status: HTTP status; detail: the server's "detail" (string or list of {field, message}). */
  constructor(status, detail) {
    super(typeof detail === "string" ? detail : `HTTP ${status}`);
    this.status = status;
    this.detail = detail;
  }
}

export function getToken() {
  return sessionStorage.getItem(TOKEN_KEY);
}

export function setToken(token) {
  sessionStorage.setItem(TOKEN_KEY, token);
}

export function clearToken() {
  sessionStorage.removeItem(TOKEN_KEY);
}

// Called when any request answers 401, so the app can send the user back to
// the sign-in page with a clear message.
let onUnauthorized = () => {};
export function setUnauthorizedHandler(fn) {
  onUnauthorized = fn;
}

/** JSON request to /api/...; throws ApiError on a non-2xx answer. */
export async function api(path, { method = "GET", body, query, token } = {}) {
  const url = new URL(`/api${path}`, location.origin);
  if (query) {
    for (const [key, value] of Object.entries(query)) {
      if (value === undefined || value === null || value === "") continue;
      for (const v of Array.isArray(value) ? value : [value]) url.searchParams.append(key, v);
    }
  }
  const headers = { Accept: "application/json" };
  const bearer = token ?? getToken();
  if (bearer) headers.Authorization = `Bearer ${bearer}`;
  if (body !== undefined) headers["Content-Type"] = "application/json";
  let response;
  try {
    response = await fetch(url, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  } catch (err) {
    throw new ApiError(0, `the server cannot be reached (${err.message})`);
  }
  const text = await response.text();
  let data = null;
  if (text) {
    try {
      data = JSON.parse(text);
    } catch {
      data = text;
    }
  }
  if (!response.ok) {
    const detail = data && typeof data === "object" && "detail" in data ? data.detail : data || response.statusText;
    if (response.status === 401 && token === undefined) onUnauthorized(detail);
    throw new ApiError(response.status, detail);
  }
  return data;
}

/** URL with ?token= for what cannot send headers (EventSource, download links). */
export function tokenUrl(path, query = {}) {
  const url = new URL(`/api${path}`, location.origin);
  for (const [key, value] of Object.entries(query)) url.searchParams.set(key, value);
  url.searchParams.set("token", getToken() || "");
  return url.pathname + url.search;
}

/**
 * Subscribe to an SSE route; onRun(run) is called for every "run" event.
 * Returns a function that closes the stream. EventSource reconnects by itself
 * after a network error, so nothing else is needed for "live without reload".
 */
export function subscribe(path, onRun, onStateChange = () => {}) {
  const source = new EventSource(tokenUrl(path));
  source.addEventListener("run", (event) => {
    try {
      onRun(JSON.parse(event.data));
    } catch (err) {
      console.warn("bad SSE data", err);
    }
  });
  source.onopen = () => onStateChange("open");
  source.onerror = () => onStateChange(source.readyState === EventSource.CLOSED ? "closed" : "reconnecting");
  return () => source.close();
}
