// Browser tests of issue 28's "truth about the robot" (findings 1–6), registered by
// clinic_test.mjs in this order on one ankled and one browser: the mechanism drawing in the
// kinematics' own frame (SPEC §2), a double tap on a command, a prepared session that no longer
// fits lowered limits, the e-stop's words and the coarse state without a token, the header
// chip's words (Pausing…, a prepared session after an ended one), and the assessment's limits:
// furthest angles from the patient's limits, a raise confirmed by name, the limit history.
import {
  alarms, assert, choose, confirm, deviceState, fillPlan, homeIfNeeded, login, page, previewDone, rest, shoot, tab, test,
  text, useShortPlan, waitDevice, waitText,
} from "./harness.mjs";

export const PT = `P-TRUTH-${process.pid}`;
const esc = (v) => String(v).replace(/[.*+?^${}()|[\]\\]/g, "\\$&");

/// Creates patient `code` with `limits` over REST unless it exists; returns it.
export async function patient(code, limits, force = 150) {
  const found = (await rest.get("/patients")).body.find((p) => p.pseudonym === code);
  if (found) return found;
  const r = await rest.post("/patients", { pseudonym: code, display_name: "Truth test", rom_limits_deg: limits, force_limit_n: force });
  assert(r.status === 201, `patient not created: ${JSON.stringify(r.body)}`);
  return r.body;
}

/// The drawing's state once the measured angle on `axis` has passed `minDeg` in direction `sign`
/// (the hook: the sample drawn and each view's drawn points, screen coordinates, y down).
async function drawnAt(axis, sign, minDeg) {
  await page.waitForFunction(([ax, sg, min]) => {
    const m = window.ankleUi?.mechanism?.();
    return m && sg * m.sample.pose_deg[ax] > min;
  }, [axis, sign, minDeg], { timeout: 30000 });
  return page.evaluate(() => window.ankleUi.mechanism());
}

/// Every drawn part of the foot lies inside the drawing (none cut off at its edges).
async function footInside() {
  return page.evaluate(() => {
    const svg = document.querySelector("#mechanism").getBoundingClientRect();
    const parts = [...document.querySelectorAll('#mechanism [data-part="foot"]')];
    const out = parts.map((p) => p.getBoundingClientRect())
      .filter((r) => r.top < svg.top - 0.5 || r.left < svg.left - 0.5 || r.bottom > svg.bottom + 0.5 || r.right > svg.right + 0.5);
    return { parts: parts.length, outside: out.length };
  });
}

async function runMotion(motion, amplitude = 6) {
  await useShortPlan({ motion, amplitude_deg: amplitude, amplitude_neg_deg: amplitude, omega_max_deg_s: 8, length: 2 });
  await homeIfNeeded();
  await page.locator("#btn-start").click();
  await waitText("#session-state", /^Running$/);
}

async function stopRun() {
  const d = await deviceState();
  if (d.session && ["running", "paused"].includes(d.session.state)) {
    await page.locator("#btn-stop").click();
    await waitText("#session-state", /Stopped/, 20000);
  }
}

export function truthTests() {
  test("issue 28 finding 1: the robot drawing follows the kinematics' frame: toes down in plantarflexion, one view per axis", async () => {
    if (!(await page.locator("#app-view").isVisible())) await login();
    await patient(PT, { plantarflexion: 20, dorsiflexion: 15, inversion: 15, eversion: 12, adduction: 20, abduction: 20 });
    await choose(PT);
    await runMotion("plantarflexion_dorsiflexion");
    const neutral = await page.evaluate(() => window.ankleUi?.mechanism?.());
    assert(neutral && neutral.views?.side && neutral.views?.front && neutral.views?.top,
      `no side, front and top view drawn: ${JSON.stringify(neutral)}`);
    const plantar = await drawnAt(0, 1, 4);
    const dorsi = await drawnAt(0, -1, 4);
    const zero = await page.evaluate(() => window.ankleUi.mechanismAt([0, 0, 0]));
    // Screen y grows downwards: the toe's drawn height is −y.
    const toe = (m) => -m.views.side.toe[1];
    assert(toe(plantar) < toe(zero) && toe(dorsi) > toe(zero),
      `toe height: plantarflexion ${toe(plantar).toFixed(1)}, neutral ${toe(zero).toFixed(1)}, dorsiflexion ${toe(dorsi).toFixed(1)}`);
    // The tilt against the FK of the measured legs (the sample drawn): plantarflexion lowers
    // B_1 (SPEC §2, paper Table 3), and its leg is the one that shortens.
    for (const m of [plantar, dorsi]) {
      const a = m.sample.pose_deg[0];
      const toeBelowHeel = m.views.side.toe[1] > m.views.side.heel[1];
      assert(toeBelowHeel === a > 0, `side view: toe ${toeBelowHeel ? "below" : "above"} the heel at α = ${a.toFixed(1)}°`);
      assert((m.views.side.b1[1] > zero.views.side.b1[1]) === a > 0, `B_1 drawn ${m.views.side.b1[1] > zero.views.side.b1[1] ? "lower" : "higher"} at α = ${a.toFixed(1)}°`);
      assert(Math.sign(m.sample.displacement_mm[0]) === -Math.sign(a), `leg 1 ${m.sample.displacement_mm[0].toFixed(1)} mm at α = ${a.toFixed(1)}°`);
    }
    const inside = await footInside();
    assert(inside.parts >= 3 && inside.outside === 0, `foot parts ${inside.parts}, cut off: ${inside.outside}`);
    await page.locator(".mech-card").scrollIntoViewIfNeeded();
    await shoot("truth-mechanism-plantar");
    await stopRun();
    // Inversion lowers B_2's side: the front view.
    await runMotion("inversion_eversion");
    for (const sign of [1, -1]) {
      const m = await drawnAt(1, sign, 3);
      const b = m.sample.pose_deg[1];
      const b2Lower = m.views.front.b2[1] > m.views.front.b3[1];
      assert(b2Lower === b > 0, `front view: B_2's side ${b2Lower ? "lower" : "higher"} than B_3's at β = ${b.toFixed(1)}°`);
    }
    await page.locator(".mech-card").scrollIntoViewIfNeeded();
    await shoot("truth-mechanism-inversion");
    await stopRun();
    // Adduction turns the toe towards +x (Rz(γ) of a toe at −y): the top view, +x to the right.
    await runMotion("adduction_abduction");
    for (const sign of [1, -1]) {
      const m = await drawnAt(2, sign, 3);
      const g = m.sample.pose_deg[2];
      const right = m.views.top.toe[0] > m.views.top.centre[0];
      assert(right === g > 0, `top view: toe turned ${right ? "right (+x)" : "left (−x)"} at γ = ${g.toFixed(1)}°`);
    }
    await stopRun();
    assert((await footInside()).outside === 0, "the foot is cut off");
  });

  test("issue 28 finding 2: a double tap on Start or Stop shows no error, and nothing stale after the end", async () => {
    await choose(PT);
    await useShortPlan({ length: 20 });
    await homeIfNeeded();
    let sent = 0, answered = 0;
    const onRequest = (r) => { if (/\/sessions\/\d+\/(start|stop)$/.test(r.url())) sent++; };
    const onResponse = (r) => { if (/\/sessions\/\d+\/(start|stop)$/.test(r.url())) answered++; };
    page.on("request", onRequest);
    page.on("response", onResponse);
    try {
      await page.locator("#btn-start:enabled").waitFor();
      await page.locator("#btn-start").dblclick();
      await waitText("#session-state", /^Running$/);
      await page.waitForFunction(() => true);  // one turn of the page's event loop
      for (let i = 0; i < 100 && answered < sent; i++) await page.waitForTimeout(50);
      assert(answered === sent, `${sent - answered} start requests unanswered`);
      const refused = page.locator('#banners [data-key="refused"]');
      assert(await refused.count() === 0, `a double tap on Start shows: ${await text("#banners")}`);
      await page.locator("#btn-stop").dblclick();
      await waitText("#session-state", /Stopped/, 20000);
      for (let i = 0; i < 100 && answered < sent; i++) await page.waitForTimeout(50);
      assert(await refused.count() === 0, `after the session's end: ${await text("#banners")}`);
      await shoot("truth-double-tap");
    } finally {
      page.off("request", onRequest);
      page.off("response", onResponse);
    }
  });

  test("issue 28 finding 3: limits lowered after a session was prepared: the Run tab says at once it no longer fits, and why", async () => {
    const code = `P-LOWER-${process.pid}`;
    await patient(code, { plantarflexion: 15, dorsiflexion: 12 });
    await choose(code);
    await useShortPlan({ amplitude_deg: 8, amplitude_neg_deg: 6, length: 2 });
    await homeIfNeeded();
    // This tablet lowers the plantarflexion limit (Patients tab): 15° → 5°.
    await tab("patients");
    await page.locator(".patient-row", { hasText: code }).locator('[data-testid="edit-patient"]').click();
    await page.locator('#patient-form [name="plantarflexion"]').fill("5");
    await page.locator("#patient-form button[type=submit]").click();
    await waitText("#current-patient", /plantarflexion 5°/);
    await tab("run");
    await waitText("#run-fit", /no longer fits/i, 5000);
    const why = await text("#run-fit");
    assert(/plantarflexion/i.test(why) && /5°/.test(why) && /8°/.test(why), `why: ${why}`);
    assert(await page.locator("#btn-start").isDisabled(), "Start is offered for a plan beyond the limits");
    assert(!/Ready: press Start/.test(await text("#control-line")), await text("#control-line"));
    const limits = await page.evaluate(() => window.ankleUi.runInfo().limits);
    assert(limits[0] === 5, `the live plot draws the old limit: ${limits}`);
    await shoot("truth-no-longer-fits");
    // Another tablet lowers the dorsiflexion (REST): the Run tab follows without a tap.
    const p = (await rest.get("/patients")).body.find((x) => x.pseudonym === code);
    assert((await rest.call("PATCH", `/patients/${p.id}`, { rom_limits_deg: { dorsiflexion: 3 } })).status === 200, "PATCH");
    await waitText("#run-fit", /dorsiflexion/i, 8000);
    assert((await page.evaluate(() => window.ankleUi.runInfo().limits))[1] === -3, "the new dorsiflexion limit is not drawn");
  });

  test("issue 28 finding 4: e-stop words true to the motors; logged out the coarse state, never 'unknown'; no stale banner after login", async () => {
    if (!(await page.locator("#app-view").isVisible())) await login();
    await choose(PT);
    await useShortPlan({ length: 20 });
    await homeIfNeeded();
    await page.locator("#btn-start").click();
    await waitText("#session-state", /^Running$/);
    await page.locator("#estop").click();
    await alarms().first().waitFor();
    await waitDevice((d) => d.drives?.every((x) => ["switch_on_disabled", "ready_to_switch_on", "switched_on"].includes(x.state)), "its motors off", 10000);
    await waitText('#banners [data-key="estop"]', /motors are off/, 5000);
    assert(!/stops and holds/.test(await text("#banners")), await text("#banners"));
    await shoot("truth-estop-words");
    await alarms().first().locator('[data-testid="banner-reset"]').click();
    await confirm(page, true);
    await waitText("#device-state", /^Ready$/);
    // A session paused by the logout: the login screen shows it, coarse but true.
    await useShortPlan({ length: 20 });
    await page.locator("#btn-start").click();
    await waitText("#session-state", /^Running$/);
    await page.locator("#logout").click();
    await confirm(page, true);
    await page.locator("#login-view").waitFor({ state: "visible" });
    await waitDevice((d) => d.state === "paused", "paused by the logout", 5000);
    await waitText("#device-state", /Paused/, 5000);
    assert(!/unknown/.test(await text(".top")), `logged out: ${await text(".top")}`);
    await shoot("truth-logged-out-state");
    // The e-stop logged out: its words follow the state the server gives.
    await page.locator("#estop").click();
    await page.locator('#banners [data-key="estop-sent"]').waitFor();
    await waitText('#banners [data-key="estop-sent"]', /motors are off/, 10000);
    assert(!/stops and holds/.test(await text("#banners")), await text("#banners"));
    await waitText("#device-state", /SAFETY STOP|Safety stop/, 5000);
    await login();
    await alarms().first().waitFor();
    assert(await page.locator('#banners [data-key="estop-sent"]').count() === 0, `stale after login: ${await text("#banners")}`);
    assert(!/Log in to see its state/.test(await text("#banners")), await text("#banners"));
    await alarms().first().locator('[data-testid="banner-reset"]').click();
    await confirm(page, true);
    await waitText("#device-state", /^Ready$/);
  });

  test("issue 28 finding 5: the header chip: a prepared session, not the last one's end; Pausing… until at rest; an assessment before Start", async () => {
    if (!(await page.locator("#app-view").isVisible())) await login();
    await patient(PT, { plantarflexion: 20, dorsiflexion: 15 });
    await choose(PT);
    await useShortPlan({ length: 1 });
    await homeIfNeeded();
    await page.locator("#btn-start").click();
    await waitText("#session-state", /Completed/, 60000);
    await waitText("#device-state", /Finished|Ready/);
    await useShortPlan({ amplitude_deg: 12, amplitude_neg_deg: 10, omega_max_deg_s: 8, ramp_s: 1.2, length: 5 });
    await waitText("#session-state", /Prepared, not started/);
    assert(!/Finished|Stopped/.test(await text("#device-state")), `a prepared session under "${await text("#device-state")}"`);
    await shoot("truth-prepared-chip");
    await page.locator("#btn-start").click();
    await waitText("#session-state", /^Running$/);
    await page.waitForFunction(() => Math.abs(window.ankleUi.mechanism().sample.rate_deg_s[0]) > 5, null, { timeout: 20000 });
    await page.locator("#btn-pause").click();
    await waitText("#device-state", /Pausing…/, 3000);
    assert(/Pausing…/.test(await text("#session-state")), `session: ${await text("#session-state")}`);
    await waitText("#device-state", /^Paused$/, 15000);
    const rate = await page.evaluate(() => window.ankleUi.mechanism().sample.rate_deg_s[0]);
    assert(Math.abs(rate) < 0.5, `"Paused" while the foot moves at ${rate.toFixed(2)} °/s`);
    await page.locator("#btn-stop").click();
    await waitText("#session-state", /Stopped/, 20000);
    // An assessment prepared, not started: nothing is being assessed yet.
    await tab("assess");
    await page.locator("#assess-create").click();
    await waitText("#session-state", /Prepared, not started/);
    const found = await text("#assess-found");
    assert(!/being assessed/.test(found), `before Start: ${found}`);
    await shoot("truth-assessment-prepared");
  });
}

export { esc };
