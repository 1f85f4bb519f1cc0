// Forkful tablet page, skills: the list, a skill's versions, and "Use this motion".
(() => {
  "use strict";
  const { $, api, node, fmt, token, params } = window.Forkful;
  const when = (iso) => new Date(iso).toLocaleString([], { dateStyle: "medium", timeStyle: "short" });
  const TASKS = { scoop: "feeding (scoop)", pickup: "plating (pickup)" };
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
          ` ${k.robot}`, ...k.roles.map((r) => node("span", { class: "badge" }, `used for ${TASKS[r] || r}`)), node("br"), `of ${k.versions.length} · ${origin(k.current)}`, node("br"),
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
    $("k-roles").textContent = skill.roles.length ? skill.roles.map((r) => TASKS[r] || r).join(", ") : "no task";
    showManage(skill);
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
        : e.action === "rename" ? `renamed from “${e.old_name}” to “${e.name}”`
          : `back from version ${e.from} to ${e.to}`}`)));
  }

  // ---------- one skill: its roles, its name, deleting it ----------
  async function showManage(skill) {
    // What the skill itself says is shown at once, with its roles (no wait for the robot's).
    $("k-new-name").value = skill.name;
    $("k-delete").disabled = skill.roles.length > 0;
    $("k-delete").title = skill.roles.length ? "a task uses it: put another skill in its role first" : "";
    const roles = await api(`/robots/${encodeURIComponent(skill.robot)}/roles`).catch(() => []);
    $("k-role-buttons").replaceChildren(...roles.map((r) => {
      const holds = r.skill_id === skill.id;
      const b = node("button", { class: "use-button small", "data-role": r.role, ...(holds ? { disabled: "" } : {}) },
        holds ? `Used for ${TASKS[r.role] || r.role}` : `Use for ${TASKS[r.role] || r.role}`);
      if (!holds) b.addEventListener("click", () => assign(skill, r));
      const before = r.skill_id !== null && !holds ? ` (now “${r.skill_name}”)` : "";
      return node("span", {}, b, before, " ");
    }));
  }

  async function assign(skill, role) {
    const msg = $("k-manage-message");
    if (!token()) { msg.textContent = "Choosing what a task uses needs an admin token."; return; }
    const was = role.skill_name ? ` instead of “${role.skill_name}”` : "";
    if (!window.confirm(`${TASKS[role.role] || role.role} on ${skill.robot} will use “${skill.name}”${was}. Go?`)) return;
    try {
      await api(`/robots/${encodeURIComponent(skill.robot)}/roles/${role.role}`,
        { method: "PUT", body: JSON.stringify({ skill_id: skill.id }) });
      msg.textContent = `${TASKS[role.role] || role.role} uses “${skill.name}” now.`;
      await showSkill(skill.id);
    } catch (err) { msg.textContent = `Not changed: ${err.message}`; }
  }

  async function rename(id) {
    const msg = $("k-manage-message");
    const name = $("k-new-name").value.trim();
    if (!token()) { msg.textContent = "Renaming needs an admin token."; return; }
    if (!name) { msg.textContent = "Give the skill a name."; return; }
    try {
      const skill = await api(`/skills/${id}`, { method: "PATCH", body: JSON.stringify({ name }) });
      msg.textContent = `Renamed “${skill.name}”.`;
      await showSkill(id);
    } catch (err) { msg.textContent = `Not renamed: ${err.message}`; }
  }

  async function remove(id) {
    const msg = $("k-manage-message");
    if (!token()) { msg.textContent = "Deleting needs an admin token."; return; }
    if (!window.confirm(`Delete “${$("k-name").textContent}” and all its versions? This cannot be undone.`)) return;
    try {
      await api(`/skills/${id}`, { method: "DELETE" });
      $("skill-view").replaceChildren(node("p", { class: "message" }, "Skill deleted. ",
        node("a", { href: "./" }, "Back to the list")));
    } catch (err) { msg.textContent = `Not deleted: ${err.message}`; }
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
    const successes = s.history.filter((p) => p.label === true);
    const key = `${s.id}:${s.best_proposal_id}:${s.skill_id}:${successes.length}`;
    if (shownFor === key) return;
    shownFor = key;
    // Every success beside its roughness and what the teacher saw it keep: the smoothest
    // may keep just enough, a rougher one a margin (the thesis's 50 % rule hides it).
    const needs = s.teacher ? s.teacher.required_grams : null;
    const kept = (p) => (p.grams === null || p.grams === undefined ? ""
      : `, kept ${fmt(p.grams, 3)} g${needs ? ` of ${fmt(needs, 3)} needed` : ""}`);
    const sorted = [...successes].sort((a, b) => a.roughness - b.roughness);
    $("use-pick").replaceChildren(...sorted.map((p) => node("option", { value: String(p.n) },
      `proposal ${p.n + 1}: roughness ${fmt(p.roughness)}${kept(p)}` +
      (p.n === s.best_proposal_id ? " (smoothest)" : ""))));
    $("use-pick").value = String(s.best_proposal_id);
    $("use-pick-label").hidden = sorted.length < 2;
    $("use-name-label").hidden = s.skill_id !== null;
    $("btn-use").disabled = !token();
    $("use-message").textContent = token() ? "" : "Using a motion needs an admin token.";
    if (s.skill_id !== null) {
      const skill = await api(`/skills/${s.skill_id}`).catch(() => null);
      if (!skill) return;
      usedBy = { skill, session: s.id };
      if (skill.current.session_id === s.id && sorted.some((p) => p.n === skill.current.proposal)) {
        $("use-pick").value = String(skill.current.proposal);  // the one in use
      }
      showInUse();
    }
  }

  // Whether the success picked is the version its skill uses now.
  let usedBy = null;
  function showInUse() {
    if (!usedBy) return;
    const { skill, session } = usedBy;
    const inUse = skill.current.session_id === session &&
      skill.current.proposal === Number($("use-pick").value);
    $("btn-use").textContent = inUse ? "In use" : `Use for “${skill.name}”`;
    $("btn-use").disabled = inUse || !token();
    $("use-message").replaceChildren(inUse ? `“${skill.name}” uses it: version ${skill.current_version}. ` : "",
      node("a", { href: `?skill=${encodeURIComponent(skill.id)}` }, "See its versions"));
  }

  async function useMotion() {
    const s = await api(`/sessions/${encodeURIComponent(params.get("session"))}`);
    const body = s.skill_id !== null ? {} : { skill_name: $("use-name").value.trim() };
    if ($("use-pick").value !== "") body.proposal = Number($("use-pick").value);
    if (s.skill_id === null && !body.skill_name) { $("use-message").textContent = "Give the skill a name."; return; }
    $("btn-use").disabled = true;
    try {
      const skill = await api(`/sessions/${s.id}/promote`, { method: "POST", body: JSON.stringify(body) });
      shownFor = null;
      await onSession(await api(`/sessions/${s.id}`));
      $("use-message").replaceChildren(`“${skill.name}” now uses this motion (version ${skill.current_version}). `,
        node("a", { href: `?skill=${encodeURIComponent(skill.id)}` }, "See its versions"));
    } catch (err) {
      $("btn-use").disabled = false;
      $("use-message").textContent = err.status === 401 || err.status === 403
        ? `Not allowed: ${err.message}` : `Not used: ${err.message}`;
    }
  }

  window.Forkful.onSession = onSession;
  $("btn-use").addEventListener("click", useMotion);
  $("use-pick").addEventListener("change", showInUse);
  $("k-rename").addEventListener("click", () => rename(params.get("skill")));
  $("k-delete").addEventListener("click", () => remove(params.get("skill")));
  if (params.get("skill")) showSkill(params.get("skill"));
  else if (!params.get("session")) showSkills();
})();
