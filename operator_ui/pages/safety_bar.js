// The console's safety bar: E-STOP and the hold-to-run enable switch, pinned over the 3D view.
// It acts as this browser's console: the viser panel carries its credential in
// [data-atconsole-control] (its name, for display, in [data-atconsole-client]).
//
// Hold-to-run: a hold starts with a pointer press on the button or Space while it has focus,
// and ends on every way a hold can end: a key or pointer going up (or cancelled) anywhere, the
// focus moving to another control, the window losing focus, the tab hidden, the page left, a
// renewal not answered in time or refused (a lost connection, the lease, the latch). The
// button says "enabled" only while the console's own answer says motion is enabled.
(() => {
  "use strict";
  const RENEW_MS = 150; // the server holds the deadman for LEASE_S per renewal
  const LEASE_S = 1.0; // long enough for a renewal's round trip on a loaded machine
  const ANSWER_MS = LEASE_S * 1000; // a renewal unanswered this long ends the hold
  const LATCH_POLL_MS = 500;

  const style = document.createElement("style");
  style.textContent = `
    #atconsole-safety { position: fixed; left: 12px; top: 12px; z-index: 2147483000;
      display: flex; gap: 8px; align-items: center; font: 600 14px system-ui, sans-serif; }
    #atconsole-safety button { border: 0; border-radius: 6px; cursor: pointer; font: inherit;
      padding: 0 16px; height: 48px; touch-action: none; user-select: none; }
    #atconsole-estop { background: #c62828; color: #fff; font-size: 18px; min-width: 120px;
      box-shadow: 0 0 0 3px #ffeb3b; }
    #atconsole-enable { background: #455a64; color: #fff; min-width: 170px; }
    #atconsole-enable[data-state="held"] { background: #2e7d32; }
    #atconsole-enable[data-state="refused"] { background: #6d4c41; }
    #atconsole-enable[data-state="latched"] { background: #8e2424; }
    #atconsole-safety-msg { background: rgba(255,255,255,.9); color: #222; border-radius: 4px;
      padding: 4px 8px; max-width: 360px; font-weight: 400; }
    #atconsole-safety-msg:empty { display: none; }`;
  document.head.appendChild(style);

  const bar = document.createElement("div");
  bar.id = "atconsole-safety";
  bar.innerHTML = `<button id="atconsole-estop" type="button">E-STOP</button>
    <button id="atconsole-enable" type="button" data-state="released">Hold to enable motion</button>
    <span id="atconsole-safety-msg" role="status"></span>`;
  document.body.appendChild(bar);
  const estop = bar.querySelector("#atconsole-estop");
  const enable = bar.querySelector("#atconsole-enable");
  const message = bar.querySelector("#atconsole-safety-msg");

  function attribute(name) {
    const tags = document.querySelectorAll(`[${name}]`);
    return tags.length ? tags[tags.length - 1].getAttribute(name) : null;
  }

  // Resolves to {ok, body, error}; a network failure or no answer in `timeoutMs` is an error.
  async function call(method, path, body, { keepalive = false, timeoutMs = 0 } = {}) {
    const headers = { "Content-Type": "application/json" };
    const credential = attribute("data-atconsole-control");
    if (credential) headers["X-Atconsole-Control"] = credential;
    const name = attribute("data-atconsole-client");
    if (name) headers["X-Atconsole-Client"] = name;
    const abort = new AbortController();
    const timer = timeoutMs ? setTimeout(() => abort.abort(), timeoutMs) : null;
    try {
      const response = await fetch(path, {
        method, headers, credentials: "same-origin", keepalive, signal: abort.signal,
        body: body === undefined ? undefined : JSON.stringify(body),
      });
      let data = null;
      try { data = await response.json(); } catch { data = null; }
      if (response.ok) return { ok: true, body: data, error: null };
      return { ok: false, body: data, error: (data && data.detail) || response.statusText };
    } catch (e) {
      const timedOut = e && e.name === "AbortError";
      return { ok: false, body: null, error: null, lost: !timedOut, timedOut };
    } finally {
      if (timer !== null) clearTimeout(timer);
    }
  }
  const post = (path, body, options) => call("POST", path, body, options);

  // --- E-STOP ------------------------------------------------------------------------------
  let latchText = ""; // what the bar last said about the latch (cleared when it is released)
  function sayAboutLatch(text) { latchText = text; message.textContent = text; }
  function showLatch(text) {
    if (message.textContent === latchText || !message.textContent) message.textContent = text;
    latchText = text;
  }
  function pressEstop(event) {
    event.preventDefault();
    release("E-STOP pressed");
    post("/api/teleop/estop", {}, { keepalive: true }).then((answer) => {
      sayAboutLatch(answer.ok ? "E-STOP pressed: re-arm in the Teleoperation panel."
        : `E-STOP not confirmed: ${answer.error || "the console did not answer"}`);
      pollLatch();
    });
  }
  estop.addEventListener("pointerdown", pressEstop);
  estop.addEventListener("keydown", (e) => { if (e.key === "Enter" || e.key === " ") pressEstop(e); });

  // The latch as the console stores it: shown while engaged (and a failure to store it),
  // cleared once re-armed.
  let latched = false;
  async function pollLatch() {
    const answer = await call("GET", "/api/control/latch", undefined, { timeoutMs: 3000 });
    if (!answer.ok || !answer.body) return;
    const state = answer.body;
    latched = Boolean(state.engaged);
    let text = "";
    if (state.estop) text = "E-STOP latched: re-arm in the Teleoperation panel.";
    else if (state.fault) text = `Fault latched: ${state.fault}`;
    if (state.persist_error) text = `${text} Latch NOT stored: ${state.persist_error}`.trim();
    showLatch(text);
    if (latched && enable.dataset.state === "held") {
      release(text); // the console latched while this hold lasted
    } else if (latched && timer === null) {
      setState("latched");
    } else if (!latched && enable.dataset.state === "latched") {
      setState("released");
    }
  }
  setInterval(pollLatch, LATCH_POLL_MS);
  pollLatch();

  // --- hold-to-run -------------------------------------------------------------------------
  let timer = null; // the renewal interval while a hold lasts
  let holdId = 0; // counts holds: an answer for an ended hold is ignored
  function setState(state, text) {
    enable.dataset.state = state;
    enable.textContent = state === "held" ? "Motion enabled (holding)"
      : state === "latched" ? "Latched: motion disabled" : "Hold to enable motion";
    if (text !== undefined) message.textContent = text;
  }
  let inFlight = false;
  async function renew() {
    if (inFlight) return; // one renewal at a time; the lease covers the gaps
    const id = holdId;
    inFlight = true;
    const answer = await post("/api/teleop/deadman", { held: true, lease_s: LEASE_S },
      { timeoutMs: ANSWER_MS });
    inFlight = false;
    if (timer === null || id !== holdId) return; // released while the request was on its way
    if (answer.lost) { release("Enable released: the connection to the console was lost."); return; }
    if (answer.timedOut) {
      // Not confirmed within a lease: the console has let go by itself; never show it held.
      // Still held by the operator: the next answer that says enabled shows it again.
      if (enable.dataset.state === "held") setState("released");
      message.textContent = "The console did not answer: motion not confirmed.";
      return;
    }
    if (!answer.ok) {
      stopTimer();
      post("/api/teleop/deadman", { held: false });
      if (latched || /latched/.test(answer.error)) {
        setState("latched");
        sayAboutLatch(answer.error);
      } else {
        setState("refused", answer.error);
      }
      return;
    }
    if (answer.body && answer.body.motion_enabled) {
      if (enable.dataset.state !== "held") setState("held", "");
      else if (message.textContent.startsWith("The console did not answer")) message.textContent = "";
    } else if (enable.dataset.state === "held") {
      setState("released"); // the console says motion is not enabled: never show it held
    }
  }
  function stopTimer() { if (timer !== null) { clearInterval(timer); timer = null; } }
  let heldBy = null; // "pointer" or "key"
  function hold(event, by) {
    event.preventDefault();
    if (timer !== null) return;
    holdId += 1;
    heldBy = by;
    if (event.pointerId !== undefined) {
      try { enable.setPointerCapture(event.pointerId); } catch { /* pointer already gone */ }
    }
    timer = setInterval(renew, RENEW_MS);
    renew();
  }
  function release(reason) {
    const wasHolding = timer !== null || enable.dataset.state === "held";
    stopTimer();
    holdId += 1;
    inFlight = false;
    enable.dataset.releasedBy = typeof reason === "string" ? reason : "page hidden";
    if (wasHolding) {
      post("/api/teleop/deadman", { held: false }, { keepalive: true });
      setState(latched ? "latched" : "released", typeof reason === "string" ? reason : "");
    }
  }
  const holding = () => timer !== null;
  enable.addEventListener("pointerdown", (e) => { if (e.button === 0) hold(e, "pointer"); });
  enable.addEventListener("keydown", (e) => {
    if (e.key === " " && !e.repeat) hold(e, "key");
    else if (e.key === " ") e.preventDefault();
  });
  // Ends of a hold, wherever they happen (capture: nothing on the page can swallow them).
  window.addEventListener("keyup", (e) => {
    if (holding() && e.key === " ") release("Enable released.");
  }, true);
  window.addEventListener("keydown", (e) => {
    if (holding() && e.target !== enable) release("Enable released: another key went down.");
  }, true);
  for (const type of ["pointerup", "pointercancel"]) {
    window.addEventListener(type, () => { if (holding()) release("Enable released."); }, true);
  }
  enable.addEventListener("lostpointercapture", () => {
    if (holding() && heldBy === "pointer") release("Enable released.");
  });
  window.addEventListener("pointerdown", (e) => {
    if (holding() && e.target !== enable) release("Enable released: another control was used.");
  }, true);
  enable.addEventListener("blur", () => {
    if (holding()) release("Enable released: the focus moved away.");
  });
  document.addEventListener("focusin", (e) => {
    if (holding() && e.target !== enable) release("Enable released: the focus moved away.");
  }, true);
  window.addEventListener("blur", () => release("Enable released: the window lost focus."));
  document.addEventListener("visibilitychange", () => {
    if (document.visibilityState !== "visible") release("Enable released: the tab was hidden.");
  });
  window.addEventListener("pagehide", () => release());
  window.addEventListener("offline", () => release("Enable released: the connection was lost."));
})();
