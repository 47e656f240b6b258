// Unit test of web/js/csv.js under node (ctest web.csv): the tablet's CSV cells are quoted and
// defused for spreadsheets by the rule of the daemon's /audit.csv. Before the shared function,
// History's session CSV wrote `=HYPERLINK(...)` in a pseudonym as a live formula.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { test } from "node:test";

import { csvCell } from "../../web/js/csv.js";

test("a cell that would start a formula starts with a quote instead", () => {
  for (const lead of ["=", "+", "-", "@", "\t", "\r", "\n"]) {
    const value = `${lead}HYPERLINK("http://evil.example","x")`;
    assert.equal(csvCell(value), `"'${value.replaceAll('"', '""')}"`, JSON.stringify(value));
  }
});

test("other cells are only quoted, with their quotes doubled", () => {
  assert.equal(csvCell("P-17"), '"P-17"');
  assert.equal(csvCell('say "hi"'), '"say ""hi"""');
  assert.equal(csvCell("a=1"), '"a=1"');  // not at the start: no formula
  assert.equal(csvCell(" =1"), '" =1"');  // a space is no trimmed control character
  assert.equal(csvCell("line\nbreak"), '"line\nbreak"');  // inside a quoted cell: one cell
  assert.equal(csvCell(""), '""');
  assert.equal(csvCell(null), '""');
  assert.equal(csvCell(-3), `"'-3"`);  // a number given as a value is text here, defused too
});

test("History's session CSV quotes through csvCell, not a rule of its own", () => {
  const history = readFileSync(new URL("../../web/js/history.js", import.meta.url), "utf8");
  assert.match(history, /import \{ csvCell as q \} from "\.\/csv\.js";/);
  assert.doesNotMatch(history, /replaceAll\('"', '""'\)/);
});
