// The viewer's render quality, chosen before viser creates its WebGL context (this script runs
// in the page's head, ahead of viser's module). On a software renderer (SwiftShader, llvmpipe:
// a machine or VM without a usable GPU) multisample antialiasing roughly doubles the cost of
// every frame, and frames are what a click waits for; there it is off. `?antialias=on|off` on
// the console's URL overrides the choice. The outcome is on <html> as data-atconsole-renderer
// and data-atconsole-antialias.
(() => {
  "use strict";
  const SOFTWARE = /swiftshader|llvmpipe|softpipe|software|basic render/i;

  function rendererName() {
    const gl = document.createElement("canvas").getContext("webgl2");
    if (gl === null) return "";
    const info = gl.getExtension("WEBGL_debug_renderer_info");
    const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
    const lose = gl.getExtension("WEBGL_lose_context");
    if (lose) lose.loseContext();
    return name;
  }

  const requested = new URLSearchParams(window.location.search).get("antialias");
  const renderer = rendererName();
  const antialias = requested === "on" || (requested !== "off" && !SOFTWARE.test(renderer));
  document.documentElement.dataset.atconsoleRenderer = renderer;
  document.documentElement.dataset.atconsoleAntialias = antialias ? "on" : "off";
  if (antialias) return;

  const getContext = HTMLCanvasElement.prototype.getContext;
  HTMLCanvasElement.prototype.getContext = function (type, attributes) {
    if (type === "webgl2" || type === "webgl") {
      attributes = Object.assign({}, attributes, { antialias: false });
    }
    return getContext.call(this, type, attributes);
  };
})();
