// Forkful tablet page, jobs: workspace maps and transfers, with live progress bars.
// The list comes once from GET /api/jobs/events ("jobs"), then every change streams in;
// a finished or failed job is also said once to screen readers.
(() => {
  "use strict";
  const { $, node, fmt, params, live } = window.Forkful;
  const box = $("jobs");
  if (!box || params.get("session") || params.get("skill")) return;
  const jobs = new Map();
  let runner = "in-process", workers = null;

  function title(j) {
    const a = j.args;
    if (j.kind === "workspace-map") return `Workspace map · ${a.robot} · ${fmt(a.resolution * 100)} cm cells`;
    if (j.kind === "transfer") return `Transfer of skill ${a.skill_id} to ${a.robot}`;
    if (j.kind === "ablation") return `Feeding ablation · ${a.food} · ${a.trials} trials of ${a.bites} bites`;
    return `Plating evaluation · ${a.layouts} layouts of ${a.slices} slices${a.rotation ? "" : " · as recorded"}`;
  }

  function card(j) {
    const pct = Math.round(100 * j.progress);
    const bar = node("progress", { max: "100", value: String(pct), "aria-label": `${title(j)}: ${pct}%` });
    const what = j.state === "failed" ? j.error : j.message;
    return node("div", { class: "card job" },
      node("div", { class: "title" }, title(j)),
      node("div", { class: "meta" },
        node("span", { class: j.state === "done" ? "badge done" : j.state === "failed" ? "badge failed" : "badge" },
          j.state), ` job ${j.id} · attempt ${j.attempts || 1}`, node("br"), bar, node("br"), what || ""));
  }

  function draw() {
    const newest = [...jobs.values()].sort((a, b) => b.id - a.id).slice(0, 6);
    const waiting = runner === "queue" && !workers && newest.some((j) => j.state === "queued");
    const notes = waiting ? [node("p", { class: "hint" }, "No worker is running: queued jobs wait for `forkful worker`.")] : [];
    box.replaceChildren(...notes, ...(newest.length ? newest.map(card) : [node("p", { class: "hint" },
      "No jobs yet. Workspace maps and transfers started from the studio or the API show here.")]));
  }

  function said(j) {
    const status = $("jobs-status");
    if (status && (j.state === "done" || j.state === "failed")) {
      status.textContent = `${title(j)}: ${j.state}${j.state === "failed" ? `, ${j.error}` : ""}`;
    }
  }

  const source = new EventSource("/api/jobs/events");
  source.onopen = () => live(true);
  source.onerror = () => live(false);
  source.addEventListener("jobs", (e) => {
    const first = JSON.parse(e.data);
    runner = first.runner; workers = first.workers;
    first.jobs.forEach((j) => jobs.set(j.id, j));
    draw();
  });
  for (const kind of ["queued", "running", "progress", "retrying", "done", "failed"]) {
    source.addEventListener(kind, (e) => {
      const j = JSON.parse(e.data);
      jobs.set(j.id, j);
      draw();
      said(j);
    });
  }
  draw();
})();
