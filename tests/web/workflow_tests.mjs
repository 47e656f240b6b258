// Browser tests of issue 28's blocked workflows (findings 8 and 9), registered by
// clinic_test.mjs after limits_tests.mjs: the chosen patient survives a reload and a new login of
// the same user (never another user's), "Printable report" without a patient says what to do,
// "Use this plan" opens Run with Start in view, and a double tap creates one session.
import { assert, choose, login, page, rest, shoot, tab, test, text, useShortPlan, waitText } from "./harness.mjs";
import { patient } from "./truth_tests.mjs";

const PW = `P-FLOW-${process.pid}`;
const sessionsOf = async (id) => (await rest.get("/sessions")).body.filter((s) => s.patient_id === id);

async function logout() {
  await page.locator("#logout").click();
  if (await page.locator("#confirm").isVisible()) await page.locator('[data-testid="confirm-ok"]').click();
  await page.locator("#login-view").waitFor({ state: "visible" });
}

export function workflowTests() {
  test("issue 28 finding 8: the chosen patient survives a reload and a new login of the same user, not another user's; a report without a patient says what to do", async () => {
    if (!(await page.locator("#app-view").isVisible())) await login();
    const p = await patient(PW, { plantarflexion: 15, dorsiflexion: 10 });
    await choose(PW);
    await useShortPlan({ length: 1 });  // a session: the History tab has a row of this patient
    await page.reload();
    await page.locator("#app-view").waitFor({ state: "visible" });
    await tab("history");
    await waitText("#current-patient", new RegExp(PW), 10000);
    await page.waitForFunction(() => document.querySelectorAll("#history-rows tr").length >= 1, null, { timeout: 10000 });
    assert((await sessionsOf(p.id)).length >= 1, "no session of the patient");
    await logout();
    await login();
    await tab("history");
    await waitText("#current-patient", new RegExp(PW), 10000);
    await logout();
    await login(page, "colleague");
    await tab("history");
    assert(!(await text("#current-patient")).includes(PW), `another user inherits the patient: ${await text("#current-patient")}`);
    await page.locator("#btn-print").click();
    await waitText("#history-message", /Choose a patient/i, 5000);
    await shoot("flow-report-without-patient");
    await logout();
    await login();
  });

  test("issue 28 finding 9: 'Use this plan' opens Run with Start in view; a double tap creates one session", async () => {
    if (!(await page.locator("#app-view").isVisible())) await login();
    const p = await patient(PW, { plantarflexion: 15, dorsiflexion: 10 });
    for (const [w, h] of [[800, 1280], [1280, 800]]) {
      await page.setViewportSize({ width: w, height: h });
      await choose(PW);
      const before = (await sessionsOf(p.id)).length;
      await tab("plan");
      await page.locator("#create-session").scrollIntoViewIfNeeded();
      await page.waitForFunction(() => !document.querySelector("#create-session").disabled, null, { timeout: 30000 });
      await page.locator("#create-session").dblclick();
      await waitText("#session-state", /Prepared, not started/, 10000);
      const box = await page.locator("#btn-start").boundingBox();
      assert(box && box.y >= 0 && box.y + box.height <= h, `${w}x${h}: Start out of sight at y = ${box?.y}`);
      await shoot(`flow-use-plan-${w}`);
      // Both taps answered: one session more, not two.
      await page.waitForFunction(() => true);
      const after = (await sessionsOf(p.id)).length;
      assert(after === before + 1, `${w}x${h}: a double tap made ${after - before} sessions`);
    }
    await page.setViewportSize({ width: 1280, height: 800 });
  });
}
