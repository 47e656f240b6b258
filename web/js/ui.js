// Small shared pieces of the views: the shared state, element look-up, table rows, the
// banners (alarms pinned in view while they last; notices the therapist may dismiss) and a
// touch-sized confirmation dialog.

export const $ = (sel) => document.querySelector(sel);

/// What every view reads. `patient` is what the therapist browses; `run` is the session the
/// device runs (or ran last on this tablet): the Run tab shows only `run`.
export const state = {
  limits: null,        // GET /device/limits
  patients: [], patient: null, lastSession: new Map(),
  run: null,           // {id, patient, plan, state, durationS, startedLoopT, cycle, planT, startedBy}
  device: null, link: "offline", controlling: false,
};

/// A table row of text cells.
export function tableRow(values) {
  const tr = document.createElement("tr");
  for (const v of values) {
    const td = document.createElement("td");
    if (v instanceof Node) td.appendChild(v); else td.textContent = v;
    tr.appendChild(td);
  }
  return tr;
}

/// Options 0..10 and "—" (not asked) for a pain rating.
export function fillPain(select) {
  select.replaceChildren(new Option("—", ""));
  for (let i = 0; i <= 10; i++) select.appendChild(new Option(String(i), String(i)));
}

/// A banner. kind "alarm" (red) and "notice" (calm) stay until cleared by their cause;
/// "link" (the connection) too; "info" may be dismissed. `key` identifies it: a second call
/// with the same key updates the text instead of stacking.
export function banner(kind, key, title, text, action) {
  const id = `banner-${kind}-${key}`;
  let div = document.getElementById(id);
  if (!div) {
    div = document.createElement("div");
    div.id = id;
    div.className = `banner banner-${kind}`;
    div.dataset.kind = kind;
    div.dataset.key = key;
    div.dataset.testid = "safety-banner";
    div.setAttribute("role", kind === "alarm" ? "alert" : "status");
    const body = document.createElement("div");
    body.append(document.createElement("strong"), document.createElement("span"));
    div.appendChild(body);
    if (kind === "info") {
      const b = document.createElement("button");
      b.className = "btn"; b.textContent = "Dismiss"; b.dataset.testid = "banner-dismiss";
      b.addEventListener("click", () => div.remove());
      div.appendChild(b);
    }
    // Alarms first: the most urgent line is the one nearest the bar.
    const order = { alarm: 0, notice: 1, link: 2, info: 3 };
    const after = [...$("#banners").children].find((c) => order[c.dataset.kind] > order[kind]);
    $("#banners").insertBefore(div, after || null);
  }
  div.querySelector("strong").textContent = title;
  div.querySelector("span").textContent = text;
  const old = div.querySelector("[data-action]");
  if (action && !old) {
    const b = document.createElement("button");
    b.className = "btn btn-primary"; b.dataset.action = "1"; b.textContent = action.label;
    b.dataset.testid = action.testid || "banner-action";
    b.addEventListener("click", action.onClick);
    div.appendChild(b);
  } else if (!action && old) {
    old.remove();
  }
  return div;
}

export function clearBanners(kind, keep = () => false) {
  for (const b of [...$("#banners").children])
    if ((!kind || b.dataset.kind === kind) && !keep(b.dataset.key)) b.remove();
}

/// Asks before something that moves the foot or pauses a session. Resolves true on OK.
export function confirmDialog(title, text, okLabel) {
  const d = $("#confirm");
  $("#confirm-title").textContent = title;
  $("#confirm-text").textContent = text;
  $("#confirm-ok").textContent = okLabel;
  return new Promise((resolve) => {
    d.addEventListener("close", () => resolve(d.returnValue === "ok"), { once: true });
    d.returnValue = "";
    d.showModal();
  });
}

/// The "Details" toggle: engineering detail (drive states, SPARC, jerk) shown or hidden, kept
/// per browser.
export function initDetailsToggle() {
  const on = () => localStorage.getItem("ankle.details") === "1";
  const apply = () => {
    document.body.classList.toggle("details", on());
    $("#details-toggle").setAttribute("aria-pressed", String(on()));
  };
  $("#details-toggle").addEventListener("click", () => {
    localStorage.setItem("ankle.details", on() ? "0" : "1");
    apply();
  });
  apply();
}
