// The clinic view's page in a browser (docs/clinic.md, "The clinic view"), run by ctest as
// web.clinic_view: PostgreSQL, two robots on the simulated device on one DDS domain and
// ankle-records with the view (clinic_stack.py, the clinic suites' helpers); the browser logs
// in, sees both robots online, a session run on one live and then in today's sessions and in
// the patient's progress chart and FHIR export, the other robot killed (SIGKILL) and shown
// "Offline since HH:MM"; and robot B's tablet shows robot A's session in the History tab of A's
// patient, labelled "on robot A", read-only, and on its progress chart, marked as from another robot. Screenshots at 1280×800 and 1920×1080 in
// build/screenshots (the tablet's at 1280×800 and 800×1280). Bounded at 150 s.
import { spawn } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync } from "node:fs";
import os from "node:os";
import path from "node:path";
import readline from "node:readline";

import { SHOTS, launchContext, root } from "./browser.mjs";

const bound = setTimeout(() => { console.log("FAIL: over 150 s"); process.exit(1); }, 150000);
const assert = (cond, message) => { if (!cond) throw new Error(message); };
const TABLET_PASSWORD = "therapist-pass-1";  // tests/api/conftest.py's PASSWORDS

const stack = spawn(process.env.PYTHON || "/usr/bin/python3", [path.join(root, "tests/web/clinic_stack.py")], { stdio: ["pipe", "pipe", "inherit"] });
const answers = readline.createInterface({ input: stack.stdout })[Symbol.asyncIterator]();
async function answer() {
  const { value, done } = await answers.next();
  if (done) throw new Error("clinic_stack.py ended");
  return JSON.parse(value);
}
const command = (line) => { stack.stdin.write(`${line}\n`); return answer(); };

const profileDir = mkdtempSync(path.join(os.tmpdir(), "ankle-chromium-"));
let context = null;
let failed = false;
const consoleErrors = [];
let allowUnauthorized = false;  // only while the wrong password is tried: the browser logs the 401

async function shoot(page, name) {
  for (const [w, h] of [[1280, 800], [1920, 1080]]) {
    await page.setViewportSize({ width: w, height: h });
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    await page.screenshot({ path: path.join(SHOTS, `${name}-${w}x${h}.png`), fullPage: true });
  }
  await page.setViewportSize({ width: 1280, height: 800 });
}

const card = (page, device) => page.locator(`[data-testid="robot"][data-device="${device}"]`);
async function waitCard(page, device, re, timeout = 30000) {
  await page.waitForFunction(([d, src]) => new RegExp(src).test(document.querySelector(`[data-testid="robot"][data-device="${d}"]`)?.innerText ?? ""),
    [device, re.source], { timeout });
}

try {
  const info = await answer();
  const [a, b] = info.robots;
  context = await launchContext(profileDir);
  const page = context.pages()[0] ?? await context.newPage();
  page.setDefaultTimeout(30000);
  page.on("console", (m) => {
    if (m.type() === "error" && !(allowUnauthorized && /status of 401/.test(m.text()))) consoleErrors.push(m.text());
  });
  page.on("pageerror", (e) => consoleErrors.push(`page error: ${e.message}`));

  // The login: nothing but the form without a token, a wrong password said in words.
  await page.goto(`http://127.0.0.1:${info.view_port}/`);
  await page.locator("#login-form").waitFor({ state: "visible" });
  assert(await page.locator("#app-view").isHidden(), "the clinic's records shown before a login");
  allowUnauthorized = true;
  await page.locator("#login-user").fill("head");
  await page.locator("#login-pass").fill("wrong");
  await page.locator("#login-form button[type=submit]").click();
  await page.locator("#login-error").waitFor({ state: "visible" });
  assert(/Wrong user name or password/.test(await page.locator("#login-error").innerText()), "no words for a wrong password");
  allowUnauthorized = false;
  await page.locator("#login-pass").fill(info.password);
  await page.locator("#login-form button[type=submit]").click();
  await page.locator("#app-view").waitFor({ state: "visible" });
  assert(/head \(admin\)/.test(await page.locator("#who").innerText()), "who is logged in is not shown");

  // Both robots online and free, just started (the robot's "restart" latch is no fault); no
  // session today yet.
  for (const r of [a, b]) await waitCard(page, r.device_id, /Online[\s\S]*Free: [\s\S]*Just started: waiting for Reset & home/);
  await page.locator("#today-empty").waitFor({ state: "visible" });
  await page.waitForFunction(() => /2 of 2 online/.test(document.querySelector("#robots-when").innerText));

  // A session on robot A: live on its card (who, by pseudonym, and the repetition), then in
  // today's sessions and in its patient's progress.
  const running = command("session 0 4");
  await waitCard(page, a.device_id, new RegExp(`Treating ${a.pseudonym}: running, repetition \\d of 4`), 60000);
  const { session } = await running;
  assert(session.state === "completed", `the session did not complete: ${session.state}`);
  // The therapist's notes and the pain, written on A after the end: B's History tab shows them.
  const NOTES = 'Walked well, "no pain" <b>not bold</b> 🦶';
  const tabletApi = `http://127.0.0.1:${a.port}/api/v1`;
  const login = await fetch(`${tabletApi}/auth/login`, { method: "POST", headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ username: "therapist", password: TABLET_PASSWORD }) });
  assert(login.status === 200, `robot A's login: ${login.status}`);
  const noted = await fetch(`${tabletApi}/sessions/${session.id}`, { method: "PATCH",
    headers: { "Content-Type": "application/json", Authorization: `Bearer ${(await login.json()).token}` },
    body: JSON.stringify({ notes: NOTES, pain_before: 2, pain_after: 1 }) });
  assert(noted.status === 200, `the notes on robot A: ${noted.status} ${await noted.text()}`);
  const todayRow = page.locator(`#today tbody tr[data-device="${a.device_id}"]`);
  await page.waitForFunction((d) => /Finished\s+4\s/.test(document.querySelector(`#today tbody tr[data-device="${d}"]`)?.innerText ?? ""),
    a.device_id, { timeout: 30000 });
  assert((await todayRow.innerText()).includes(a.pseudonym), "today's session without its patient");
  assert(await page.locator("#today-empty").isHidden(), "'no session today' beside a session");
  await waitCard(page, a.device_id, new RegExp(`Last session: ${a.pseudonym}, finished[\\s\\S]*No faults`));

  await page.waitForFunction((p) => [...document.querySelectorAll("#patient-pick option")].some((o) => o.value === p), a.pseudonym);
  await page.locator("#patient-pick").selectOption(a.pseudonym);
  await page.waitForFunction((d) => /Finished/.test(document.querySelector(`#progress tbody tr[data-device="${d}"]`)?.innerText ?? ""), a.device_id);
  assert(/1 session on 1 robot/.test(await page.locator("#patient-about").innerText()), "the progress's summary is wrong");
  // The notes and pain written on A after the end, in the central record's progress.
  await page.waitForFunction(([d, n]) => (document.querySelector(`#progress tbody tr[data-device="${d}"]`)?.innerText ?? "").includes(n),
    [a.device_id, NOTES], { timeout: 30000 });
  assert((await page.locator(`#progress tbody tr[data-device="${a.device_id}"]`).innerText()).includes("2 → 1"), "the progress lacks the pain");
  // The chart has drawn the session: its date axis has ticks, its legend the directions.
  await page.waitForFunction(() => JSON.parse(document.querySelector("#chart-progress .uplot")?.dataset.ticks || "[]").length > 0);
  assert(/plantarflexion reached/.test(await page.locator("#chart-progress .u-legend").innerText()), "the chart's legend lacks the direction");

  // The patient's FHIR export from the central record (HL7's schema validates it in
  // clinic.history): robot A's session as A's own export names it, the pseudonym only.
  const [file] = await Promise.all([page.waitForEvent("download"), page.locator("#btn-fhir").click()]);
  assert(file.suggestedFilename() === `patient-${a.pseudonym}-fhir.json`, `the file's name: ${file.suggestedFilename()}`);
  const bundle = JSON.parse(readFileSync(await file.path(), "utf8"));
  assert(bundle.resourceType === "Bundle" && bundle.type === "collection", "not a FHIR Bundle");
  const of = (kind) => bundle.entry.map((e) => e.resource).filter((r) => r.resourceType === kind);
  const procedures = of("Procedure").map((r) => `${r.identifier[0].system} ${r.identifier[0].value}`);
  assert(procedures.length === 1 && procedures[0] === `urn:ankle-rehab:${a.device_id}:session ${session.id}`, `the export's sessions: ${procedures}`);
  assert(of("Patient")[0].identifier[0].value === a.pseudonym && !("name" in of("Patient")[0]), "the export's patient is not the pseudonym alone");
  assert(of("Observation").length === 2, `the session's range each way: ${of("Observation").length} observations`);
  await page.locator("#fhir-said").waitFor({ state: "visible" });
  assert(/Saved the record of .* from every robot for the hospital \(FHIR\): the patient code only, no name/.test(await page.locator("#fhir-said").innerText()), "the export not said");
  await shoot(page, "clinic-view");

  // The tablet of robot B (docs/clinic.md, "History from every robot"): robot A's patient came
  // with their history, and A's session is in B's History tab, labelled "on robot A", read-only:
  // no recording to save, nothing opened as one of B's sessions.
  const tablet = await context.newPage();
  tablet.on("console", (m) => { if (m.type() === "error") consoleErrors.push(`tablet: ${m.text()}`); });
  tablet.on("pageerror", (e) => consoleErrors.push(`tablet page error: ${e.message}`));
  await tablet.goto(`http://127.0.0.1:${b.port}/`);
  await tablet.locator("#login-user").fill("therapist");
  await tablet.locator("#login-pass").fill(TABLET_PASSWORD);
  await tablet.locator("#login-form button[type=submit]").click();
  await tablet.locator("#app-view").waitFor({ state: "visible" });
  await tablet.locator('.tab[data-tab="patients"]').click();
  await tablet.locator("#patient-list .patient-pick", { hasText: a.pseudonym }).click();
  await tablet.waitForFunction((p) => document.querySelector("#current-patient")?.innerText.includes(p), a.pseudonym);
  await tablet.locator('.tab[data-tab="history"]').click();
  const fromA = tablet.locator(`#history-rows tr[data-testid="history-robot-row"][data-robot="${a.device_id}"]`);
  await fromA.first().waitFor({ state: "visible", timeout: 30000 });
  assert(await fromA.count() === 1, `robot A's session shown ${await fromA.count()} times`);
  assert(await fromA.getAttribute("data-robot-session") === String(session.id), "another session of robot A shown");
  await tablet.waitForFunction(([d, n]) => document.querySelector(`#history-rows tr[data-testid="history-robot-row"][data-robot="${d}"]`)?.innerText.includes(n),
    [a.device_id, NOTES], { timeout: 30000 });
  const words = await fromA.innerText();
  assert(words.includes(`on robot ${a.device_id}`), `no robot named: ${words}`);
  assert(words.includes("2 → 1") && words.includes(NOTES), `robot A's pain and notes not shown: ${words}`);
  assert(/4 of 4 repetitions/.test(words) && /Completed/.test(words), `robot A's numbers not shown: ${words}`);
  assert(await fromA.locator("button").count() === 0, "a button (CSV, again) on another robot's session");
  assert(await tablet.locator('#history-rows tr:not([data-testid="history-robot-row"])').count() === 0, "a session of B's own for A's patient");
  await fromA.click();
  assert(await tablet.locator("#history-detail").isHidden(), "another robot's session opened as one of this robot's");
  // The progress chart draws A's session too (B has none of its own), marked as from another
  // robot: rings of their own, named in the legend and under the chart, with A's numbers.
  await tablet.waitForFunction(() => document.querySelector("#chart-progress")?.dataset.otherRobots === "1", null, { timeout: 15000 })
    .catch(() => { throw new Error("robot A's session is not on B's progress chart"); });
  const drawn = await tablet.evaluate(() => window.ankleUi.progressData());
  const best = (key) => Math.max(...session.repetitions.map((r) => r[key]));
  assert(drawn.x.length === 0 && drawn.otherRobots.x.length === 1, `drawn: ${JSON.stringify(drawn)}`);
  assert(Math.abs(drawn.otherRobots.pos[0] - best("rom_positive_deg")) < 0.01 && Math.abs(drawn.otherRobots.neg[0] + best("rom_negative_deg")) < 0.01,
    `A's range: ${JSON.stringify(drawn.otherRobots)}, its session ${best("rom_positive_deg")} / ${best("rom_negative_deg")}`);
  assert(/plantarflexion on another robot[\s\S]*dorsiflexion on another robot/.test(await tablet.locator("#chart-progress .u-legend").innerText()),
    "the legend does not mark the other robot's points");
  const note = await tablet.locator("#progress-note").innerText();
  assert(note.includes(`Rings: 1 session on robot ${a.device_id}, not joined into this robot's line.`), `the chart's note: ${note}`);
  // The printed report's range chart too: A's range a ring each way, its caption saying so.
  await tablet.evaluate(() => window.ankleUi.prepareReport());
  const rings = await tablet.locator('#report [data-testid="report-chart"] circle[r="6.5"]').count();
  assert(rings === 2, `the report's chart has ${rings} rings of another robot, not 2`);
  assert(/large rings, sessions and assessments on another robot/.test(await tablet.locator("#report figcaption").first().innerText()),
    "the report's caption does not say what the rings are");
  for (const [w, h] of [[1280, 800], [800, 1280]]) {
    await tablet.setViewportSize({ width: w, height: h });
    await tablet.evaluate(() => window.scrollTo(0, 0));
    await tablet.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    await tablet.screenshot({ path: path.join(SHOTS, `clinic-history-other-robot-${w}x${h}.png`) });
    await tablet.locator("#chart-progress").scrollIntoViewIfNeeded();
    await tablet.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    await tablet.screenshot({ path: path.join(SHOTS, `clinic-history-other-robot-chart-${w}x${h}.png`) });
  }
  await tablet.close();

  // Robot B killed: shown offline since its last heartbeat (HH:MM), robot A still online.
  await command("kill 1");
  await waitCard(page, b.device_id, /Offline since \d\d:\d\d/, 30000);
  assert(await card(page, b.device_id).getAttribute("data-online") === "false", "the killed robot not marked offline");
  assert(await card(page, a.device_id).getAttribute("data-online") === "true", "the living robot shown offline");
  assert(/1 of 2 online/.test(await page.locator("#robots-when").innerText()), "the count of robots online is wrong");
  await shoot(page, "clinic-view-offline");

  // Logged out: the form again, and the records hidden.
  await page.locator("#logout").click();
  await page.locator("#login-form").waitFor({ state: "visible" });
  assert(await page.locator("#app-view").isHidden(), "the records still shown after logging out");
  assert(consoleErrors.length === 0, `console errors: ${consoleErrors.join(" | ")}`);

  const { stats } = await command("quit");
  assert(stats && stats.rejected === 0 && stats.conflicts === 0, `the service's counts: ${JSON.stringify(stats)}`);
  console.log("ok   the clinic view: login, both robots, a session live and in today's list and progress, a robot offline");
} catch (e) {
  failed = true;
  console.log(`FAIL the clinic view: ${e.message}`);
  if (context) await context.pages()[0]?.screenshot({ path: path.join(SHOTS, "failed-clinic-view.png") }).catch(() => {});
} finally {
  if (context) await context.close();
  if (stack.exitCode === null) {
    stack.stdin.end();  // clinic_stack.py stops everything at the end of its input
    await new Promise((r) => stack.on("exit", r));
  }
  rmSync(profileDir, { recursive: true, force: true });
  clearTimeout(bound);
  console.log(`${failed ? 0 : 1} passed, ${failed ? 1 : 0} failed`);
  process.exit(failed ? 1 : 0);
}
