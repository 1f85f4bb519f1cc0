// Forkful tablet page, skills: the list, a skill's versions, and "Use this motion".
(() => {
  "use strict";
  const { $, api, node, fmt, token, params } = window.Forkful;
  const when = (iso) => new Date(iso).toLocaleString([], { dateStyle: "medium", timeStyle: "short" });
  const origin = (v) => v.origin === "proposal" ? `session ${v.session_id}, proposal ${v.proposal + 1} (δ = ${fmt(v.delta)})`
    : v.origin === "demonstration" ? `demonstration ${v.demonstration_id}`
      : v.origin === "transfer" ? "moved from another robot" : "built-in sample";

  // ---------- the skills on the list page ----------
  async function showSkills() {
    const box = $("skills");
    try {
      const skills = await api("/skills");
      box.replaceChildren(...skills.map((k) => node("a", { class: "card", href: `?skill=${encodeURIComponent(k.id)}` },
        node("div", { class: "title" }, k.name),
        node("div", { class: "meta" }, node("span", { class: "badge done" }, `version ${k.current_version}`),
          ` ${k.robot}`, node("br"), `of ${k.versions.length} · ${origin(k.current)}`, node("br"),
          `roughness ${fmt(k.current.roughness)}`))));
    } catch (err) { box.textContent = `Skills could not be loaded: ${err.message}`; }
  }

  // ---------- one skill: its versions ----------
  async function showSkill(id) {
    $("skill-view").hidden = false;
    let skill;
    try { skill = await api(`/skills/${encodeURIComponent(id)}`); } catch (err) {
      $("k-message").textContent = err.message; return;
    }
    $("crumb").textContent = `${skill.robot} · skill ${skill.id}`;
    document.title = `Forkful · ${skill.name}`;
    $("k-name").textContent = skill.name;
    $("k-robot").textContent = skill.robot;
    $("k-current").textContent = `version ${skill.current_version} of ${skill.versions.length}`;
    $("k-rough").textContent = fmt(skill.current.roughness);
    $("k-frame").textContent = skill.frame.slice(0, 3).map((v) => fmt(v, 3)).join(", ");
    $("k-versions").tBodies[0].replaceChildren(...skill.versions.slice().reverse().map((v) => {
      const action = v.current ? node("span", { class: "badge" }, "in use")
        : node("button", { class: "use-button small", "data-version": String(v.number),
          "aria-label": `Use version ${v.number} again` }, "Use again");
      return node("tr", { class: v.current ? "current" : "" },
        node("th", { scope: "row" }, String(v.number)), node("td", {}, origin(v)),
        node("td", {}, fmt(v.roughness)), node("td", {}, v.origin === "proposal" ? `${fmt(100 * v.saved, 3)} %` : "–"),
        node("td", {}, v.safety === "safe" ? "passed" : v.safety === "unsafe" ? `failed: ${v.safety_reason}` : "not checked"),
        node("td", {}, when(v.created_at)), node("td", {}, action));
    }));
    for (const button of $("k-versions").querySelectorAll("button[data-version]")) {
      button.addEventListener("click", () => useVersion(skill, Number(button.dataset.version)));
    }
    $("k-log").replaceChildren(...skill.log.slice().reverse().map((e) => node("li", {},
      `${when(e.at)}: ${e.action === "create" ? "made, version 1" : e.action === "promote"
        ? `version ${e.to} promoted${e.session ? ` from session ${e.session}` : ""}`
        : `back from version ${e.from} to ${e.to}`}`)));
  }

  async function useVersion(skill, number) {
    if (!token()) { $("k-message").textContent = "Choosing a version needs an admin token."; return; }
    if (!window.confirm(`The robot will use version ${number} of “${skill.name}” from now on. Go?`)) return;
    try {
      await api(`/skills/${skill.id}/rollback`, { method: "POST", body: JSON.stringify({ version: number }) });
      $("k-message").textContent = `Version ${number} is in use now.`;
      await showSkill(skill.id);
    } catch (err) { $("k-message").textContent = `Not changed: ${err.message}`; }
  }

  // ---------- a session: "Use this motion" ----------
  let shownFor = null;
  async function onSession(s) {
    const box = $("use-box");
    box.hidden = s.best_proposal_id === null;
    if (box.hidden) return;
    const ratio = s.demo_roughness / s.best_roughness;
    $("use-text").textContent = `Best success: proposal ${s.best_proposal_id + 1}. Roughness ` +
      `${fmt(s.demo_roughness)} → ${fmt(s.best_roughness)} (${fmt(ratio, 3)}× smoother than the demonstration).`;
    const key = `${s.id}:${s.best_proposal_id}:${s.skill_id}`;
    if (shownFor === key) return;
    shownFor = key;
    $("use-name-label").hidden = s.skill_id !== null;
    $("btn-use").disabled = !token();
    $("use-message").textContent = token() ? "" : "Using a motion needs an admin token.";
    if (s.skill_id !== null) {
      const skill = await api(`/skills/${s.skill_id}`).catch(() => null);
      if (!skill) return;
      const inUse = skill.current.session_id === s.id && skill.current.proposal === s.best_proposal_id;
      $("btn-use").textContent = inUse ? "In use" : `Use for “${skill.name}”`;
      $("btn-use").disabled = inUse || !token();
      $("use-message").replaceChildren(inUse ? `“${skill.name}” uses it: version ${skill.current_version}. ` : "",
        node("a", { href: `?skill=${encodeURIComponent(skill.id)}` }, "See its versions"));
    }
  }

  async function useMotion() {
    const s = await api(`/sessions/${encodeURIComponent(params.get("session"))}`);
    const body = s.skill_id !== null ? {} : { skill_name: $("use-name").value.trim() };
    if (s.skill_id === null && !body.skill_name) { $("use-message").textContent = "Give the skill a name."; return; }
    $("btn-use").disabled = true;
    try {
      const skill = await api(`/sessions/${s.id}/promote`, { method: "POST", body: JSON.stringify(body) });
      shownFor = null;
      $("use-message").replaceChildren(`“${skill.name}” now uses this motion (version ${skill.current_version}). `,
        node("a", { href: `?skill=${encodeURIComponent(skill.id)}` }, "See its versions"));
      await onSession(await api(`/sessions/${s.id}`));
    } catch (err) {
      $("btn-use").disabled = false;
      $("use-message").textContent = err.status === 401 || err.status === 403
        ? `Not allowed: ${err.message}` : `Not used: ${err.message}`;
    }
  }

  window.Forkful.onSession = onSession;
  $("btn-use").addEventListener("click", useMotion);
  if (params.get("skill")) showSkill(params.get("skill"));
  else if (!params.get("session")) showSkills();
})();
