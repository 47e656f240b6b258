// Helpers shared by the node-canopen peers and their tests: a free udp: bus, a seeded random
// source, timing.
'use strict';

const dgram = require('node:dgram');

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

/** A base port whose 8 ports (the whole bus, PORT .. PORT+7) are free on 127.0.0.1. */
async function freeUdpBus() {
  for (let attempt = 0; attempt < 100; ++attempt) {
    const base = 20000 + 8 * Math.floor(Math.random() * 5000);
    const sockets = [];
    let ok = true;
    for (let p = base; p < base + 8 && ok; ++p) {
      const s = dgram.createSocket('udp4');
      sockets.push(s);
      ok = await new Promise((resolve) => {
        s.once('error', () => resolve(false));
        s.bind({ address: '127.0.0.1', port: p, exclusive: true }, () => resolve(true));
      });
    }
    await Promise.all(sockets.map((s) => new Promise((resolve) => {
      try {
        s.close(resolve);
      } catch {
        resolve();
      }
    })));
    if (ok) return base;
  }
  throw new Error('no free UDP port range');
}

/** mulberry32: a small seeded generator of numbers in [0, 1). */
function makeRandom(seed) {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

/** Resolves with the first value of `probe()` that is not undefined, or rejects after `ms`. */
async function waitFor(probe, ms, what) {
  const deadline = Date.now() + ms;
  for (;;) {
    const v = probe();
    if (v !== undefined) return v;
    if (Date.now() > deadline) throw new Error(`timed out after ${ms} ms waiting for ${what}`);
    await sleep(2);
  }
}

module.exports = { sleep, freeUdpBus, makeRandom, waitFor };
