// The viewer's render quality, chosen before viser creates its WebGL context (this script runs
// in the page's head, ahead of viser's module). On a software renderer (SwiftShader, llvmpipe:
// a machine or VM without a usable GPU) every frame is costly and a click waits for frames, so
// there the viewer draws "fast": without multisample antialiasing (about 40 % of a frame) and at
// viser's lowest adaptive pixel ratio, 0.75 of the display's (about 20 %). Elsewhere it draws
// "full": viser's defaults. `?render=full|fast` on the console's URL overrides the choice. The
// outcome is on <html> as data-atconsole-renderer and data-atconsole-render.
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

  const params = new URLSearchParams(window.location.search);
  const requested = params.get("render");
  const renderer = rendererName();
  const fast = requested === "fast" || (requested !== "full" && SOFTWARE.test(renderer));
  document.documentElement.dataset.atconsoleRenderer = renderer;
  document.documentElement.dataset.atconsoleRender = fast ? "fast" : "full";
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
