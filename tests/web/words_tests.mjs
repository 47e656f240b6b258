// Browser tests of issue 28 finding 10 (clinical words), registered by clinic_test.mjs: every
// error code docs/openapi.json lists, and real refusals provoked through the API, come out of
// web/js/errors.js with no field name, raw number or paper reference; the examples in
// the UI (force limit, patient code in any script, the sine note under the preview, "0.1 to
// 0.1 s", an auto-filled 1.4000000000000001, smoothness below 0, a warm-up that turned the
// auto-filled time to full speed into an error, a plan longer than a session).
import { readFileSync } from "node:fs";
import path from "node:path";
import { API, PASSWORD, allowConsoleErrors, assert, choose, consoleErrors, fillPlan, login, page, previewDone, rest, root, shoot, tab, test, text, waitText } from "./harness.mjs";

/// What a therapist must never read: an identifier (snake_case), a raw float, seconds past a
/// few minutes, the paper's conditions, or a leaked JavaScript value.
export function engineeringIn(words) {
  const found = [];
  for (const [re, what] of [[/\b[a-z]+(?:_[a-z0-9]+)+\b/, "a field name"], [/\d\.\d{4,}/, "a raw number"],
    [/\b\d{4,} s\b/, "seconds"], [/paper condition/i, "the paper"], [/\bT_(?:\d|e)\b/, "the paper's symbols"], [/\bundefined\b|\bnull\b|NaN|\[object/, "a JavaScript value"],
    [/\bHTTP \d/, "an HTTP status"], [/\b(\d+(?:\.\d+)?) to \1\b/, "a range of one value"]]) {
    const m = words.match(re);
    if (m) found.push(`${what} "${m[0]}"`);
  }
  return found;
}

const openapi = JSON.parse(readFileSync(path.join(root, "docs/openapi.json"), "utf8"));
const CODES = openapi.components.schemas.Error.properties.error.properties.code.enum;
/// Every field a request body may name (errors name these).
function requestFields() {
  const schemas = openapi.components.schemas, out = new Set();
  const walk = (s, prefix, depth) => {
    if (!s || depth > 4) return;
    if (s.$ref) s = schemas[s.$ref.split("/").pop()];
    for (const k of ["allOf", "oneOf", "anyOf"]) for (const x of s[k] || []) walk(x, prefix, depth + 1);
    for (const [k, v] of Object.entries(s.properties || {})) { out.add(prefix + k); walk(v, `${prefix}${k}.`, depth + 1); }
  };
  for (const item of Object.values(openapi.paths))
    for (const op of Object.values(item)) for (const media of Object.values(op?.requestBody?.content || {})) walk(media.schema, "", 0);
  return [...out];
}

async function wordsOf(errors) {
  return page.evaluate(async (list) => {
    const { errorWords } = await import("/js/errors.js");
    return list.map((e) => errorWords(e));
  }, errors);
}

export function wordsTests() {
  test("issue 28 finding 10: every API error code, with every field it may name, in clinical words", async () => {
    if (!(await page.locator("#app-view").isVisible())) await login();
    const known = await page.evaluate(async () => (await import("/js/errors.js")).ERROR_CODES);
    const missing = CODES.filter((c) => !known.includes(c));
    assert(!missing.length, `no words for ${missing.join(", ")}`);
    const fields = [undefined, ...requestFields()];
    const messages = ["not possible while the device is running", "the session is stopped: create a new one",
      "force_limit_n must lie in 1..300", "plan lasts 13200 s, longer than 7200 s",
      "ramp longer than a quarter excursion (T_1 = 1 s > T_e/4 = 0.8 s for 6 deg)"];
    const cases = [];
    for (const code of CODES) for (const field of fields) for (const message of messages)
      cases.push({ status: 422, code, field, message });
    const words = await wordsOf(cases);
    const bad = words.map((w, i) => [cases[i], w, engineeringIn(w)]).filter(([, , f]) => f.length);
    assert(!bad.length, `${bad.length} in engineering words, e.g. ${JSON.stringify(bad.slice(0, 3))}`);
  });

  test("a session's end in words: an active program refused because the patient pushed through its zero says so", async () => {
    if (!(await page.locator("#app-view").isVisible())) await login();
    const ends = await page.evaluate(async () => {
      const { END_REASON_WORDS, outcomeWords } = await import("/js/words.js");
      return { reasons: Object.values(END_REASON_WORDS),
        notAtRest: outcomeWords({ state: "stopped", end_reason: "not_at_rest" }),
        byTherapist: outcomeWords({ state: "stopped", end_reason: "stop", stopped_by: "therapist" }),
        early: outcomeWords({ state: "stopped", end_reason: "stop" }) };
    });
    assert(/pushing while the zero was taken/.test(ends.notAtRest) && /relax/.test(ends.notAtRest), ends.notAtRest);
    assert(ends.byTherapist === "Stopped by therapist" && ends.early === "Stopped early", JSON.stringify(ends));
    const bad = ends.reasons.filter((w) => engineeringIn(w).length);
    assert(!bad.length, `in engineering words: ${bad.join(" | ")}`);
  });

  test("issue 28 finding 10: real refusals provoked through the API, in clinical words", async () => {
    const login401 = await fetch(`${API}/auth/login`, { method: "POST", body: JSON.stringify({ username: "therapist", password: "wrong-one-1" }) });
    const refusals = [
      await rest.post("/patients", { pseudonym: `P-F-${process.pid}`, force_limit_n: 999 }),
      await rest.post("/patients", { pseudonym: "P/1" }),
      await rest.post("/patients", { pseudonym: 7 }),
      await rest.post("/patients", { pseudonym: `P-R-${process.pid}`, rom_limits_deg: { plantarflexion: 80 } }),
      await rest.post("/patients", { pseudonym: `P-U-${process.pid}`, rom_limits_deg: { sideways: 3 } }),
      await rest.post("/plans/preview", { motion: "plantarflexion_dorsiflexion", amplitude_deg: 5, omega_max_deg_s: 0.5, ramp_s: 0.3, cycles: 1000 }),
      await rest.post("/plans/preview", { motion: "plantarflexion_dorsiflexion", amplitude_deg: 5, omega_max_deg_s: 99, ramp_s: 0.3 }),
      await rest.post("/sessions", { patient_id: 99999999, plan: {} }),
      await rest.get("/users"),
      await rest.get("/sessions/99999999"),
      await rest.post("/device/home/x"),
      { status: 401, body: await login401.json() },
    ];
    const errors = refusals.map((r) => ({ status: r.status, ...(r.body?.error || {}) }));
    assert(errors.every((e) => e.status >= 400 && e.code), `not refusals: ${JSON.stringify(errors)}`);
    const words = await wordsOf(errors);
    const bad = words.map((w, i) => [errors[i].code, errors[i].field, w, engineeringIn(w)]).filter((x) => x[3].length);
    assert(!bad.length, JSON.stringify(bad));
    const force = words[0];
    assert(/largest force on the foot/.test(force) && /1 to \d+ N/.test(force), force);
  });

  test("issue 28 finding 10: the issue's examples on the Patients and Plan tabs", async () => {
    if (!(await page.locator("#app-view").isVisible())) await login();
    const errorsBefore = consoleErrors.length;
    // A force beyond the device's, and a patient code in another script.
    await tab("patients");
    const form = page.locator("#patient-form");
    await form.locator('[name="pseudonym"]').fill(`Zoë Ünal 李 ${process.pid}`);
    await form.locator('[name="force_limit_n"]').fill("999");
    await form.locator('[name="plantarflexion"]').fill("15");
    await form.locator('[name="dorsiflexion"]').fill("15");
    await form.locator('button[type="submit"]').click();
    await waitText("#patient-error", /largest force on the foot/, 5000);
    assert(!engineeringIn(await text("#patient-error")).length, await text("#patient-error"));
    await form.locator('[name="force_limit_n"]').fill("150");
    await form.locator('button[type="submit"]').click();
    await choose(`Zoë Ünal 李 ${process.pid}`);
    // Defaults that fit 15° each way: a time to full speed of 1.4 s, shown as 1.4.
    await tab("plan");
    await page.locator('#plan-form [name="motion"]').selectOption("inversion_eversion");
    await page.locator('#plan-form [name="motion"]').selectOption("plantarflexion_dorsiflexion");
    await previewDone(/Within every limit/);
    const values = await page.locator("#plan-form input").evaluateAll((xs) => xs.map((x) => x.value));
    assert(values.every((v) => !/\d\.\d{4,}/.test(v)), `raw numbers in the form: ${values}`);
    assert((await page.locator('#plan-form [name="ramp_s"]').inputValue()) === "1.4", await page.locator('#plan-form [name="ramp_s"]').inputValue());
    // A warm-up repetition: the auto-filled time follows it instead of turning into an error.
    await fillPlan({ warmup_cycles: 1 });
    await previewDone(/Within every limit/);
    assert(await page.locator('[data-error-for="ramp_s"]').isHidden(), await text('[data-error-for="ramp_s"]'));
    // A range shrunk to one value is said as one value.
    await fillPlan({ warmup_cycles: 0, amplitude_deg: 0.5, amplitude_neg_deg: 0.5, omega_max_deg_s: 3, ramp_s: 0.1 });
    await previewDone(/Within every limit/);
    const hint = await text('[data-range-for="ramp_s"]');
    assert(/^0\.1 s /.test(hint), hint);
    // The sine wave's note, in words, not the planner's code and the paper's condition.
    await fillPlan({ amplitude_deg: 5, amplitude_neg_deg: 5, omega_max_deg_s: 5, ramp_s: 0.3, profile: "sine" });
    await previewDone(/Within every limit/);
    const notes = await text("#preview-violations");
    assert(/gentle start/.test(notes) && !engineeringIn(notes).length, notes);
    await shoot("words-plan-sine");
    // A plan longer than a session may last: said in hours and minutes.
    await fillPlan({ profile: "blended", omega_max_deg_s: 0.5, length: 1000 });
    await page.waitForFunction(() => /longer than a session/.test(document.querySelector("#plan-form").innerText), null, { timeout: 30000 });
    const tab_ = await text("#tab-plan");
    assert(!engineeringIn(tab_).length, engineeringIn(tab_).join("; "));
    await shoot("words-plan-too-long");
    allowConsoleErrors(errorsBefore, /status of 422 /);  // the force and the plan's length, refused on purpose
    // Smoothness below 0 is not said to be "higher is smoother".
    await tab("history");
    assert(!/Higher is smoother/i.test(await text("#tab-history")), await text('[data-testid="smooth-hint"]'));
  });
}
