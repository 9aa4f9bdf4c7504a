// The console's safety bar: E-STOP and the hold-to-run enable switch, pinned over the 3D view.
// It acts as this browser's console: the viser panel carries the name in [data-atconsole-client].
(() => {
  "use strict";
  const RENEW_MS = 150; // the server holds the deadman for LEASE_S per renewal
  const LEASE_S = 1.0; // long enough for a renewal's round trip on a loaded machine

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

  function clientName() {
    const tag = document.querySelector("[data-atconsole-client]");
    return tag ? tag.getAttribute("data-atconsole-client") : null;
  }

  async function post(path, body, keepalive = false) {
    const headers = { "Content-Type": "application/json" };
    const name = clientName();
    if (name) headers["X-Atconsole-Client"] = name;
    const response = await fetch(path, {
      method: "POST", headers, body: JSON.stringify(body), credentials: "same-origin", keepalive,
    });
    if (response.ok) return null;
    try { return (await response.json()).detail || response.statusText; }
    catch { return response.statusText; }
  }

  function pressEstop(event) {
    event.preventDefault();
    release("E-STOP pressed");
    post("/api/teleop/estop", {}, true).then((error) => { message.textContent = error
      ? `E-STOP not confirmed: ${error}` : "E-STOP pressed: re-arm in the Teleoperation panel."; });
  }
  estop.addEventListener("pointerdown", pressEstop);
  estop.addEventListener("keydown", (e) => { if (e.key === "Enter" || e.key === " ") pressEstop(e); });

  let timer = null;
  function setState(state, text) {
    enable.dataset.state = state;
    enable.textContent = state === "held" ? "Motion enabled (holding)" : "Hold to enable motion";
    if (text !== undefined) message.textContent = text;
  }
  async function renew() {
    const error = await post("/api/teleop/deadman", { held: true, lease_s: LEASE_S });
    if (timer === null) return; // released while the request was on its way
    if (error) { stopTimer(); setState("refused", error); post("/api/teleop/deadman", { held: false }); }
    else if (enable.dataset.state !== "held") setState("held", "");
  }
  function stopTimer() { if (timer !== null) { clearInterval(timer); timer = null; } }
  function hold(event) {
    event.preventDefault();
    if (timer !== null) return;
    if (event.pointerId !== undefined) enable.setPointerCapture(event.pointerId);
    timer = setInterval(renew, RENEW_MS);
    renew();
  }
  function release(reason) {
    const wasHolding = timer !== null || enable.dataset.state === "held";
    stopTimer();
    if (wasHolding) {
      post("/api/teleop/deadman", { held: false }, true);
      setState("released", typeof reason === "string" ? reason : "");
    }
  }
  enable.addEventListener("pointerdown", hold);
  for (const type of ["pointerup", "pointercancel", "lostpointercapture"]) {
    enable.addEventListener(type, () => release("Enable released."));
  }
  enable.addEventListener("keydown", (e) => { if (e.key === " " && !e.repeat) hold(e); });
  enable.addEventListener("keyup", (e) => { if (e.key === " ") release("Enable released."); });
  window.addEventListener("blur", () => release("Enable released: the window lost focus."));
  document.addEventListener("visibilitychange", () => {
    if (document.visibilityState !== "visible") release("Enable released: the tab was hidden.");
  });
  window.addEventListener("pagehide", () => release());
})();
