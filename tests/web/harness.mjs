// The browser tests' harness (tests/web/ui_test.mjs): a real ankled on the simulated device
// with a fresh data directory, REST for set-up and checks, Debian's chromium through
// playwright-core with a fresh profile, the helpers the tests share, and the runner, whose
// last line is "N passed, N failed".
import { spawn, spawnSync } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import net from "node:net";
import os from "node:os";
import path from "node:path";

import { CHROMIUM, SHOTS, launchContext, root } from "./browser.mjs";

export { CHROMIUM, SHOTS, root };
export const ANKLED = process.env.ANKLED_BIN || path.join(root, "build/bin/ankled");
export const PASSWORD = "therapist-pass-1";
/// A date and time as the tablet shows them in the tests' locale (en-GB, Intl's medium date and
/// short time): "24 Dec 2026, 16:16".
export const DATE_RE = /\d{1,2} [A-Z][a-z]{2,3} \d{4}, \d\d:\d\d/;
export const ONLY = process.env.UI_TEST_ONLY ? new RegExp(process.env.UI_TEST_ONLY) : null;

export function freePort() {
  return new Promise((resolve) => {
    const s = net.createServer();
    s.listen(0, "127.0.0.1", () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

/// ankled's `args` with the nodes' heartbeat consumer at 500 ms unless their --config sets it,
/// as tests/api/conftest.py's stall_tolerant (why: there): a copy of that file with the key
/// under [device], or a file of its own, in a directory of their own (not the data directory).
const stallConfigDir = mkdtempSync(path.join(os.tmpdir(), "ankled-stall-config-"));
export function stallTolerant(args) {
  const dir = stallConfigDir;
  const key = "master_heartbeat_consumer_ms";
  const line = `${key} = 500  # tests/web/harness.mjs: stallTolerant\n`;
  const out = [...args];
  const at = out.indexOf("--config") + 1;
  let text = "[device]\n" + line;
  let file = path.join(dir, "stall-tolerant.toml");
  if (at > 0) {
    text = readFileSync(out[at], "utf8");
    if (new RegExp(`^\\s*${key}\\s*=`, "m").test(text)) return out;
    text = /^\[device\][ \t]*$/m.test(text)
      ? text.replace(/^\[device\][ \t]*\n/m, (m) => m + line)
      : text + "\n[device]\n" + line;
    file = path.join(dir, "stall-tolerant-" + path.basename(out[at]));
    out[at] = file;
  } else {
    out.push("--config", file);
  }
  writeFileSync(file, text);
  return out;
}

/// A real ankled on the simulated device; `args` go on its command line (e.g. --config FILE),
/// and may be changed between a stop and the next start.
/// `simulate`: false for a device on the bus of `args`' configuration; `health`: the status
/// /health answers once it serves (503 for a device refused at boot).
export class Daemon {
  constructor(dataDir, port, args = [], { simulate = true, health = 200 } = {}) {
    Object.assign(this, { dataDir, port, args, simulate, health });
  }

  async start() {
    this.proc = spawn(ANKLED, ["--data-dir", this.dataDir, "--listen", `127.0.0.1:${this.port}`,
      ...(this.simulate ? ["--simulate"] : []), ...stallTolerant(this.args)],
      { stdio: ["ignore", "pipe", "pipe"] });
    this.proc.stderr.on("data", () => {});
    await new Promise((resolve, reject) => {
      const timer = setTimeout(() => reject(new Error("ankled did not start")), 20000);
      this.proc.stdout.on("data", (d) => {
        if (String(d).includes("tablet UI at")) { clearTimeout(timer); resolve(); }
      });
      this.proc.on("exit", (code) => reject(new Error(`ankled exited with ${code}`)));
    });
    for (let i = 0; i < 100; i++) {
      try {
        if ((await fetch(`http://127.0.0.1:${this.port}/api/v1/health`)).status === this.health) return;
      } catch { /* not yet */ }
      await new Promise((r) => setTimeout(r, 50));
    }
    throw new Error("ankled did not answer");
  }

  async stop() {
    if (!this.proc || this.proc.exitCode !== null) return;
    const exited = new Promise((r) => this.proc.on("exit", r));
    this.proc.kill("SIGTERM");
    await exited;
  }
}

/// Adds accounts of `role` (PASSWORD) to the database in `dir`.
export function addUsers(dir, users = ["therapist"], role = "therapist") {
  for (const user of users) {
    const add = spawnSync(ANKLED, ["user", "add", user, "--role", role, "--password-stdin", "--data-dir", dir],
      { input: `${PASSWORD}\n` });
    if (add.status !== 0) throw new Error(`user add failed: ${add.stderr}`);
  }
}
export const dataDir = mkdtempSync(path.join(os.tmpdir(), "ankle-ui-"));
addUsers(dataDir, ["therapist", "colleague"]);
addUsers(dataDir, ["admin"], "admin");
export const daemon = new Daemon(dataDir, await freePort());
await daemon.start();
export const url = `http://127.0.0.1:${daemon.port}/`;
export const API = `http://127.0.0.1:${daemon.port}/api/v1`;

/// A TOML configuration file for ankled, written into the data directory; returns its path.
export function writeConfig(name, toml) {
  const file = path.join(dataDir, name);
  writeFileSync(file, toml);
  return file;
}

/// REST from the test itself (set-up and checks), as the therapist.
export const rest = {
  token: null,
  async login() {
    const r = await fetch(`${API}/auth/login`, { method: "POST", body: JSON.stringify({ username: "therapist", password: PASSWORD }) });
    this.token = (await r.json()).token;
  },
  async call(method, p, body) {
    const r = await fetch(API + p, { method, headers: { Authorization: `Bearer ${this.token}` }, body: body ? JSON.stringify(body) : undefined });
    const type = r.headers.get("Content-Type") || "";
    return { status: r.status, body: type.startsWith("application/json") ? await r.json() : await r.text() };
  },
  get(p) { return this.call("GET", p); },
  post(p, b = {}) { return this.call("POST", p, b); },
};
await rest.login();

// A fresh profile per run.
export const profileDir = mkdtempSync(path.join(os.tmpdir(), "ankle-chromium-"));
export const context = await launchContext(profileDir);
export const consoleErrors = [];
export let expectRefused = false;  // set only while the reconnect test has stopped the daemon
export function watch(p) {
  p.on("console", (m) => {
    if (m.type() !== "error") return;
    const text = m.text();
    if (expectRefused && /ERR_CONNECTION_REFUSED|WebSocket connection to .* failed/.test(text)) return;
    consoleErrors.push(text);
  });
  p.on("pageerror", (e) => consoleErrors.push(`page error: ${e.message}`));
  p.setDefaultTimeout(20000);
  return p;
}
/// Drops the console errors since `before` that `expected` matches: the refusals a test
/// provokes on purpose (the browser logs each failed request), and only those.
export function allowConsoleErrors(before, expected) {
  const seen = consoleErrors.splice(before);
  consoleErrors.push(...seen.filter((m) => !expected.test(m)));
}
export let page = watch(context.pages()[0] ?? await context.newPage());

export const text = (sel, p = page) => p.locator(sel).innerText();
export async function waitText(sel, re, timeout = 30000, p = page) {
  await p.waitForFunction(([s, src, flags]) => new RegExp(src, flags).test(document.querySelector(s)?.innerText ?? ""),
    [sel, re.source, re.flags], { timeout });
}
/// Resolves once the page has laid out and painted what it had to (two animation frames: the
/// charts' ResizeObserver redraws in the first), instead of a fixed sleep.
export const settled = (p = page) => p.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
/// Screenshots at both tablet sizes; `focus`: a selector scrolled into view in each.
export async function shoot(name, p = page, focus = null) {
  for (const [w, h] of [[1280, 800], [800, 1280]]) {
    await p.setViewportSize({ width: w, height: h });
    if (focus) await p.locator(focus).evaluate((e) => e.scrollIntoView({ block: "center" }));
    await settled(p);
    await p.screenshot({ path: path.join(SHOTS, `${name}-${w}x${h}.png`), fullPage: false });
  }
  await p.setViewportSize({ width: 1280, height: 800 });
}
export function assert(cond, message) { if (!cond) throw new Error(message); }
export const tab = (name, p = page) => p.locator(`.tab[data-tab="${name}"]`).click();
export const alarms = (p = page) => p.locator('#banners [data-kind="alarm"]');
export async function deviceState() { return (await rest.get("/device")).body; }
export async function waitDevice(pred, what, timeout = 20000) {
  const end = Date.now() + timeout;
  while (Date.now() < end) {
    const d = await deviceState();
    if (pred(d)) return d;
    await new Promise((r) => setTimeout(r, 100));
  }
  throw new Error(`the device never got ${what}: ${JSON.stringify(await deviceState())}`);
}
export async function login(p = page, user = "therapist") {
  await p.goto(url);
  await p.locator("#login-user").fill(user);
  await p.locator("#login-pass").fill(PASSWORD);
  await p.locator("#login-form button[type=submit]").click();
  await p.locator("#app-view").waitFor({ state: "visible" });
  await waitText("#conn", /live/, 30000, p);
}
export async function confirm(p = page, ok = true) {
  const d = p.locator("#confirm");
  await d.waitFor({ state: "visible" });
  const words = await d.innerText();
  await p.locator(ok ? '[data-testid="confirm-ok"]' : '[data-testid="confirm-cancel"]').click();
  await d.waitFor({ state: "hidden" });
  return words;
}
export async function choose(pseudonym, p = page) {
  await tab("patients", p);
  await p.locator("#patient-list .patient-pick", { hasText: pseudonym }).click();
  await waitText("#current-patient", new RegExp(pseudonym), 10000, p);
}
/// The plan form's fields; `length` in repetitions unless `unit` says minutes.
export async function fillPlan(values, p = page) {
  for (const [k, v] of Object.entries(values)) {
    const f = p.locator(`#plan-form [name="${k}"]`);
    if ((await f.evaluate((e) => e.tagName)) === "SELECT") await f.selectOption(String(v));
    else await f.fill(String(v));
  }
}
export const SHORT = { motion: "plantarflexion_dorsiflexion", amplitude_deg: 5, amplitude_neg_deg: 5, omega_max_deg_s: 10, ramp_s: 0.3, length: 1 };
export async function useShortPlan(values = {}, p = page) {
  await tab("plan", p);
  await fillPlan({ ...SHORT, ...values }, p);
  await previewDone(/Within every limit/, p);
  await p.locator("#create-session").click();
  await waitText("#session-label", /Session \d+/, 10000, p);
}
/// The preview of what the form says now is back (not the one before the last edit).
export async function previewDone(re = /Within every limit/, p = page) {
  await p.waitForFunction((src) => document.querySelector("#preview-state").innerText !== "updating…" &&
    new RegExp(src).test(document.querySelector("#preview-violations").innerText), re.source, { timeout: 30000 });
}
export async function homeIfNeeded(p = page) {
  if (await p.locator("#btn-home").isEnabled()) {
    await p.locator("#btn-home").click();
    await confirm(p, true);
  }
  await waitText("#device-state", /^Ready$|^Finished$|^Stopped$/, 20000, p);
}

export const P1 = `P-UI-${process.pid}`, P2 = `P-NARROW-${process.pid}`;
const tests = [];
export const test = (name, fn) => tests.push({ name, fn });
/// The tests that reassign the page or expect refused connections.
export function setPage(p) { page = p; }
export function setExpectRefused(on) { expectRefused = on; }

/// Restarts ankled with `args` (same data directory and port) unless it already runs with them;
/// the page reconnects by itself. The refused connections meanwhile are expected.
export async function restartDaemon(args, p = page) {
  if (daemon.proc && daemon.proc.exitCode === null && JSON.stringify(daemon.args) === JSON.stringify(args)) return false;
  expectRefused = true;
  try {
    await daemon.stop();
    await waitText("#conn", /offline|not logged in/, 10000, p);
    daemon.args = args;
    await daemon.start();
    await waitText("#conn", /live/, 30000, p);
  } finally {
    expectRefused = false;
  }
  return true;
}

/// After a failed test: no session keeps moving into the next one.
async function settle() {
  try {
    const d = await deviceState();
    if (d.session && ["running", "paused"].includes(d.session.state)) {
      await rest.post(`/sessions/${d.session.id}/stop`);
      await waitDevice((x) => !x.session, "the session's end", 20000);
    }
  } catch { /* the next test reports what is wrong */ }
}

/// Runs every registered test (UI_TEST_ONLY filters by name), cleans up, exits.
export async function runAll() {
  let passed = 0, failed = 0;
  for (const t of tests) {
    if (ONLY && !ONLY.test(t.name)) continue;
    const errorsBefore = consoleErrors.length;
    const t0 = Date.now();
    const took = () => `(${((Date.now() - t0) / 1000).toFixed(1)} s)`;
    try {
      await t.fn();
      const errors = consoleErrors.slice(errorsBefore);
      if (errors.length) throw new Error(`console errors: ${errors.join(" | ")}`);
      passed++;
      console.log(`ok   ${t.name} ${took()}`);
    } catch (e) {
      failed++;
      console.log(`FAIL ${t.name} ${took()}: ${e.message}`);
      if (process.env.UI_TEST_TRACE) console.log(e.stack);
      await page.screenshot({ path: path.join(SHOTS, `failed-${t.name.replace(/\W+/g, "-").slice(0, 60)}.png`) }).catch(() => {});
      await settle();
    }
  }
  await context.close();
  await daemon.stop();
  rmSync(dataDir, { recursive: true, force: true });
  rmSync(stallConfigDir, { recursive: true, force: true });
  rmSync(profileDir, { recursive: true, force: true });
  console.log(`${passed} passed, ${failed} failed`);
  process.exit(failed ? 1 : 0);

}
