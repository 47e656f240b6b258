// Browser tests of active training on the tablet (issue 27; web/js/active_*.js), run by ctest
// as web.active on an ankled of their own with a simulated patient who pushes (a 0.25 Hz
// sinusoid of 12 N·m on plantar-/dorsiflexion, [device.sim_patient]): the mode picker in
// clinical words, a hold-and-push session with its gauge and target band, a constant-speed
// session with its torque–angle curve drawn as it goes and the tracking game counting hits
// from the ankle's angle, the results with the agonist/antagonist ratio, and the patient's
// left/right comparison and progress. The game under telemetry that comes in bursts and after a
// gap (ws_tap.mjs holds the page's messages): it scores as a game fed smoothly, shows the
// patient that it waits, counts nothing of a gap beyond the dead-man's window and says so. Screenshots at 1280×800 and 800×1280 in
// build/screenshots. Ends with "N passed, N failed"; UI_TEST_ONLY=REGEX runs some.
import { installWsTap } from "./ws_tap.mjs";
import {
  assert, choose, consoleErrors, homeIfNeeded, login, page, rest, restartDaemon, runAll, shoot, tab, test, text, waitText, writeConfig,
} from "./harness.mjs";

const PATIENT = `P-ACTIVE-${process.pid}`;
await installWsTap(page);  // before the first test loads the page
// Relaxed for 3 s at each start (the zero at rest, docs/training-modes.md), then pushing.
const config = writeConfig("active.toml",
  "[device.sim_patient]\nrest_s = 3.0\n[device.sim_patient.plantarflexion_dorsiflexion]\nkind = \"sinusoid\"\ntorque_nm = 12.0\nfrequency_hz = 0.25\n");

async function prepare(mode, fields) {
  const before = await text("#session-label");
  await tab("train");
  await page.locator(`[data-testid="mode-${mode}"]`).click();
  for (const [k, v] of Object.entries(fields)) {
    const f = page.locator(`#active-form [name="${k}"]`);
    if ((await f.evaluate((e) => e.tagName)) === "SELECT") await f.selectOption(String(v));
    else await f.fill(String(v));
  }
  await page.locator('[data-testid="active-use"]').click();
  await page.waitForFunction((b) => /Session \d+/.test(document.querySelector("#session-label").innerText) &&
    document.querySelector("#session-label").innerText !== b, before, { timeout: 10000 });
}

async function startAndWait(predicate, what, timeout = 90000) {
  await homeIfNeeded();
  await page.locator("#btn-start").click();
  await page.waitForFunction(predicate, null, { timeout }).catch(() => { throw new Error(`never ${what}`); });
}

test("the mode picker names the modes in clinical words; passive goes to the plan editor", async () => {
  await login();
  await restartDaemon(["--config", config]);
  const r = await rest.post("/patients", { pseudonym: PATIENT });
  assert(r.status === 201, JSON.stringify(r.body));
  await page.reload();
  await waitText("#conn", /live/);
  await choose(PATIENT);
  await tab("train");
  const picker = await text("#mode-picker");
  for (const words of ["Passive", "Hold and push", "Constant speed"]) assert(picker.includes(words), picker);
  assert(!/isometric|isokinetic/i.test(picker), `engineering names on the picker: ${picker}`);
  await page.locator('[data-testid="mode-isokinetic"]').click();
  await page.locator('#active-form [name="speed_deg_s"]').fill("12");
  assert(/Constant speed 12 °\/s/.test(await text("#active-summary")), await text("#active-summary"));
  await shoot("active-picker");
  await page.locator('[data-testid="mode-passive"]').click();
  assert(!(await page.locator("#tab-plan").isHidden()), "passive: the plan editor");
});

test("a setting the server refuses is said in words beside its field", async () => {
  await prepareRefused();
});
async function prepareRefused() {
  await tab("train");
  await page.locator('[data-testid="mode-isokinetic"]').click();
  await page.locator('#active-form [name="speed_deg_s"]').fill("45");
  await page.locator('[data-testid="active-use"]').click();
  await waitText("#active-error", /^Speed \(°\/s\): .*25 °\/s/, 10000);
  // The browser logs the refused request itself: that 422 is this test's, expected.
  for (let i = consoleErrors.length - 1; i >= 0; i--) if (/status of 422/.test(consoleErrors[i])) consoleErrors.splice(i, 1);
  assert(await page.locator('#active-form [name="speed_deg_s"]').evaluate((e) => e.classList.contains("invalid")), "the field is marked");
  await page.locator('#active-form [name="speed_deg_s"]').fill("15");
  // Hold and push at several angles: the summary names each, and one out of the patient's range
  // is said beside the "Then at" field.
  await page.locator('[data-testid="mode-isometric"]').click();
  await page.locator('#active-form [name="angle_deg"]').fill("0");
  await page.locator('[data-testid="then-angles"]').fill("3, -2");
  const summary = await text("#active-summary");
  assert(/Hold and push at neutral, then \S+ 3°, then \S+ 2°/.test(summary), summary);
  await shoot("active-iso-angles");
  await page.locator('[data-testid="then-angles"]').fill("3, 80");
  await page.locator('[data-testid="active-use"]').click();
  await waitText("#active-error", /^Then at .*patient's range/, 10000);
  for (let i = consoleErrors.length - 1; i >= 0; i--) if (/status of 422/.test(consoleErrors[i])) consoleErrors.splice(i, 1);
  assert(await page.locator('[data-testid="then-angles"]').evaluate((e) => e.classList.contains("invalid")), "the angles field is marked");
  await page.locator('[data-testid="then-angles"]').fill("");
}

test("hold and push: the gauge with the target band while the patient pushes, then each push's result", async () => {
  await prepare("isometric", { side: "left", angle_deg: 0, contractions_per_direction: 1, contraction_s: 2, iso_rest_s: 1,
    directions: "both", band_low_nm: 4, band_high_nm: 10 });
  assert(/Hold and push at neutral/.test(await text("#session-sub")), await text("#session-sub"));
  assert(!(await page.locator("#active-gauge-box").isHidden()), "the gauge is shown");
  await startAndWait(() => window.ankleUi.activePhase() === "contraction", "a push");
  await waitText("#active-phase", /Push towards (plantarflexion|dorsiflexion)!/, 10000);
  assert(/Target: 4–10 N·m/.test(await text("#active-band")), await text("#active-band"));
  await shoot("active-isometric-live");
  await waitText("#session-state", /Finished|Completed/i, 90000);
  await page.locator('[data-testid="active-results"] tbody tr').nth(1).waitFor({ timeout: 15000 });
  const rows = await page.locator('[data-testid="active-results"] tbody tr').allInnerTexts();
  assert(rows.length === 2 && /plantarflexion/.test(rows[0]) && /dorsiflexion/.test(rows[1]), rows.join(" | "));
  assert(/N·m/.test(rows[0]), rows[0]);
  await shoot("active-isometric-result");
});

test("constant speed: the torque–angle curve drawn as it goes and the tracking game counting hits", async () => {
  // A relaxed patient: with the pushing one the supervisor stops the stroke (runaway and
  // force-rate), which is the control's to look at, not the screen's.
  await restartDaemon([]);
  await prepare("isokinetic", { side: "left", speed_deg_s: 10, positive_deg: 8, negative_deg: 8, repetitions: REPETITIONS, kin_rest_s: 0.5,
    positive_stroke: "concentric", negative_stroke: "concentric" });
  assert(!(await page.locator("#active-curve-box").isHidden()), "the curve is shown");
  await startAndWait(() => window.ankleUi.activePhase() === "stroke", "a stroke");
  const g0 = await playInBursts();
  // (A hit may already count when the first target lies where the foot is: no check of 0 here.)
  assert(g0.playing, JSON.stringify(g0));
  assert(g0.target > -8 && g0.target < 8, `a target inside the stroke's range: ${g0.target}`);
  try {
    await burstsScoreAsSmooth();
    await gapNotCounted();
  } finally {  // whatever failed, the page gets its messages again
    await page.evaluate(() => { const tap = window.__wsTap; clearInterval(tap.bursts); tap.onMessage = null; tap.release(); });
  }
  // The foot sweeps the range at 10 °/s: it crosses each target, and stays on it 0.4 s.
  await page.waitForFunction(() => window.ankleUi.game().hits >= 2, null, { timeout: 60000 });
  await page.waitForFunction(() => window.ankleUi.strokesDrawn() >= 2, null, { timeout: 30000 });
  const g = await page.evaluate(() => window.ankleUi.game());
  assert(g.onTargetS > 0.15 * g.hits, JSON.stringify(g));
  // The counter is redrawn on the next frame after the hit: wait for it, then read it.
  await waitText("#game-hits", /^([2-9]|\d{2,})$/, 5000);
  await shoot("active-isokinetic-live");
  await waitText("#session-state", /Finished|Completed/i, 120000);
  await page.locator('[data-testid="active-results"] tbody tr').nth(2 * REPETITIONS - 1).waitFor({ timeout: 15000 });
  assert(/plantarflexion : dorsiflexion|Plantarflexion : dorsiflexion/.test(await text('[data-testid="active-ratio"]')),
    await text('[data-testid="active-ratio"]'));
  await shoot("active-isokinetic-result");
});

const REPETITIONS = 3;  // about 14 s of strokes: the game's bursts, its gap and the samples after fit in

/// Play pressed while the telemetry comes in bursts (held, then released every 300 ms), and a
/// reference game of the same seed, from the same loop time, fed each sample as it arrives.
function playInBursts() {
  return page.evaluate(async () => {
    const { TrackingGame } = await import("/js/active_game.js");
    const tap = window.__wsTap;
    tap.holding = true;
    document.querySelector('[data-testid="game-toggle"]').click();
    const g = window.ankleUi.game();
    const reference = new TrackingGame(document.createElement("canvas"));
    reference.reset({ minDeg: g.minDeg, maxDeg: g.maxDeg, seed: g.seed });
    Object.assign(reference, { playing: true, playFromT: g.playFromT });
    tap.reference = reference;
    tap.onMessage = (m, arrivalS) => {
      const t = m.method === "telemetry" ? m.params : null;
      if (t?.session_id != null) reference.step(t.measured_pose_deg[0], t.t_s, { arrivalS, running: t.state === "running" });
    };
    tap.bursts = setInterval(() => { tap.release(); tap.holding = true; }, 300);
    return g;
  });
}

/// After 2 s of bursts, and once the foot has been on a target, the game has the reference's
/// score, and shows it.
async function burstsScoreAsSmooth() {
  await page.waitForFunction(() => window.__wsTap.releases >= 7 && window.__wsTap.reference.onTargetS > 0, null, { timeout: 10000 })
    .catch(() => { throw new Error("the foot never crossed a target in bursts"); });
  const { live, reference, timeText } = await page.evaluate(async () => {
    const { num } = await import("/js/words.js");
    const tap = window.__wsTap;
    clearInterval(tap.bursts);
    tap.release();
    const g = window.ankleUi.game();
    tap.holding = true;  // the gap begins: nothing reaches the page until gapNotCounted() ends it
    tap.atGap = { hits: g.hits, onTargetS: g.onTargetS, target: g.target };
    tap.gapFromS = performance.now() / 1000;
    return { live: tap.atGap, reference: { hits: tap.reference.hits, onTargetS: tap.reference.onTargetS, target: tap.reference.target },
      timeText: `${num(g.onTargetS)} s` };
  });
  assert(JSON.stringify(live) === JSON.stringify(reference), `in bursts ${JSON.stringify(live)}, smoothly ${JSON.stringify(reference)}`);
  await waitText("#game-hits", new RegExp(`^${live.hits}$`), 2000);  // the screen frozen in the gap
  await page.waitForFunction((t) => document.querySelector("#game-time").innerText === t, timeText, { timeout: 2000 })
    .catch(async () => { throw new Error(`on target ${await text("#game-time")}, not ${timeText}`); });
}

/// A gap beyond the 2 s dead-man's window (about 3 s): the patient sees the game wait, nothing of
/// the gap counts when its samples arrive at last, the therapist reads the time not counted, and
/// the samples after count again.
async function gapNotCounted() {
  await waitText("#game-wait", /^No readings from the robot for \d(\.\d)? s: the game waits$/, 2000);
  assert((await page.evaluate(() => window.ankleUi.game().waitingS)) > 0, "the game does not wait");
  await waitText("#game-wait", /^No readings from the robot for \d(\.\d)? s: the game waits and will not count this time$/, 4000);
  await shoot("active-game-gap", page, "#game-box");
  const { atGap, afterGap } = await page.evaluate(() => {
    const tap = window.__wsTap;
    tap.release();  // the gap's samples, all at once
    tap.onMessage = null;
    return { atGap: tap.atGap, afterGap: { ...window.ankleUi.game(), reference: tap.reference.onTargetS, gapS: performance.now() / 1000 - tap.gapFromS } };
  });
  assert(afterGap.hits === atGap.hits && afterGap.onTargetS === atGap.onTargetS,
    `the gap's samples counted: ${JSON.stringify(atGap)} before, ${JSON.stringify(afterGap)} after`);
  // Counting them would have changed the score: the foot crossed a target during the gap.
  assert(afterGap.reference > atGap.onTargetS, `nothing to count in the gap: ${JSON.stringify(afterGap)}`);
  const { gapS } = afterGap;
  assert(gapS > 2 && Math.abs(afterGap.notCountedS - gapS) < 0.2, `time not counted: ${afterGap.notCountedS} s of a ${gapS} s gap`);
  await waitText("#game-note", /^Not counted: \d(\.\d)? s without readings from the robot$/, 2000);
  assert(await page.locator("#game-wait").isHidden(), "still waiting once the readings are back");
  await page.waitForFunction((s) => window.ankleUi.game().onTargetS > s, atGap.onTargetS, { timeout: 20000 })
    .catch(() => { throw new Error("the samples after the gap never counted"); });
}

test("the patient's strength: left beside right where both were tested, and the progress", async () => {
  await restartDaemon(["--config", config]);
  await prepare("isometric", { side: "right", angle_deg: 0, contractions_per_direction: 1, contraction_s: 1, iso_rest_s: 1,
    directions: "both" });
  await startAndWait(() => window.ankleUi.activePhase() === "contraction", "a push");
  await waitText("#session-state", /Finished|Completed/i, 90000);
  await tab("train");
  // The tab shows what it drew before this session until its reload lands: wait for the right side.
  await page.waitForFunction(() => [...document.querySelectorAll('[data-testid="strength-sides"] tbody tr')]
    .some((r) => /Hold and push/.test(r.innerText) && (r.innerText.match(/N·m/g) || []).length === 2), null, { timeout: 15000 })
    .catch(() => {});
  const sides = await page.locator('[data-testid="strength-sides"] tbody tr').allInnerTexts();
  const hold = sides.filter((r) => /Hold and push/.test(r));
  assert(hold.length === 2 && hold.every((r) => (r.match(/N·m/g) || []).length === 2), sides.join(" | "));
  const progress = await page.locator('[data-testid="strength-progress"] tbody tr').allInnerTexts();
  assert(progress.length === 3, progress.join(" | "));
  // A push only the other way is 0 N·m this way, never a negative peak.
  assert(!progress.some((r) => /[-−]\d[\d.]* N·m/.test(r)), progress.join(" | "));
  await shoot("active-strength");
  // The History tab lists the active sessions in words (it read a plan of every session before).
  await tab("history");
  await waitText("#history-rows", /Hold and push at neutral/, 15000);
  assert(/Constant speed 10 °\/s/.test(await text("#history-rows")), await text("#history-rows"));
});

await runAll();
