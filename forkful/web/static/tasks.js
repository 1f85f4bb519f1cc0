// Forkful tablet page, tasks: the feeding and plating runs' status on the list page.
(() => {
  "use strict";
  const { $, api, node, fmt, params } = window.Forkful;
  const nice = (state) => state.replaceAll("_", " ");

  function plating(p) {
    const last = p.log.length ? p.log[p.log.length - 1].note : "";
    const card = node("div", { class: "card" },
      node("div", { class: "title" }, "Caprese plating (UR5)"),
      node("div", { class: "meta" },
        node("span", { class: p.running ? "badge" : "badge done" }, nice(p.state)),
        ` ${p.placed} of ${p.slices} slices placed`, node("br"),
        `${p.skipped.length} skipped · ${p.rotation ? "rotation search" : "as recorded"}`,
        node("br"), last));
    if (p.running || p.placed) {  // the log's length names the frame, so it reloads when it changes
      card.append(node("img", { class: "frame", alt: `wrist camera: ${p.detections.length} slices on the board`,
        src: `api/plating/frame?at=${p.log.length}`, width: "160", height: "120" }));
    }
    return card;
  }

  function feeding(f) {
    return node("div", { class: "card" },
      node("div", { class: "title" }, `Feeding (${f.robot})`),
      node("div", { class: "meta" },
        node("span", { class: f.running ? "badge" : "badge done" }, nice(f.state)),
        ` bite ${f.bite} of ${f.bites}`, node("br"), `${fmt(f.grams_fed)} g fed · ${f.skill}`));
  }

  async function showTasks() {
    const box = $("tasks");
    if (!box || params.get("session") || params.get("skill")) return;
    try {
      const [f, p] = await Promise.all([api("/feeding"), api("/plating")]);
      const cards = [];
      if (f.state !== "idle") cards.push(feeding(f));
      if (p.state !== "idle") cards.push(plating(p));
      box.replaceChildren(...(cards.length ? cards : [node("p", { class: "hint" },
        "Nothing runs. Start feeding or plating from the 3D studio or the API.")]));
    } catch (err) { box.textContent = `Tasks could not be loaded: ${err.message}`; }
  }

  showTasks();
  setInterval(showTasks, 3000);
})();
