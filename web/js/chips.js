// The status chips of the header and the Run tab: the robot's state (with a safety stop or the
// start-up latch in words), the strap, the motors and drives, and the link to the robot.
import { $ } from "./ui.js";
import { motorWords, stateWords } from "./words.js";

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
  chip.textContent = (faults.length ? "SAFETY STOP" : startup ? "needs Reset & home" : stateWords(d.state)) +
    (link === "stale" && !d.refusal ? " (delayed)" : "");
  chip.className = `chip ${faults.length || d.refusal ? "chip-fault" : startup ? "chip-notice" : "chip-state"}${link === "stale" ? " chip-delayed" : ""}`;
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

/// The link chip, the LIVE flags and the large angle readout's staleness.
export function renderLinkChips(link) {
  const chip = $("#conn");
  chip.textContent = link === "live" ? "live" : link === "stale" ? "data delayed" : link === "unauthorized" ? "logged out" : "offline";
  chip.className = `chip chip-${link === "live" ? "live" : link === "stale" ? "stale" : "offline"}`;
  for (const f of document.querySelectorAll("[data-live]")) {
    f.textContent = link === "live" ? "LIVE" : "NOT LIVE";
    f.className = `live-flag ${link === "live" ? "live" : "stale"}`;
  }
  $("#angle-now").classList.toggle("stale", link !== "live");
}
