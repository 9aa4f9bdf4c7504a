// The console's status strip under the safety bar (pages/safety_bar.js): who holds control,
// the latch, the teleoperation state and why it holds, the locked target and the loop's
// latency, as the console says for this browser (operator_ui/status_strip.py puts the line on
// an empty element of this console's own panel, [data-atconsole-strip]). It sits below the
// bar, never over it, takes no pointer events, and moves viser's notifications below itself.
(() => {
  "use strict";
  const POLL_MS = 200;
  const GAP_PX = 6;

  const style = document.createElement("style");
  style.textContent = `
    #atconsole-strip { position: fixed; left: 12px; top: 66px; z-index: 2147483000;
      max-width: min(760px, calc(100vw - 24px - 22em)); box-sizing: border-box;
      background: rgba(255,255,255,.92); color: #222; border-radius: 4px; padding: 3px 8px;
      font: 400 12px/1.4 system-ui, sans-serif; pointer-events: none; }
    #atconsole-strip[data-alert="true"] { background: #ffebee; color: #8e2424; font-weight: 600; }
    #atconsole-strip:empty { display: none; }
    #atconsole-strip span { white-space: nowrap; }
    .mantine-Notifications-root { top: var(--atconsole-overlay-bottom, 1em) !important; }`;
  document.head.appendChild(style);

  const strip = document.createElement("div");
  strip.id = "atconsole-strip";
  strip.setAttribute("role", "status");
  document.body.appendChild(strip);

  // One span per field ("Control: ...", "Latch: ..."), so a line breaks between fields only.
  function show(text) {
    const parts = [];
    text.split(" · ").forEach((field, i) => {
      if (i) parts.push(" · ");
      const span = document.createElement("span");
      span.textContent = field;
      parts.push(span);
    });
    strip.replaceChildren(...parts);
  }

  function update() {
    const sources = document.querySelectorAll("[data-atconsole-strip]");
    const source = sources.length ? sources[sources.length - 1] : null;
    const text = source ? source.getAttribute("data-atconsole-strip") : "";
    if (strip.textContent !== text) show(text);
    strip.dataset.alert = String(Boolean(source && source.hasAttribute("data-atconsole-strip-alert")));
    const bar = document.getElementById("atconsole-safety");
    const top = (bar ? bar.getBoundingClientRect().bottom : 0) + GAP_PX;
    if (strip.style.top !== `${top}px`) strip.style.top = `${top}px`;
    const bottom = text ? strip.getBoundingClientRect().bottom + GAP_PX : top;
    document.documentElement.style.setProperty("--atconsole-overlay-bottom", `${bottom}px`);
  }
  setInterval(update, POLL_MS);
  update();
})();
