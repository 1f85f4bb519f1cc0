// Forkful's additions to viser's studio page, for screen readers and keyboards.
// viser builds its controls at run time, some without an accessible name (slider thumbs,
// number fields whose <label> points elsewhere, icon-only buttons, its logo). This names
// each from what a sighted user reads beside it, whenever the page changes.
(() => {
  "use strict";
  const rowLabel = (el) => {
    for (let up = el.parentElement, depth = 0; up && depth < 6; up = up.parentElement, depth++) {
      const label = up.querySelector("label");
      if (label && label.textContent.trim()) return label.textContent.trim();
    }
    return "";
  };
  const named = (el) => el.getAttribute("aria-label") || el.getAttribute("aria-labelledby")
    || (el.labels && [...el.labels].some((l) => l.textContent.trim()));
  const iconName = (button) => {
    const svg = button.querySelector("svg[class*='tabler-icon-']");
    const cls = svg ? [...svg.classList].find((c) => c.startsWith("tabler-icon-") && c !== "tabler-icon") : "";
    return cls ? cls.slice("tabler-icon-".length).replace(/-/g, " ") : "";
  };
  function fix() {
    for (const el of document.querySelectorAll("[role=slider], input, select, textarea")) {
      if (named(el) || el.type === "hidden") continue;
      const text = rowLabel(el);
      if (text) el.setAttribute("aria-label", text);
    }
    for (const button of document.querySelectorAll("button")) {
      if (button.textContent.trim() || button.getAttribute("aria-label")) continue;
      const text = button.getAttribute("title")
        || (button.className.includes("CloseButton") ? "Close" : iconName(button)) || "panel control";
      button.setAttribute("aria-label", text);
    }
    for (const img of document.querySelectorAll("img:not([alt])")) {
      img.setAttribute("alt", img.closest("a") ? (img.closest("a").title || "viser") : "");
    }
  }
  let pending = false;
  new MutationObserver(() => {
    if (pending) return;
    pending = true;
    requestAnimationFrame(() => { pending = false; fix(); });
  }).observe(document.documentElement, { childList: true, subtree: true, attributes: true,
    attributeFilter: ["aria-label", "alt"] });
})();
