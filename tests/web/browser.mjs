// Debian's chromium through playwright-core with a fresh profile, as every browser test starts
// it: harness.mjs (the tablet against an ankled) and clinic_view_test.mjs (the records host).
import { mkdirSync } from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

export const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
export const SHOTS = process.env.SCREENSHOT_DIR || path.join(root, "build/screenshots");
export const CHROMIUM = process.env.CHROMIUM || "/usr/bin/chromium";
mkdirSync(SHOTS, { recursive: true });

/// launchPersistentContext is how Playwright takes --user-data-dir (`profileDir`, fresh).
export function launchContext(profileDir) {
  return chromium.launchPersistentContext(profileDir, {
    executablePath: CHROMIUM,
    headless: true,
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
      "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"],
    viewport: { width: 1280, height: 800 },
    // A fixed locale, so that the tests know the tablet's date format (DATE_RE).
    locale: "en-GB",
    acceptDownloads: true,
  });
}
