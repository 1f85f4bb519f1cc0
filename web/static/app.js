// Forkful tablet page: list sessions, show the current proposal, label it. No build step.
(() => {
  "use strict";
  const COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf"];
  const OUT = { success: "#2e9d3a", failure: "#d62728", pending: "#e6b800", best: "#1f5fd6" };
  const $ = (id) => document.getElementById(id);
  // Build DOM nodes; user text goes in as text nodes only, never as HTML.
  const node = (tag, attrs = {}, ...children) => {
    const made = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs)) made.setAttribute(k, v);
    made.append(...children.filter((c) => c !== null && c !== undefined && c !== false));
    return made;
  };
  const params = new URLSearchParams(location.search);
  const sessionId = params.get("session");
  const state = { session: null, demo: null, proposal: null, interval: null, busy: false, running: false };

  // A share link carries its token in the fragment (#token=...), which never reaches servers.
  const fragment = new URLSearchParams(location.hash.slice(1));
  if (fragment.get("token")) {
    sessionStorage.setItem("forkful-token", fragment.get("token"));
    history.replaceState(null, "", location.pathname + location.search);
  }
  const token = () => sessionStorage.getItem("forkful-token");

  async function api(path, options = {}) {
    const headers = { Accept: "application/json", ...(options.headers || {}) };
    if (options.body) headers["Content-Type"] = "application/json";
    if (token() && options.method && options.method !== "GET") {
      headers.Authorization = `Bearer ${token()}`;
    }
    const res = await fetch(`/api${path}`, { ...options, headers });
    const body = await res.json().catch(() => ({}));
    if (!res.ok) throw Object.assign(new Error(body.detail || res.statusText), { status: res.status });
    return body;
  }

  const fmt = (x, digits = 4) =>
    x === null || x === undefined ? "–"
      : Number(x).toPrecision(digits).replace(/(\.\d*?)0+(?=$|e)/, "$1").replace(/\.(?=$|e)/, "");

  // ---------- canvas helpers ----------
  function setup(canvas) {
    const ratio = window.devicePixelRatio || 1;
    const w = canvas.clientWidth, h = canvas.clientHeight;
    canvas.width = Math.round(w * ratio);
    canvas.height = Math.round(h * ratio);
    const ctx = canvas.getContext("2d");
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    ctx.clearRect(0, 0, w, h);
    ctx.font = "13px system-ui, sans-serif";
    return { ctx, w, h };
  }
  const PAD = { l: 64, r: 18, t: 10, b: 30 };
  const HINT = "If it failed somewhere, drag across the plot to mark when. ";

  function axes(ctx, w, h, x0, x1, y0, y1, xlabel) {
    ctx.strokeStyle = "#dde2e8"; ctx.fillStyle = "#5f6b7a"; ctx.lineWidth = 1;
    for (let i = 0; i <= 4; i++) {
      const y = PAD.t + (h - PAD.t - PAD.b) * i / 4;
      ctx.beginPath(); ctx.moveTo(PAD.l, y); ctx.lineTo(w - PAD.r, y); ctx.stroke();
      ctx.textAlign = "right"; ctx.fillText(fmt(y1 - (y1 - y0) * i / 4, 3), PAD.l - 6, y + 4);
    }
    for (let i = 0; i <= 5; i++) {
      const x = PAD.l + (w - PAD.l - PAD.r) * i / 5;
      ctx.textAlign = i === 0 ? "left" : i === 5 ? "right" : "center";
      ctx.fillText(fmt(x0 + (x1 - x0) * i / 5, 3), x, h - PAD.b + 16);
    }
    if (xlabel) { ctx.textAlign = "right"; ctx.fillText(xlabel, w - PAD.r, h - 2); }
  }

  // ---------- joints plot (with drag-to-mark failure interval) ----------
  function jointScale(w, h) {
    const t = state.demo.times, t0 = t[0], t1 = t[t.length - 1];
    let lo = Infinity, hi = -Infinity;
    for (const rows of [state.demo.positions, state.proposal ? state.proposal.positions : []]) {
      for (const row of rows) for (const v of row) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    }
    const pad = (hi - lo) * 0.05 || 0.1;
    lo -= pad; hi += pad;
    return {
      t0, t1, lo, hi,
      x: (tt) => PAD.l + (tt - t0) / (t1 - t0) * (w - PAD.l - PAD.r),
      y: (v) => PAD.t + (hi - v) / (hi - lo) * (h - PAD.t - PAD.b),
      t: (px) => t0 + (px - PAD.l) / (w - PAD.l - PAD.r) * (t1 - t0),
    };
  }

  function drawJoints() {
    if (!state.demo) return;
    const { ctx, w, h } = setup($("joints"));
    const s = jointScale(w, h);
    axes(ctx, w, h, s.t0, s.t1, s.lo, s.hi, "t [s]");
    if (state.interval) {
      const [a, b] = state.interval;
      ctx.fillStyle = "rgba(214, 39, 40, 0.14)";
      ctx.fillRect(s.x(a), PAD.t, s.x(b) - s.x(a), h - PAD.t - PAD.b);
    }
    const times = state.demo.times;
    const line = (rows, k, dashed, width) => {
      ctx.beginPath();
      rows.forEach((row, i) => (i ? ctx.lineTo : ctx.moveTo).call(ctx, s.x(times[i]), s.y(row[k])));
      ctx.setLineDash(dashed ? [2, 4] : []); ctx.lineWidth = width; ctx.stroke();
    };
    state.demo.joint_names.forEach((_, k) => {
      ctx.strokeStyle = COLORS[k % COLORS.length];
      line(state.demo.positions, k, true, 1.6);
      if (state.proposal) line(state.proposal.positions, k, false, 2.2);
    });
    ctx.setLineDash([]);
    $("legend").replaceChildren(...state.demo.joint_names.map((n, k) => {
      const item = node("span", {}, n);
      item.style.setProperty("--c", COLORS[k % COLORS.length]);
      return item;
    }));
  }

  function showInterval() {
    $("clear-interval").hidden = !state.interval;
    $("drag-text").textContent = state.interval
      ? `Marked ${fmt(state.interval[0], 3)}–${fmt(state.interval[1], 3)} s as where it failed; press Failure to send it. `
      : HINT;
  }

  function enableDrag() {
    const canvas = $("joints");
    let start = null;
    const timeAt = (ev) => {
      const r = canvas.getBoundingClientRect();
      const s = jointScale(r.width, r.height);
      return Math.min(s.t1, Math.max(s.t0, s.t(ev.clientX - r.left)));
    };
    canvas.addEventListener("pointerdown", (ev) => {
      if (!state.demo) return;
      canvas.setPointerCapture(ev.pointerId); start = timeAt(ev);
    });
    canvas.addEventListener("pointermove", (ev) => {
      if (start === null) return;
      const t = timeAt(ev);
      state.interval = [Math.min(start, t), Math.max(start, t)];
      drawJoints();
    });
    canvas.addEventListener("pointerup", () => {
      start = null;
      if (state.interval && state.interval[1] - state.interval[0] < 1e-6) state.interval = null;
      showInterval();
      drawJoints();
    });
  }

  // ---------- δ against outcome ----------
  function drawDeltas() {
    const { ctx, w, h } = setup($("deltas"));
    const hist = state.session ? state.session.history : [];
    if (!hist.length) return;
    const ds = hist.map((p) => p.delta);
    const x0 = 0, x1 = Math.max(...ds) * 1.15;
    const lanes = { success: 0.2, pending: 0.5, failure: 0.8 };
    const X = (d) => PAD.l + (d - x0) / (x1 - x0) * (w - PAD.l - PAD.r);
    const Y = (f) => PAD.t + f * (h - PAD.t - PAD.b);
    ctx.fillStyle = "#5f6b7a"; ctx.textAlign = "right";
    for (const [name, f] of Object.entries(lanes)) ctx.fillText(name, PAD.l - 6, Y(f) + 4);
    for (let i = 0; i <= 5; i++) {
      ctx.textAlign = i === 0 ? "left" : i === 5 ? "right" : "center";
      ctx.fillText(fmt(x0 + (x1 - x0) * i / 5, 3), X(x0 + (x1 - x0) * i / 5), h - PAD.b + 16);
    }
    ctx.textAlign = "right"; ctx.fillText("δ", w - PAD.r, h - 2);
    const { delta_min: lo, delta_max: hi } = state.session;
    if (hi !== null) {
      ctx.fillStyle = "rgba(31, 95, 214, 0.10)";
      ctx.fillRect(X(lo), PAD.t, X(hi) - X(lo), h - PAD.t - PAD.b);
    }
    hist.forEach((p) => {
      const kind = p.label === null ? "pending" : p.label ? "success" : "failure";
      const best = state.session.best_proposal_id === p.n;
      ctx.fillStyle = best ? OUT.best : p.label === null && p.safety === "unsafe" ? OUT.failure : OUT[kind];
      ctx.beginPath(); ctx.arc(X(p.delta), Y(lanes[kind]), best ? 9 : 7, 0, 2 * Math.PI); ctx.fill();
      ctx.fillStyle = "#1d2430"; ctx.textAlign = "center";
      ctx.fillText(String(p.n + 1), X(p.delta), Y(lanes[kind]) - 12);
    });
  }

  // ---------- roughness bars ----------
  function drawRough() {
    const { ctx, w, h } = setup($("rough"));
    const s = state.session;
    if (!s) return;
    const vals = [["demonstration", s.demo_roughness, "#5f6b7a"], ["best so far", s.best_roughness, OUT.best]];
    if (state.proposal) vals.push(["this proposal", state.proposal.roughness, OUT.pending]);
    const max = Math.log10(Math.max(...vals.map((v) => v[1]), 1e-12)) + 0.5;
    const min = Math.log10(Math.min(...vals.map((v) => v[1]).filter((v) => v > 0), 1)) - 0.5;
    const barH = (h - 20) / vals.length - 8;
    vals.forEach(([name, v, color], i) => {
      const frac = v > 0 ? (Math.log10(v) - min) / (max - min) : 0;
      const y = 10 + i * (barH + 8);
      ctx.fillStyle = color; ctx.fillRect(120, y, Math.max(2, frac * (w - 200)), barH);
      ctx.fillStyle = "#1d2430"; ctx.textAlign = "right"; ctx.fillText(name, 112, y + barH / 2 + 4);
      ctx.textAlign = "left"; ctx.fillText(fmt(v), 126 + Math.max(2, frac * (w - 200)), y + barH / 2 + 4);
    });
    const ratio = s.demo_roughness / s.best_roughness;
    $("rough-text").textContent = s.best_proposal_id === null
      ? "No proposal has succeeded yet: the demonstration is still the best (log scale)."
      : `The best success is ${fmt(ratio, 3)}× smoother than the demonstration (log scale, rad²/s³).`;
  }

  // ---------- session view ----------
  function render() {
    const s = state.session;
    $("s-name").textContent = s.name || `Session ${s.id}`;
    $("crumb").textContent = `${s.robot || ""} · session ${s.id}`;
    $("s-iter").textContent = s.current_proposal ? `${s.current_proposal.n + 1} of ${s.max_iterations}` : `${s.iteration} of ${s.max_iterations}`;
    $("s-delta").textContent = s.current_proposal ? fmt(s.current_proposal.delta) : "–";
    $("s-bounds").textContent = `[${fmt(s.delta_min)}, ${s.delta_max === null ? "?" : fmt(s.delta_max)}]`;
    $("s-state").textContent = s.state;
    const cur = s.current_proposal;
    const checking = !!cur && cur.safety === "checking";
    const canLabel = !!token() && s.state === "active" && !!cur && !state.busy && !checking;
    renderSafety(s, cur);
    $("model-note").hidden = !s.model_note;
    $("model-note").textContent = s.model_note ? `Model note: ${s.model_note}.` : "";
    renderHistory(s);
    $("btn-success").disabled = !canLabel;
    $("btn-failure").disabled = !canLabel;
    $("auth-note").hidden = !!token();
    $("done").hidden = s.state !== "done";
    if (s.state === "done") {
      const id = encodeURIComponent(s.id);
      $("done").replaceChildren(
        `This session is done. ${s.best_proposal_id === null ? "No proposal succeeded; keep the demonstration." : `Best: proposal ${s.best_proposal_id + 1}.`} Export `,
        node("a", { href: `/api/sessions/${id}/export?format=json` }, "JSON"), " · ",
        node("a", { href: `/api/sessions/${id}/export?format=csv` }, "CSV"));
    }
    drawJoints(); drawDeltas(); drawRough();
    updateRunBox();
    if (window.Forkful.onSession) window.Forkful.onSession(s);
  }

  function renderSafety(s, cur) {
    const el = $("safety");
    el.hidden = !cur || s.state !== "active" || cur.safety === "skipped";
    if (el.hidden) return;
    el.className = `safety ${cur.safety}`;
    const reason = state.proposal && state.proposal.n === cur.n ? state.proposal.safety_reason : "";
    el.textContent = cur.safety === "checking"
      ? "Checking this proposal in simulation first (limits, speed, collisions)…"
      : cur.safety === "safe" ? "Passed the simulation check: watch it on the robot, then answer."
        : `Unsafe in simulation: ${reason || "see the studio"}. It is safer to answer Failure.`;
  }

  function renderHistory(s) {
    const list = $("history");
    list.replaceChildren(...s.history.map((p) => {
      const li = document.createElement("li");
      const outcome = p.label === null ? (p.safety === "checking" ? "checking in simulation" : "waiting for you")
        : p.label ? "success" : p.reason === "simulation" ? "failure (simulation)" : "failure";
      const kind = p.label === null ? (p.safety === "unsafe" ? "failure" : "pending") : p.label ? "success" : "failure";
      li.className = `${kind}${s.best_proposal_id === p.n ? " best" : ""}`;
      li.textContent = `δ = ${fmt(p.delta)} · ${outcome}` + (p.safety_reason ? ` · ${p.safety_reason}` : "")
        + (p.note && p.note !== p.safety_reason ? ` · “${p.note}”` : "");
      return li;
    }));
  }

  async function refresh() {
    state.session = await api(`/sessions/${sessionId}`);
    if (!state.demo || state.demo.id !== state.session.demonstration_id) {
      state.demo = await api(`/demonstrations/${state.session.demonstration_id}`);
    }
    const cur = state.session.current_proposal;
    const n = cur ? cur.n : state.session.best_proposal_id;
    if (n === null || n === undefined) state.proposal = null;
    else if (!state.proposal || state.proposal.n !== n || state.proposal.safety !== (cur ? cur.safety : state.proposal.safety)) {
      state.proposal = await api(`/sessions/${sessionId}/proposals/${n}`);
    }
    render();
  }

  async function label(success) {
    const cur = state.session && state.session.current_proposal;
    if (!cur || state.busy) return;
    state.busy = true; render();
    const body = { success };
    if (!success && state.interval) body.failure_intervals = [state.interval];
    try {
      const res = await api(`/sessions/${sessionId}/proposals/${cur.n}/label`, { method: "POST", body: JSON.stringify(body) });
      $("message").textContent = `Recorded ${success ? "success" : "failure"} for δ = ${fmt(cur.delta)}.` +
        (res.next_proposal ? ` Next: δ = ${fmt(res.next_proposal.delta)}.` : " Session done.");
      state.interval = null; showInterval();
      if (res.next_proposal) state.proposal = res.next_proposal;
      state.session = res.session;
    } catch (err) {
      $("message").textContent = err.status === 401 || err.status === 403
        ? `Not allowed: ${err.message}` : `Could not record the label: ${err.message}`;
      if (err.status === 401) sessionStorage.removeItem("forkful-token");
    } finally {
      state.busy = false;
      await refresh().catch(() => {});
    }
  }

  // ---------- run the proposal on a connected robot (hold to run) ----------
  async function updateRunBox() {
    const s = state.session, cur = s && s.current_proposal;
    let driver = null;
    try { driver = s && s.robot ? (await api(`/robots/${s.robot}`)).driver : null; } catch (_) { driver = null; }
    const show = !!driver && !!token() && s.state === "active" && !!cur && cur.safety === "safe";
    $("run-box").hidden = !show;
    $("btn-run").disabled = state.running;
  }

  async function runOnRobot() {
    const s = state.session, cur = s.current_proposal;
    if (!window.confirm(`The real ${s.robot} will move through proposal ${cur.n + 1} (δ = ${fmt(cur.delta)}). ` +
                        "Keep this page open: closing it stops the arm. Go?")) return;
    try {
      await api(`/sessions/${s.id}/proposals/${cur.n}/execute`, { method: "POST",
        body: JSON.stringify({ confirm: true, hold_to_run: true }) });
    } catch (err) { $("run-text").textContent = `Not started: ${err.message}`; return; }
    state.running = true; $("btn-run").disabled = true;
    $("run-text").textContent = "Running: watch the robot. STOP stops it.";
    const beat = setInterval(async () => {
      try {
        const status = await api(`/robots/${s.robot}/heartbeat`, { method: "POST" });
        if (status.motion && status.motion.state !== "running") throw new Error(status.motion.reason);
      } catch (err) {
        clearInterval(beat); state.running = false; $("btn-run").disabled = false;
        const done = await api(`/robots/${s.robot}`).catch(() => null);
        const m = done && done.driver && done.driver.motion;
        $("run-text").textContent = m ? `Finished: ${m.state}${m.reason ? ` (${m.reason})` : ""}. Now answer below.` : `${err.message}`;
      }
    }, 200);
  }

  function listen() {
    const source = new EventSource(`/api/sessions/${sessionId}/events`);
    source.onopen = () => $("live").classList.add("on");
    source.onerror = () => $("live").classList.remove("on");
    const update = () => refresh().catch((e) => { $("message").textContent = e.message; });
    source.addEventListener("label", update);
    source.addEventListener("state", update);
    source.addEventListener("safety", update);
    source.addEventListener("session", update);
  }

  async function showSession() {
    $("session-view").hidden = false;
    $("btn-run").addEventListener("click", runOnRobot);
    $("btn-success").addEventListener("click", () => label(true));
    $("btn-failure").addEventListener("click", () => label(false));
    $("clear-interval").addEventListener("click", () => {
      state.interval = null; showInterval(); drawJoints();
    });
    $("token-save").addEventListener("click", () => {
      const value = $("token-input").value.trim();
      if (value) { sessionStorage.setItem("forkful-token", value); render(); }
    });
    enableDrag();
    window.addEventListener("resize", () => state.session && render());
    try { await refresh(); listen(); } catch (err) { $("message").textContent = err.message; }
  }

  // ---------- session list ----------
  async function showList() {
    $("list-view").hidden = false;
    $("crumb").textContent = "sessions";
    const render = (sessions) => {
      $("sessions").replaceChildren(...(sessions.length ? sessions.map((s) => node("a",
        { class: "card", href: `?session=${encodeURIComponent(s.id)}` },
        node("div", { class: "title" }, s.name || `Session ${s.id}`),
        node("div", { class: "meta" },
          node("span", { class: `badge ${s.state === "done" ? "done" : "active"}` }, s.state),
          ` ${s.robot || ""}`, node("br"),
          `${s.iteration} of ${s.max_iterations} labelled · δ in [${fmt(s.delta_min)}, ${s.delta_max === null ? "?" : fmt(s.delta_max)}]`,
          node("br"), `roughness ${fmt(s.best_roughness)} (demo ${fmt(s.demo_roughness)})`)))
        : [node("p", {}, "No sessions yet. Create one through the API (see /docs).")]));
    };
    try { render(await api("/sessions")); } catch (err) { $("sessions").textContent = err.message; }
    showUpload();
  }

  // ---------- teach from a recording (admin token) ----------
  async function showUpload() {
    if (!token()) return;
    const robots = await api("/robots").catch(() => []);
    $("up-robot").replaceChildren(...robots.map((r) => node("option", { value: r.name }, r.name)));
    $("upload").hidden = false;
    $("upload").addEventListener("submit", async (event) => {
      event.preventDefault();
      const form = new FormData();
      form.append("file", $("up-file").files[0]);
      form.append("format", $("up-format").value);
      form.append("robot", $("up-robot").value);
      form.append("kind", $("up-kind").value);
      if ($("up-arm").value !== "") form.append("arm", $("up-arm").value);
      form.append("source", $("up-kinesthetic").checked ? "kinesthetic" : "upload");
      $("up-message").textContent = "Uploading…";
      try {
        const res = await fetch("/api/demonstrations", { method: "POST", body: form,
          headers: { Authorization: `Bearer ${token()}` } });
        const demo = await res.json();
        if (!res.ok) throw new Error(demo.detail || res.statusText);
        const session = await api("/sessions", { method: "POST",
          body: JSON.stringify({ demonstration_id: demo.id, name: demo.name }) });
        location.search = `?session=${encodeURIComponent(session.id)}`;
      } catch (err) {
        $("up-message").textContent = `Not uploaded: ${err.message}`;
      }
    });
  }

  // ---------- the big STOP (every page) ----------
  async function stopEverything() {
    const box = $("stop-message");
    box.hidden = false;
    if (!token()) {
      box.textContent = "STOP needs a token: open a share link, or paste a token below. Use the robot's own e-stop now.";
      return;
    }
    try {
      const res = await api("/stop", { method: "POST", body: JSON.stringify({ emergency: false }) });
      box.textContent = `STOPPED: ${res.stopped.length ? res.stopped.join(", ") : "no robot was connected"}; feeding ${res.feeding}.`;
    } catch (err) {
      box.textContent = `STOP failed (${err.message}). Use the robot's own e-stop.`;
    }
  }
  $("stop-all").addEventListener("click", stopEverything);

  // The studio (same origin, /studio/) takes this page's token from an HttpOnly cookie,
  // set here: without one it is view-only.
  api("/studio").then(async (s) => {
    if (!s.url) return;
    if (token()) await api("/studio/login", { method: "POST" }).catch(() => {});
    $("studio-link").href = s.url; $("studio-link").hidden = false;
  }).catch(() => {});
  // Shared with skills.js (skills, "Use this motion"): the same helpers, no globals else.
  window.Forkful = { $, api, node, fmt, token, params, onSession: null };
  if (sessionId) showSession(); else if (!params.get("skill")) showList();
})();
