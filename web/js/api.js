// REST client of /api/v1: the token from the login is kept for this tab only
// (sessionStorage), errors become ApiError with the server's code, message and field.
export class ApiError extends Error {
  constructor(status, body) {
    const e = (body && body.error) || {};
    super(e.message || `HTTP ${status}`);
    this.status = status;
    this.code = e.code || "http_error";
    this.field = e.field;
    this.violations = e.violations;
  }
}

const base = "/api/v1";

export const auth = {
  get token() { return sessionStorage.getItem("ankle.token"); },
  get role() { return sessionStorage.getItem("ankle.role"); },
  get user() { return sessionStorage.getItem("ankle.user"); },
  set(token, role, user) {
    sessionStorage.setItem("ankle.token", token);
    sessionStorage.setItem("ankle.role", role);
    sessionStorage.setItem("ankle.user", user);
  },
  clear() { sessionStorage.clear(); },
};

/// Observers watch; therapists and admins may move the robot.
export const isTherapist = () => !!auth.role && auth.role !== "observer";

export async function call(method, path, body, extraHeaders = {}) {
  const headers = { ...extraHeaders };
  if (auth.token) headers.Authorization = `Bearer ${auth.token}`;
  if (body !== undefined) headers["Content-Type"] = "application/json";
  const res = await fetch(base + path, {
    method, headers, body: body === undefined ? undefined : JSON.stringify(body),
  });
  const type = res.headers.get("Content-Type") || "";
  const data = type.startsWith("application/json") ? await res.json() : await res.text();
  if (!res.ok) throw new ApiError(res.status, data);
  return data;
}

export const get = (path) => call("GET", path);
export const post = (path, body, headers) => call("POST", path, body ?? {}, headers);
export const patch = (path, body) => call("PATCH", path, body);

/// The emergency stop: sent with the token when there is one and without it otherwise, so
/// that it works on every page, logged in or not (docs/api.md, "Emergency stop"). Never
/// waits for anything else; `keepalive` lets it leave even while the page unloads.
export async function estop() {
  const headers = { "Content-Type": "application/json" };
  if (auth.token) headers.Authorization = `Bearer ${auth.token}`;
  const res = await fetch(`${base}/device/estop`, { method: "POST", headers, body: "{}", keepalive: true });
  if (!res.ok) throw new ApiError(res.status, await res.json().catch(() => ({})));
  return res.json();
}

/// A text file from the API (the bearer token rules out a plain link).
export async function fetchText(path) {
  const res = await fetch(base + path, { headers: { Authorization: `Bearer ${auth.token}` } });
  if (!res.ok) throw new ApiError(res.status, await res.json().catch(() => ({})));
  return res.text();
}

/// Offers `text` as a file named `name`.
export function saveText(text, name, type = "text/csv") {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = document.createElement("a");
  a.href = url;
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

/// A file from the API (the bearer token rules out a plain link): saved under `name`.
export async function download(path, name) {
  const res = await fetch(base + path, { headers: { Authorization: `Bearer ${auth.token}` } });
  if (!res.ok) throw new ApiError(res.status, await res.json().catch(() => ({})));
  const url = URL.createObjectURL(await res.blob());
  const a = document.createElement("a");
  a.href = url;
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}
