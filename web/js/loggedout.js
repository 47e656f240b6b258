// The login screen's view of the robot: without a token the server gives only a coarse state
// (GET /device/summary: the state, the latch, the motors and the strap), read every two
// seconds while logged out, so that the header never says "unknown" while the server knows, and
// the e-stop's words there follow what the robot really does. Logged in, app.js's live state
// takes over and this one's banner goes.
import { auth, get } from "./api.js";
import { renderCoarseChips } from "./chips.js";
import { banner, state } from "./ui.js";
import { motorsAfterStopWords } from "./words.js";

let sentAt = 0;

/// Reads the coarse state now (also every two seconds while logged out).
export async function poll() {
  if (auth.token) return;
  try {
    state.coarse = await get("/device/summary");
  } catch {
    state.coarse = null;  // no server: not known
  }
  if (auth.token) return;
  renderCoarseChips(state.coarse);
  if (sentAt) estopSentBanner();
}

/// The banner after an e-stop sent logged out: what the robot does now, as the server says.
function estopSentBanner() {
  const c = state.coarse;
  const now = !c ? "Its state is not known without a connection."
    : c.state === "aborted" || c.latched ? motorsAfterStopWords(c.motors) : "The robot is stopping…";
  banner("info", "estop-sent", "Emergency stop sent", `${now} Log in to reset it.`);
}

/// The e-stop went out from the login screen.
export function estopSentLoggedOut() {
  sentAt = Date.now();
  estopSentBanner();
  poll();
}

/// Logged in: the live state replaces the coarse one, and the logged-out banner goes.
export function leaveLoggedOut() {
  sentAt = 0;
  state.coarse = null;
  document.getElementById("banner-info-estop-sent")?.remove();
}

export function startLoggedOutPoll() {
  poll();
  setInterval(poll, 2000);
}
