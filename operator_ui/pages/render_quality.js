// The viewer's render quality, chosen before viser creates its WebGL context (this script runs
// in the page's head, ahead of viser's module). On a software renderer (SwiftShader, llvmpipe:
// a machine or VM without a usable GPU) every frame is costly and a click waits for frames, so
// there the viewer draws "fast": without multisample antialiasing (about 40 % of a frame) and at
// viser's lowest adaptive pixel ratio, 0.75 of the display's (about 20 %). Elsewhere it draws
// "full": viser's defaults. `?render=full|fast` on the console's URL overrides the choice. The
// outcome is on <html> as data-atconsole-renderer and data-atconsole-render.
//
// On a software renderer viser also raises a "Software WebGL rendering detected ... Performance
// may be degraded" notification that never closes, in the corner of the E-STOP and the enable
// button. It is hidden here (data-atconsole-software="true" on <html>) and the panel's own note
// (.atconsole-render-note, hidden elsewhere) says it once instead.
(() => {
  "use strict";
  const SOFTWARE = /swiftshader|llvmpipe|softpipe|software|basic render/i;
  const FAST_PIXEL_RATIO = 0.75; // viser's AdaptiveDpr floor, as a fraction of the display's

  function rendererName() {
    const gl = document.createElement("canvas").getContext("webgl2");
    if (gl === null) return "";
    const info = gl.getExtension("WEBGL_debug_renderer_info");
    const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
    const lose = gl.getExtension("WEBGL_lose_context");
    if (lose) lose.loseContext();
    return name;
  }

  function quietSoftwareNotice() {
    const root = document.documentElement;
    root.dataset.atconsoleSoftware = "true";
    const style = document.createElement("style");
    style.textContent =
      'html[data-atconsole-software="true"] .atconsole-render-note[hidden] { display: block !important; }';
    (document.head || root).appendChild(style);
    const NOTICE = "Software WebGL rendering detected";
    const hide = () => {
      for (const title of document.querySelectorAll(".mantine-Notification-title")) {
        if (!title.textContent.includes(NOTICE)) continue;
        const notice = title.closest(".mantine-Notification-root") || title.parentElement;
        if (notice.style.display !== "none") {
          notice.style.display = "none";
          notice.setAttribute("aria-hidden", "true");
          root.dataset.atconsoleSoftwareNoticeHidden = "true";
        }
      }
    };
    new MutationObserver(hide).observe(root, { childList: true, subtree: true });
  }

  const params = new URLSearchParams(window.location.search);
  const requested = params.get("render");
  const renderer = rendererName();
  const fast = requested === "fast" || (requested !== "full" && SOFTWARE.test(renderer));
  document.documentElement.dataset.atconsoleRenderer = renderer;
  document.documentElement.dataset.atconsoleRender = fast ? "fast" : "full";
  if (SOFTWARE.test(renderer)) quietSoftwareNotice();
  if (!fast) return;

  // viser reads a fixed pixel ratio from its URL (its `fixedDpr` setting) when it starts.
  if (!params.has("fixedDpr")) {
    params.set("fixedDpr", String(FAST_PIXEL_RATIO * window.devicePixelRatio));
    window.history.replaceState(window.history.state, "", `${window.location.pathname}?${params}`);
  }
  const getContext = HTMLCanvasElement.prototype.getContext;
  HTMLCanvasElement.prototype.getContext = function (type, attributes) {
    if (type === "webgl2" || type === "webgl") {
      attributes = Object.assign({}, attributes, { antialias: false });
    }
    return getContext.call(this, type, attributes);
  };
})();
