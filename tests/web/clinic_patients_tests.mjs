// Browser tests of issue 29's patients across robots on the tablet, registered by
// clinic_test.mjs: a patient from another robot shows "from robot R" beside the pseudonym; a
// raise the clinic holds shows the clinic's limits against the current ones with "Confirm the
// raise"; a clinic's rename to a pseudonym another patient here has is said beside the name kept;
// a patient of the same pseudonym on another robot shows "Same pseudonym on robot R —
// confirm they are the same person" with its confirm button. Both confirmations are a
// therapist's: an observer sees them disabled, with why. The clinic's state is written into the
// robot's store as its import leaves it (tests/clinic/test_patients.py and test_same_person.py
// bring real ones through the records service).
import { spawnSync } from "node:child_process";
import path from "node:path";

import { ANKLED, assert, confirm, dataDir, login, page, PASSWORD, rest, shoot, tab, test, text, waitText } from "./harness.mjs";
import { patient } from "./truth_tests.mjs";

const PF = `P-FROM-${process.pid}`;
const PD = `P-TWIN-${process.pid}`;
const VIEWER = `viewer-${process.pid}`;
const TAKEN = `P-GONE-${process.pid}`;  // the clinic's new name for PF, another patient's here
const TWIN = { origin_instance: "0b0e5b6c-0000-4000-8000-0000000000a2", local_id: 9 };

/// SQL on the robot's store, beside the running ankled (WAL: it waits for the writer).
function sql(statement) {
  const r = spawnSync("sqlite3", ["-cmd", ".timeout 10000", path.join(dataDir, "ankled.db"), statement]);
  if (r.status !== 0) throw new Error(`sqlite3: ${r.stderr}`);
  return String(r.stdout);
}
const quoted = (s) => `'${s.replaceAll("'", "''")}'`;
const row = (code) => page.locator(`.patient-row[data-pseudonym="${code}"]`);

/// The two patients as the clinic's import leaves them: one from robot ward-far with a raise of
/// plantarflexion held and renamed by the clinic to a pseudonym taken here, one flagged as maybe
/// the same person as a patient of robot ward-twin.
async function clinicPatients() {
  const from = await patient(PF, { plantarflexion: 10, dorsiflexion: 8 });
  const twin = await patient(PD, { plantarflexion: 12, dorsiflexion: 9 });
  sql(`UPDATE patients SET clinic_state = json_set(coalesce(clinic_state, '{}'), '$.origin_device', 'ward-far', '$.pseudonym_taken', ${quoted(TAKEN)}) WHERE id = ${from.id};` +
    `DELETE FROM clinic_pending_raises WHERE patient_id = ${from.id};` +
    "INSERT INTO clinic_pending_raises(patient_id, doc, raised, limits_hlc, received_at) VALUES(" +
    `${from.id}, ${quoted(JSON.stringify({ rom_limits_deg: { ...from.rom_limits_deg, plantarflexion: 14 }, force_limit_n: from.force_limit_n }))}, ` +
    `'["plantarflexion"]', ${quoted(JSON.stringify({ physical_ms: 1, counter: 0, instance: TWIN.origin_instance }))}, ${Date.now() / 1000});` +
    `UPDATE patients SET clinic_state = json_remove(json_set(coalesce(clinic_state, '{}'), '$.possible_duplicates', ` +
    `json(${quoted(JSON.stringify([{ ...TWIN, robot: "ward-twin" }]))})), '$.same_person_confirmed') WHERE id = ${twin.id};`);
  return { from, twin };
}

export function clinicPatientsTests() {
  test("issue 29: an observer sees a patient from another robot, the clinic's held raise and a possible duplicate, the confirmations disabled with why", async () => {
    await clinicPatients();
    const add = spawnSync(ANKLED, ["user", "add", VIEWER, "--role", "observer", "--password-stdin", "--data-dir", dataDir], { input: `${PASSWORD}\n` });
    assert(add.status === 0 || /exists/.test(String(add.stderr)), `user add: ${add.stderr}`);
    if (await page.locator("#app-view").isVisible()) await page.locator("#logout").click();
    await login(page, VIEWER);
    await tab("patients");
    await waitText(`.patient-row[data-pseudonym="${PF}"] [data-testid="from-robot"]`, /^from robot ward-far$/);
    await waitText(`.patient-row[data-pseudonym="${PF}"] [data-testid="clinic-raise"]`, /plantarflexion 10° now → 14° from the clinic/);
    await waitText(`.patient-row[data-pseudonym="${PF}"] [data-testid="clinic-renamed"]`,
      new RegExp(`^The clinic renamed this patient ${TAKEN}, the pseudonym of another patient on this robot: they stay ${PF} here until that patient is renamed\\.$`));
    const raise = row(PF).locator('[data-testid="confirm-clinic-raise"]');
    assert(await raise.isDisabled(), "an observer may press Confirm the raise");
    assert(/Only a therapist/.test(await text(`.patient-row[data-pseudonym="${PF}"] [data-testid="confirm-clinic-raise-why"]`)), "no why beside the disabled raise");
    await waitText(`.patient-row[data-pseudonym="${PD}"] [data-testid="clinic-duplicate"]`, /Same pseudonym on robot ward-twin — confirm they are the same person/);
    assert(await row(PD).locator('[data-testid="confirm-same-person"]').isDisabled(), "an observer may confirm the same person");
    assert(/Only a therapist/.test(await text(`.patient-row[data-pseudonym="${PD}"] [data-testid="confirm-same-person-why"]`)), "no why beside the disabled confirm");
    // A patient registered here shows no robot.
    assert(await row(PD).locator('[data-testid="from-robot"]').count() === 0, "a patient of this robot shows a robot");
    await row(PF).scrollIntoViewIfNeeded();
    await shoot("clinic-patients-observer");
    await page.locator("#logout").click();
  });

  test("issue 29: a therapist confirms the clinic's raise and that a possible duplicate is the same person", async () => {
    const { from, twin } = await clinicPatients();
    if (await page.locator("#app-view").isVisible()) await page.locator("#logout").click();
    await login(page);
    await tab("patients");
    await waitText(`.patient-row[data-pseudonym="${PF}"] [data-testid="clinic-raise"]`, /plantarflexion 10° now → 14° from the clinic/);
    await row(PF).scrollIntoViewIfNeeded();
    await shoot("clinic-patients-therapist");
    await row(PF).locator('[data-testid="confirm-clinic-raise"]:enabled').click();
    const words = await confirm(page, true);
    assert(/plantarflexion 10° now → 14° from the clinic/.test(words), `the question: ${words}`);
    await row(PF).locator('[data-testid="clinic-raise"]').waitFor({ state: "detached" });
    const raised = (await rest.get(`/patients/${from.id}`)).body;
    assert(raised.rom_limits_deg.plantarflexion === 14 && raised.clinic.raise_held === false, `not raised: ${JSON.stringify(raised)}`);

    await row(PD).locator('[data-testid="confirm-same-person"]:enabled').click();
    const same = await confirm(page, true);
    assert(/registered on robot ward-twin/.test(same) && /stricter/.test(same), `the question: ${same}`);
    await waitText(`.patient-row[data-pseudonym="${PD}"] [data-testid="clinic-duplicate"]`, /Confirmed as the same person as on robot ward-twin/);
    const confirmed = (await rest.get(`/patients/${twin.id}`)).body.clinic.same_person_confirmed;
    assert(confirmed?.clinic_id?.local_id === TWIN.local_id, `not confirmed: ${JSON.stringify(confirmed)}`);
    const outbox = sql("SELECT count(*) FROM outbox WHERE topic = 'clinic_patient_same_person';").trim();
    assert(outbox === "1", `the confirmation not in the outbox: ${outbox}`);
    await row(PD).scrollIntoViewIfNeeded();
    await shoot("clinic-patients-confirmed");
  });
}
