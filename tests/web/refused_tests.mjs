// The browser test of a robot refused at boot (registered by ui_test.mjs, last): ankle-sim with
// drive 2 missing on a UDP bus of its own, and an ankled of its own on it; the tablet names the
// node and why in a red alarm, says the robot is refused and promises no delayed readings.
import { spawn } from "node:child_process";
import { mkdtempSync, writeFileSync } from "node:fs";
import os from "node:os";
import path from "node:path";

import { addUsers, assert, context, Daemon, freePort, PASSWORD, root, shoot, test, waitText, watch } from "./harness.mjs";

export function refusedTests() {
  test("a robot refused at boot: a red alarm names the node and why, the state says refused, no false delay", async () => {
    // ankle-sim with drive 2 missing, on a UDP bus of its own; an ankled of its own on it.
    const base = 20000 + 8 * Math.floor(Math.random() * 5000);
    const uri = `udp:127.0.0.1:${base}`;
    const dir = mkdtempSync(path.join(os.tmpdir(), "ankle-ui-refused-"));
    addUsers(dir);
    const cfg = path.join(dir, "ankled.toml");
    writeFileSync(cfg, `[device]\ncan = "${uri}"\n[dds]\nenabled = false\n`);
    const sim = spawn(path.join(root, "build/bin/ankle-sim"), ["--bus", uri, "--omit-node", "2"], { stdio: "ignore" });
    const refused = new Daemon(dir, await freePort(), ["--config", cfg], { simulate: false, health: 503 });
    const p = watch(await context.newPage());
    try {
      await new Promise((r) => setTimeout(r, 200));  // the simulator binds its slot
      await refused.start();
      await p.goto(`http://127.0.0.1:${refused.port}/`);
      await p.locator("#login-user").fill("therapist");
      await p.locator("#login-pass").fill(PASSWORD);
      await p.locator("#login-form button[type=submit]").click();
      await p.locator("#app-view").waitFor({ state: "visible" });
      const alarm = p.locator('#banners [data-key="refused"]');
      await alarm.waitFor();
      const words = await alarm.innerText();
      assert(/did not start: node 2 was refused/.test(words) && /no boot-up/.test(words) && /Nothing can move/.test(words), words);
      await waitText("#device-state", /ROBOT REFUSED/, 10000, p);
      await p.waitForTimeout(1500);  // past the link's staleness: no telemetry comes from a refused device
      assert(await p.locator('#banners [data-key="stale"]').count() === 0, "a refused device reported as delayed data");
      const conn = await p.locator("#conn").textContent();
      assert(conn === "no readings", `the link chip of a refused device says "${conn}"`);
      await shoot("refused", p);
    } finally {
      await p.close();
      await refused.stop();
      sim.kill("SIGTERM");
    }
  });
}
