// The status chips of the header and the Run tab: the robot's state (with a safety stop or the
// start-up latch in words), the strap, the motors and drives, and the link to the robot.
import { $, state } from "./ui.js";
import { deviceStateWords, motorWords, stateWords } from "./words.js";

/// `d`: the device snapshot, or null when its state is not known (no link, logged out).
export function renderDeviceChips(d, link) {
  const chip = $("#device-state"), strap = $("#strap");
  if (!d) {
    chip.textContent = "robot state unknown";
    chip.className = "chip chip-unknown";
    strap.textContent = "strap —";
    strap.className = "chip chip-unknown";
    return;
  }
  const faults = (d.faults || []).filter((f) => f !== "restart");
  const startup = d.latched && faults.length === 0;
  chip.textContent = (faults.length ? "SAFETY STOP" : startup ? "needs Reset & home" : deviceStateWords(d, state.run)) +
    (link === "stale" && !d.refusal ? " (delayed)" : "");
  // A refused device sends no telemetry: its state is not "delayed", it is final until a restart.
  chip.className = `chip ${faults.length || d.refusal ? "chip-fault" : startup ? "chip-notice" : "chip-state"}${link === "stale" && !d.refusal ? " chip-delayed" : ""}`;
  chip.dataset.state = d.state;
  if (d.io_known === false) { strap.textContent = "strap: not read yet"; strap.className = "chip chip-unknown"; }
  else if (d.strap_closed) { strap.textContent = "strap closed"; strap.className = "chip chip-ok"; }
  else { strap.textContent = "strap OPEN"; strap.className = "chip chip-fault"; }
  if (d.drives) {
    const ul = $("#drives");
    ul.replaceChildren();
    for (const dr of d.drives) {
      const li = document.createElement("li");
      li.textContent = `drive ${dr.node}: ${dr.state.replaceAll("_", " ")}`;
      ul.appendChild(li);
    }
    const words = d.drives.map((dr) => motorWords(dr.state));
    $("#motors").textContent = words.every((w) => w === "on") ? "Motors: on"
      : words.every((w) => w === "off") ? "Motors: off"
        : `Motors: ${words.map((w, i) => `${i + 1} ${w}`).join(", ")}`;
  }
}

/// Logged out: the coarse state GET /health gives without a token (null: not known).
export function renderCoarseChips(c) {
  const chip = $("#device-state"), strap = $("#strap");
  if (!c) {
    chip.textContent = "robot state not known (no connection)";
    chip.className = "chip chip-unknown";
    return;
  }
  const stop = c.state === "aborted" || (c.latched && c.state !== "idle");
  chip.textContent = c.state === "refused" ? "ROBOT REFUSED" : stop ? "SAFETY STOP" : c.latched ? "needs Reset & home" : stateWords(c.state);
  chip.className = `chip ${stop || c.state === "refused" ? "chip-fault" : c.latched ? "chip-notice" : "chip-state"}`;
  chip.dataset.state = c.state;
  if (c.strap_closed === undefined) { strap.textContent = "strap —"; strap.className = "chip chip-unknown"; }
  else if (c.strap_closed) { strap.textContent = "strap closed"; strap.className = "chip chip-ok"; }
  else { strap.textContent = "strap OPEN"; strap.className = "chip chip-fault"; }
}

/// The link chip, the LIVE flags and the large angle readout's staleness. `refused`: the device
/// was refused at boot, so the server answers but no readings will ever come ("delayed" would
/// promise them).
export function renderLinkChips(link, refused = false) {
  const chip = $("#conn");
  if (link === "stale" && refused) {
    chip.textContent = "no readings";
    chip.className = "chip chip-unknown";
  } else {
    chip.textContent = link === "live" ? "live" : link === "stale" ? "data delayed" : link === "unauthorized" ? "logged out" : "offline";
    chip.className = `chip chip-${link === "live" ? "live" : link === "stale" ? "stale" : "offline"}`;
  }
  for (const f of document.querySelectorAll("[data-live]")) {
    f.textContent = link === "live" ? "LIVE" : "NOT LIVE";
    f.className = `live-flag ${link === "live" ? "live" : "stale"}`;
  }
  $("#angle-now").classList.toggle("stale", link !== "live");
}
