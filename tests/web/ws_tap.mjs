// A tap on the tablet's WebSocket for the browser tests (tests/web/active_test.mjs): a busy
// tablet or Wi-Fi delivers the telemetry in bursts or after a gap of seconds, and the tests make
// it so. Installed before the page loads, it wraps every WebSocket the page opens: each message
// goes first to `window.__wsTap.onMessage(msg, arrivalS)` (what a smooth link would have
// delivered, when it arrived), then to the page, unless `holding`, when it waits in `held` until
// `release()` hands them all over at once, in order. Passive until a test holds.

/// The in-page part (a function: playwright serialises it into an init script).
function tapWebSockets() {
  const Native = window.WebSocket;
  const tap = {
    holding: false, held: [], releases: 0, onMessage: null,
    release() {
      const held = tap.held;
      tap.held = [];
      tap.holding = false;
      tap.releases += 1;
      for (const [handler, socket, ev] of held) handler.call(socket, ev);
    },
  };
  window.__wsTap = tap;
  window.WebSocket = class TappedWebSocket extends Native {
    set onmessage(handler) {
      super.onmessage = (ev) => {
        if (tap.onMessage) tap.onMessage(JSON.parse(ev.data), performance.now() / 1000);
        if (tap.holding) tap.held.push([handler, this, ev]);
        else handler.call(this, ev);
      };
    }
    get onmessage() { return super.onmessage; }
  };
}

/// Taps the WebSockets of every page `p` loads from now on.
export const installWsTap = (p) => p.addInitScript(tapWebSockets);
