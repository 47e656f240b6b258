// Browser tests of issue 28 finding 6, registered by clinic_test.mjs after truth_tests.mjs: the
// assessment's furthest angles default to the patient's limits; "Use as new limits" that raises
// a limit asks first, naming the change; every limit change is kept as a history the therapist
// can go back to, and a raise is an audited confirmation event. They restart ankled with the
// stiff simulated patient of assessment_tests.mjs (7° / 4°) so that an assessment takes seconds.
import { spawnSync } from "node:child_process";

import {
  ANKLED, API, assert, choose, confirm, dataDir, homeIfNeeded, login, page, PASSWORD, rest, restartDaemon, shoot, tab, test,
  text, waitText, writeConfig,
} from "./harness.mjs";
import { patient } from "./truth_tests.mjs";

const PL = `P-LIMITS-${process.pid}`;
const field = (name) => page.locator(`#assess-form [name="${name}"]`);

/// An admin's token (the audit is for admins), the account added once.
async function adminToken() {
  const add = spawnSync(ANKLED, ["user", "add", "clinic-admin", "--role", "admin", "--password-stdin", "--data-dir", dataDir],
    { input: `${PASSWORD}\n` });
  if (add.status !== 0 && !/exists/.test(String(add.stderr))) throw new Error(`user add: ${add.stderr}`);
  const r = await fetch(`${API}/auth/login`, { method: "POST", body: JSON.stringify({ username: "clinic-admin", password: PASSWORD }) });
  return (await r.json()).token;
}

export function limitsTests() {
  test("issue 28 finding 6: the assessment's furthest angles default to the patient's limits", async () => {
    if (!(await page.locator("#app-view").isVisible())) await login();
    await patient(PL, { plantarflexion: 5, dorsiflexion: 3 });
    await choose(PL);
    await tab("assess");
    assert(await field("max_positive_deg").inputValue() === "5" && await field("max_negative_deg").inputValue() === "3",
      `furthest angles: ${await field("max_positive_deg").inputValue()} / ${await field("max_negative_deg").inputValue()}`);
    await waitText("#assess-explain", /at most 5°.*at most 3°/);
    await field("motion").selectOption("inversion_eversion");
    // This patient's inversion is the device's: within the device's range less the margin.
    const lim = (await rest.get("/patients")).body.find((p) => p.pseudonym === PL).rom_limits_deg;
    const device = (await rest.get("/device/limits")).body;
    const inversion = Math.min(lim.inversion, device.rom_limits_deg.inversion - device.plan_margin_deg);
    assert(Number(await field("max_positive_deg").inputValue()) === inversion, `inversion: ${await field("max_positive_deg").inputValue()}, not ${inversion}`);
    await field("motion").selectOption("plantarflexion_dorsiflexion");
    await shoot("limits-assess-defaults");
  });

  test("issue 28 finding 6: a raise from 'Use as new limits' asks first, naming the change; the history goes back; the raise is audited", async () => {
    const cfg = writeConfig("stiff-patient.toml", "[device.sim_patient_end_deg]\nplantarflexion = 7.0\ndorsiflexion = 4.0\n");
    await restartDaemon(["--config", cfg]);
    const p = await patient(PL, { plantarflexion: 5, dorsiflexion: 3 });
    await choose(PL);
    await tab("assess");
    // Beyond the limits on purpose: the therapist looks for the patient's own range.
    await field("motion").selectOption("plantarflexion_dorsiflexion");
    await field("speed_deg_s").fill("3");
    await field("max_positive_deg").fill("12");
    await field("max_negative_deg").fill("8");
    await page.locator("#assess-create:enabled").click();
    await waitText("#session-state", /Prepared, not started/);
    await homeIfNeeded();
    await page.locator("#btn-start:enabled").click();
    await waitText("#session-state", /^Completed$/, 90000);
    const view = "#run-assess-result";
    await page.locator(view).waitFor({ state: "visible" });
    await page.locator(`${view} [data-testid="margin"]`).fill("0.5");
    await waitText(`${view} [data-testid="new-limits"]`, /plantarflexion 6\.\d°/);
    await page.locator(`${view} [data-testid="apply-limits"]`).click();
    const words = await confirm(page, false);
    assert(/raises/i.test(words) && /plantarflexion 5° → 6\.\d°/.test(words) && /dorsiflexion 3° → 3\.\d°/.test(words), `the question: ${words}`);
    let now = (await rest.get(`/patients/${p.id}`)).body.rom_limits_deg;
    assert(now.plantarflexion === 5 && now.dorsiflexion === 3, `Cancel changed the limits: ${JSON.stringify(now)}`);
    // Without the confirmation the server refuses the raise too.
    const sessionId = Number((await text("#session-label")).match(/(\d+)/)[1]);
    const direct = await rest.post(`/sessions/${sessionId}/apply-limits`, { margin_deg: 0.5 });
    assert(direct.status === 409 && /plantarflexion/.test(direct.body.error?.message), `an unconfirmed raise: ${direct.status} ${JSON.stringify(direct.body)}`);
    await page.locator(`${view} [data-testid="apply-limits"]`).click();
    await confirm(page, true);
    await waitText(`${view} [data-testid="apply-message"]`, /New limits saved/);
    now = (await rest.get(`/patients/${p.id}`)).body.rom_limits_deg;
    assert(now.plantarflexion > 6 && now.dorsiflexion > 3, `not applied: ${JSON.stringify(now)}`);
    await shoot("limits-raised");
    // The history: every change, newest first; going back to the first restores it.
    const history = await rest.get(`/patients/${p.id}/limit-history`);
    assert(history.status === 200 && history.body.length >= 2, `history: ${history.status} ${JSON.stringify(history.body)}`);
    assert(history.body[0].raised.includes("plantarflexion") && history.body[0].username === "therapist", JSON.stringify(history.body[0]));
    await tab("patients");
    await page.locator(".patient-row", { hasText: PL }).locator('[data-testid="limit-history"]').click();
    const list = page.locator("#limit-history");
    await list.waitFor({ state: "visible" });
    await waitText("#limit-history", /plantarflexion 5° → 6\.\d°/);
    assert(/therapist/.test(await text("#limit-history")) && /raise confirmed/i.test(await text("#limit-history")), await text("#limit-history"));
    await shoot("limits-history");
    await list.locator('[data-testid="restore-limits"]').last().click();
    const back = await confirm(page, true);
    assert(/plantarflexion 6\.\d° → 5°/.test(back), `the restore question: ${back}`);
    await waitText("#current-patient", /plantarflexion 5°, dorsiflexion 3°/);
    now = (await rest.get(`/patients/${p.id}`)).body.rom_limits_deg;
    assert(now.plantarflexion === 5 && now.dorsiflexion === 3, `not restored: ${JSON.stringify(now)}`);
    // The raise is in the audit log as a confirmed raise, with what changed.
    const token = await adminToken();
    const audit = await (await fetch(`${API}/audit?limit=50`, { headers: { Authorization: `Bearer ${token}` } })).json();
    const raise = audit.find((e) => /raise/.test(e.action) || /raise_confirmed/.test(e.detail));
    assert(raise && /plantarflexion/.test(raise.detail) && raise.username === "therapist", `no audited raise: ${JSON.stringify(audit.slice(0, 5))}`);
  });
}
