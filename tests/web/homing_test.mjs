// Browser tests of Reset & home when the legs must find their home first (issue 26; web/js/
// reset_home.js, GET /device's homing_needed), run by ctest as web.homing on an ankled of their
// own: on the default device (absolute encoders) the dialog says how the foot moves to neutral and
// to check that the foot is strapped in; on the simulated device with incremental encoders
// (docs/examples/incremental-device.toml) it says that the legs search their reference switches
// and the device must be empty (strap open, foot out), and a home refused with the strap closed
// is said in words; the live angle then says it is not known (the pose is made up until the legs
// are homed) instead of showing a made-up one, and the drawing and plots show none. Screenshots at 1280×800 and 800×1280 in build/screenshots. Ends with
// "N passed, N failed"; UI_TEST_ONLY=REGEX runs some.
import path from "node:path";

import {
  allowConsoleErrors, assert, consoleErrors, deviceState, login, page, restartDaemon, root, runAll, shoot, tab, test,
  waitDevice, waitText,
} from "./harness.mjs";

const INCREMENTAL = path.join(root, "docs/examples/incremental-device.toml");

/// Opens Reset & home's dialog from the Run tab; its words.
async function openResetAndHome() {
  await tab("run");
  const home = page.locator("#btn-home");
  await page.waitForFunction(() => !document.querySelector("#btn-home").disabled, null, { timeout: 20000 });
  await home.click();
  const dialog = page.locator("#confirm");
  await dialog.waitFor({ state: "visible" });
  return dialog.innerText();
}

async function cancelDialog() {
  await page.locator('[data-testid="confirm-cancel"]').click();
  await page.locator("#confirm").waitFor({ state: "hidden" });
}

test("legs known from power-on: Reset & home says how the foot moves and to check it is strapped in", async () => {
  await login();
  const d = await deviceState();
  assert(d.homing_needed === false, `absolute encoders, yet homing_needed is ${d.homing_needed}`);
  await tab("run");
  await waitText("#angle-now", /^neutral|^(plantarflexion|dorsiflexion) \d/, 10000);
  const words = await openResetAndHome();
  assert(/moves the foot/.test(words) && /to neutral/.test(words) && /°\/s/.test(words), words);
  assert(/Check that the foot is strapped in/.test(words), words);
  assert(!/reference switch|take the foot out/.test(words), `homing words without homing: ${words}`);
  await shoot("reset-home-legs-known");
  await cancelDialog();
});

test("incremental legs: Reset & home says they search their switches, strap open and foot out; refused in words with the strap closed", async () => {
  await restartDaemon(["--config", INCREMENTAL]);
  const d = await waitDevice((x) => x.homing_needed === true && x.io_known, "homing_needed with incremental legs");
  assert(d.strap_closed, "the simulated foot starts strapped in");
  await tab("run");
  await waitText("#angle-now", /^unknown$/, 10000);
  await waitText("#angle-target", /^not known until the legs are homed$/, 1000);
  // The drawing and the plots show no made-up pose: greyed, said in words, a gap where the angle was.
  await page.waitForFunction(() => window.ankleUi.mechanism()?.poseKnown === false, null, { timeout: 5000 });
  const drawn = await page.evaluate(() => ({
    cls: document.querySelector("#mechanism").classList.contains("pose-unknown"),
    words: document.querySelector("#mechanism").textContent,
    measured: window.ankleUi.measuredAngles().slice(-5),
  }));
  assert(drawn.cls && /Pose not known until the legs are homed/.test(drawn.words), `drawing: ${JSON.stringify(drawn)}`);
  assert(!/ mm /.test(drawn.words), `lengths shown for an unknown pose: ${drawn.words}`);
  assert(drawn.measured.length > 0 && drawn.measured.every((v) => v === null),
    `the angle plot drew a made-up measured angle: ${JSON.stringify(drawn.measured)}`);
  await shoot("reset-home-pose-unknown");
  const words = await openResetAndHome();
  assert(/legs find their home first/.test(words), words);
  assert(/searches its reference switch/.test(words), words);
  assert(/open the strap/.test(words) && /take the foot out/.test(words) && /must be empty/.test(words), words);
  assert(!/strapped in|moves from/.test(words), `the move-to-neutral words while the pose is unknown: ${words}`);
  assert(/Home the legs/.test(await page.locator('[data-testid="confirm-ok"]').innerText()), "the button's words");
  await shoot("reset-home-homing-needed");
  // Confirmed with the strap still closed: the server refuses (409), the tablet says why.
  const before = consoleErrors.length;
  await page.locator('[data-testid="confirm-ok"]').click();
  await page.locator("#confirm").waitFor({ state: "hidden" });
  await waitText("#banners", /The legs must find their home first/, 10000);
  await waitText("#banners", /open the strap and take the foot out/, 1000);
  allowConsoleErrors(before, /409/);
  const after = await deviceState();
  assert(after.state === "idle" && after.homing_needed === true, `after the refusal: ${after.state}, ${after.homing_needed}`);
  await shoot("reset-home-homing-refused");
});

await runAll();
