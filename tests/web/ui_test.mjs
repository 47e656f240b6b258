// Browser tests of the tablet UI (issue 8): playwright-core drives Debian's chromium against a
// real ankled on the simulated device, started here on 127.0.0.1 with a fresh data directory.
// Run inside a private network namespace by ctest (scripts/netns.sh). Screenshots at both
// tablet sizes go to $SCREENSHOT_DIR. No console error is allowed in any test; the only
// exception is the browser's own report of refused connections while the reconnect test has
// the daemon stopped on purpose. Ends with "N passed, N failed".
import { spawn, spawnSync } from "node:child_process";
import { mkdirSync, mkdtempSync, rmSync } from "node:fs";
import net from "node:net";
import os from "node:os";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
const ANKLED = process.env.ANKLED_BIN || path.join(root, "build/bin/ankled");
const SHOTS = process.env.SCREENSHOT_DIR || path.join(root, "build/screenshots");
const CHROMIUM = process.env.CHROMIUM || "/usr/bin/chromium";
const PASSWORD = "therapist-pass-1";
mkdirSync(SHOTS, { recursive: true });

function freePort() {
  return new Promise((resolve) => {
    const s = net.createServer();
    s.listen(0, "127.0.0.1", () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

class Daemon {
  constructor(dataDir, port) { Object.assign(this, { dataDir, port }); }

  async start() {
    this.proc = spawn(ANKLED, ["--data-dir", this.dataDir, "--listen", `127.0.0.1:${this.port}`, "--simulate"],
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
        if ((await fetch(`http://127.0.0.1:${this.port}/api/v1/health`)).ok) return;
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

const dataDir = mkdtempSync(path.join(os.tmpdir(), "ankle-ui-"));
const add = spawnSync(ANKLED, ["user", "add", "therapist", "--role", "therapist", "--password-stdin", "--data-dir", dataDir],
  { input: `${PASSWORD}\n` });
if (add.status !== 0) throw new Error(`user add failed: ${add.stderr}`);
const daemon = new Daemon(dataDir, await freePort());
await daemon.start();
const url = `http://127.0.0.1:${daemon.port}/`;

// A fresh profile per run; launchPersistentContext is how Playwright takes --user-data-dir.
const profileDir = mkdtempSync(path.join(os.tmpdir(), "ankle-chromium-"));
const context = await chromium.launchPersistentContext(profileDir, {
  executablePath: CHROMIUM,
  headless: true,
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"],
  viewport: { width: 1280, height: 800 },
  acceptDownloads: true,
});
const page = context.pages()[0] ?? await context.newPage();
const consoleErrors = [];
let expectRefused = false;  // set only while the reconnect test has stopped the daemon
page.on("console", (m) => {
  if (m.type() !== "error") return;
  const text = m.text();
  if (expectRefused && /ERR_CONNECTION_REFUSED|WebSocket connection to .* failed/.test(text)) return;
  consoleErrors.push(text);
});
page.on("pageerror", (e) => consoleErrors.push(`page error: ${e.message}`));
page.setDefaultTimeout(20000);

const text = (sel) => page.locator(sel).innerText();
async function waitText(sel, re, timeout = 30000) {
  await page.waitForFunction(([s, src]) => new RegExp(src).test(document.querySelector(s)?.innerText ?? ""),
    [sel, re.source], { timeout });
}
async function shoot(name) {
  for (const [w, h] of [[1280, 800], [800, 1280]]) {
    await page.setViewportSize({ width: w, height: h });
    await page.waitForTimeout(300);
    await page.screenshot({ path: path.join(SHOTS, `${name}-${w}x${h}.png`), fullPage: false });
  }
  await page.setViewportSize({ width: 1280, height: 800 });
}
function assert(cond, message) { if (!cond) throw new Error(message); }

const PATIENT = `P-UI-${process.pid}`;
const tests = [];
const test = (name, fn) => tests.push({ name, fn });

test("login", async () => {
  await page.goto(url);
  await page.locator("#login-user").fill("therapist");
  await page.locator("#login-pass").fill(PASSWORD);
  await shoot("login");
  await page.locator("#login-form button[type=submit]").click();
  await page.locator("#app-view").waitFor({ state: "visible" });
  assert((await text("#who")).includes("therapist"), "the user is not shown");
  await waitText("#conn", /live/);
});

test("patient creation", async () => {
  await page.locator('.tab[data-tab="patients"]').click();
  const form = page.locator("#patient-form");
  await form.locator('[name="pseudonym"]').fill(PATIENT);
  await form.locator('[name="display_name"]').fill("UI test");
  await form.locator('[name="plantarflexion"]').fill("20");
  await form.locator('[name="dorsiflexion"]').fill("18");
  await form.locator('[name="force_limit_n"]').fill("150");
  await form.locator("button[type=submit]").click();
  await waitText("#current-patient", new RegExp(`${PATIENT}.*PF 20° DF 18°.*150 N`));
  await page.locator('.tab[data-tab="patients"]').click();
  assert((await text("#patient-list")).includes(PATIENT), "the new patient is not in the list");
  await shoot("patients");
});

test("plan preview reacts to input", async () => {
  await page.locator('.tab[data-tab="plan"]').click();
  const form = page.locator("#plan-form");
  await form.locator('[name="amplitude_deg"]').fill("30");
  await waitText("#preview-violations", /plantarflexion: 30\.0 over the limit 20\.0/);
  assert(await page.locator("#create-session").isDisabled(), "a plan over the limits can be used");
  await form.locator('[name="amplitude_deg"]').fill("5");
  await form.locator('[name="amplitude_neg_deg"]').fill("5");
  await form.locator('[name="omega_max_deg_s"]').fill("10");
  await form.locator('[name="ramp_s"]').fill("0.3");
  await form.locator('[name="cycles"]').fill("1");
  await waitText("#preview-violations", /Within every limit/);
  const before = await text("#preview-metrics");
  await form.locator('[name="cycles"]').fill("2");
  await page.waitForFunction((b) => document.querySelector("#preview-metrics").innerText !== b, before);
  assert(/Duration\s+\S+ s/.test(await text("#preview-metrics")), "no duration in the metrics");
  await form.locator('[name="cycles"]').fill("1");
  await page.waitForFunction((b) => document.querySelector("#preview-metrics").innerText === b, before);
  assert(await page.locator("#create-session").isEnabled(), "a plan within the limits cannot be used");
  // Saved for the patient, then reused: the form takes the saved values back.
  await page.locator("#save-plan").click();
  await page.waitForFunction(() => document.querySelectorAll("#saved-plans option").length === 2);
  await form.locator('[name="omega_max_deg_s"]').fill("7");
  await page.locator("#saved-plans").selectOption("0");
  assert(await form.locator('[name="omega_max_deg_s"]').inputValue() === "10", "the saved plan was not loaded");
  await waitText("#preview-violations", /Within every limit/);
  await shoot("plan");
});

async function newSessionAndHome() {
  await page.locator('.tab[data-tab="plan"]').click();
  await waitText("#preview-violations", /Within every limit/);
  await page.locator("#create-session").click();
  await waitText("#session-label", /Session \d+: created/);
  await page.locator("#btn-home").click();
  await waitText("#device-state", /^ready$/);
}

test("a full short session with the live plot receiving data", async () => {
  await newSessionAndHome();
  const pointsBefore = await page.evaluate(() => window.ankleUi.livePoints());
  await page.locator("#btn-start").click();
  await waitText("#session-label", /running/);
  await page.waitForTimeout(1500);
  await shoot("run-live");
  await waitText("#session-label", /completed/, 60000);
  const points = await page.evaluate(() => window.ankleUi.livePoints());
  assert(points - pointsBefore > 50, `the live plot received only ${points - pointsBefore} samples`);
  assert(Number(await page.locator("#mechanism").getAttribute("data-frames")) > 50, "the mechanism drawing never moved");
  assert((await page.locator("#live-reps tbody tr").count()) === 1, "the repetition is not listed");
  assert((await text("#progress-text")).includes("cycle 1 of 1"), "the progress is wrong");
  assert((await text("#drives")).includes("drive 1"), "the drives are not shown");
});

test("pause, resume, then an e-stop during motion shows the safety banner and resets", async () => {
  await page.locator('.tab[data-tab="plan"]').click();
  await page.locator('#plan-form [name="cycles"]').fill("3");
  await newSessionAndHome();
  await page.locator("#btn-start").click();
  await waitText("#session-label", /running/);
  await page.locator("#btn-pause").click();
  await waitText("#session-label", /paused/);
  assert(await page.locator("#btn-resume").isEnabled(), "resume is not offered while paused");
  await page.locator("#btn-resume").click();
  await waitText("#session-label", /running/);
  await page.waitForTimeout(700);
  await page.locator("#estop").click();
  const banner = page.locator('[data-testid="safety-banner"][data-kind="alarm"]');
  await banner.first().waitFor({ state: "visible" });
  const banners = await page.locator("#banners").innerText();
  assert(banners.includes("Emergency stop pressed"), `the banner does not say what happened: ${banners}`);
  await waitText("#device-state", /FAULT: estop/);
  await waitText("#session-label", /aborted/);
  await shoot("estop");
  await banner.first().locator('[data-testid="banner-reset"]').click();
  await waitText("#device-state", /^ready$/);
  await page.waitForFunction(() => !document.querySelector('[data-testid="safety-banner"][data-kind="alarm"]'));
});

test("history shows the finished session", async () => {
  await page.locator('.tab[data-tab="history"]').click();
  await page.waitForFunction(() => document.querySelectorAll("#history-rows tr").length >= 2);
  const rows = await text("#history-rows");
  assert(/completed/.test(rows) && /aborted/.test(rows), `history rows: ${rows}`);
  await page.locator("#history-rows tr", { hasText: "completed" }).first().click();
  await waitText("#history-detail-title", /completed, 1 repetitions/);
  assert((await page.locator("#history-reps tr").count()) === 1, "the repetition is missing");
  assert(Number(await page.locator("#chart-progress").getAttribute("data-sessions")) >= 1, "no progress point");
  const [download] = await Promise.all([
    page.waitForEvent("download"),
    page.locator("#history-rows tr", { hasText: "completed" }).first().locator("button").click(),
  ]);
  const csvPath = path.join(SHOTS, "session.csv");
  await download.saveAs(csvPath);
  const csv = (await import("node:fs")).readFileSync(csvPath, "utf8");
  assert(csv.split("\n").length > 10, "the CSV is nearly empty");
  await shoot("history");
});

test("reconnects after an ankled restart and marks stale data", async () => {
  await page.locator('.tab[data-tab="run"]').click();
  await waitText("#conn", /live/);
  expectRefused = true;
  await daemon.stop();
  await waitText("#conn", /offline/, 10000);
  await waitText("[data-live]", /NOT LIVE/);
  assert(await page.locator("#chart-angle.stale").count() === 1, "a frozen plot is still shown as live");
  await shoot("offline");
  await daemon.start();
  await waitText("#conn", /live/, 20000);
  expectRefused = false;
  await waitText("[data-live]", /^LIVE$/);
  const before = await page.evaluate(() => window.ankleUi.livePoints());
  await page.waitForTimeout(1000);
  assert(await page.evaluate(() => window.ankleUi.livePoints()) > before, "no data after the reconnect");
  assert(await page.locator("#chart-angle.stale").count() === 0, "the plot stays marked stale");
});

test("touch targets are at least 44 px at both sizes", async () => {
  for (const [w, h] of [[1280, 800], [800, 1280]]) {
    await page.setViewportSize({ width: w, height: h });
    for (const tab of ["patients", "plan", "run", "history"]) {
      await page.locator(`.tab[data-tab="${tab}"]`).click();
      const small = await page.evaluate(() => [...document.querySelectorAll("button, input, select")]
        .filter((e) => e.offsetParent !== null)
        .map((e) => ({ e, r: e.getBoundingClientRect() }))
        .filter(({ r }) => r.height < 44 || r.width < 44)
        .map(({ e, r }) => `${e.id || e.name || e.textContent.trim()} ${r.width.toFixed(0)}x${r.height.toFixed(0)}`));
      assert(small.length === 0, `${w}x${h} ${tab}: too small: ${small.join(", ")}`);
    }
  }
  await page.setViewportSize({ width: 1280, height: 800 });
});

let passed = 0, failed = 0;
for (const t of tests) {
  const errorsBefore = consoleErrors.length;
  try {
    await t.fn();
    const errors = consoleErrors.slice(errorsBefore);
    if (errors.length) throw new Error(`console errors: ${errors.join(" | ")}`);
    passed++;
    console.log(`ok   ${t.name}`);
  } catch (e) {
    failed++;
    console.log(`FAIL ${t.name}: ${e.message}`);
    await page.screenshot({ path: path.join(SHOTS, `failed-${t.name.replace(/\W+/g, "-")}.png`) }).catch(() => {});
  }
}
await context.close();
await daemon.stop();
rmSync(dataDir, { recursive: true, force: true });
rmSync(profileDir, { recursive: true, force: true });
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
