// Unit test of web/js/words.js's num() under node (ctest web.csv): the tablet's numbers. An
// isokinetic result's work of −0.01 J showed as "-0 J" and its power as "-0 W".
import assert from "node:assert/strict";
import { test } from "node:test";

import { num } from "../../web/js/words.js";

test("a value that rounds to zero is 0, never -0", () => {
  assert.equal(num(-0.01), "0");
  assert.equal(num(-0.04), "0");
  assert.equal(num(-0.004, 2), "0");
  assert.equal(num(-0), "0");
});

test("other values keep their sign and lose trailing zeros", () => {
  assert.equal(num(-0.06), "-0.1");
  assert.equal(num(-3.5), "-3.5");
  assert.equal(num(12.0), "12");
  assert.equal(num(1.25, 2), "1.25");
  assert.equal(num(Number.NaN), "—");
});
