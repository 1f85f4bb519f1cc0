// Forkful's studio page: refusals its Content-Security-Policy makes on purpose.
//
// viser's page starts, as it loads, the WebAssembly sorter it uses for Gaussian splats.
// That module's Emscripten glue builds functions from strings (`Function(...)`), which
// the studio's CSP refuses: its script-src has no 'unsafe-eval'. The studio draws no
// splats, so nothing is lost, but the refusal surfaced as an uncaught EvalError in the
// console. It is caught here and said once, as information. Any other error still shows.
// Loaded first in the page's head, before viser's own script (docs/security.md).
"use strict";
window.addEventListener("unhandledrejection", (event) => {
  if (event.reason instanceof EvalError) {
    event.preventDefault();
    console.info("Forkful studio: viser's splat sorter is off (the page's CSP allows no " +
                 "'unsafe-eval'; the studio draws no Gaussian splats).");
  }
});
