// Forkful tablet page: list sessions, show the current proposal, label it. No build step.
(() => {
  "use strict";
  // Every plot colour has at least 3:1 against white; joints also differ by marker shape.
  const COLORS = ["#1f77b4", "#d35f00", "#2b8a3e", "#9467bd", "#8c564b", "#c2185b", "#00838f"];
  const SHAPES = ["circle", "square", "triangle", "diamond", "cross", "plus", "bar"];
  const GLYPHS = { circle: "●", square: "■", triangle: "▲", diamond: "◆", cross: "✕", plus: "✚", bar: "▮" };
  const OUT = { success: "#2e9d3a", failure: "#d62728", pending: "#a67c00", best: "#1f5fd6" };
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
  const state = { session: null, demo: null, proposal: null, interval: null, busy: false, running: false,
                  announced: "", alerted: "", heard: -1,
                  driver: null, driverFor: "" };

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

  // Ticks at round values (1, 2 or 5 × 10^k), at most `count` of them, written with just
  // the decimals their step needs: "0.05", "1.5", never "1.78e-15" for zero.
  function ticks(lo, hi, count) {
    const span = hi - lo || Math.abs(hi) || 1;
    const raw = span / Math.max(1, count);
    const mag = 10 ** Math.floor(Math.log10(raw));
    const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw) || 10 * mag;
    const decimals = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
    const out = [];
    for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) {
      const value = Math.abs(v) < step * 1e-6 ? 0 : v;
      const text = Math.abs(value) >= 1e5 || (value !== 0 && decimals > 6)
        ? value.toExponential(1) : value.toFixed(decimals).replace(/(\.\d*?)0+$/, "$1").replace(/\.$/, "");
      out.push({ value, text });
    }
    return out;
  }

  function axes(ctx, w, h, x0, x1, y0, y1, xlabel) {
    ctx.strokeStyle = "#dde2e8"; ctx.fillStyle = "#4a5563"; ctx.lineWidth = 1;
    const Y = (v) => PAD.t + (y1 - v) / (y1 - y0) * (h - PAD.t - PAD.b);
    const X = (v) => PAD.l + (v - x0) / (x1 - x0) * (w - PAD.l - PAD.r);
    ctx.textAlign = "right";
    for (const t of ticks(y0, y1, Math.max(2, Math.floor((h - PAD.t - PAD.b) / 40)))) {
      const y = Y(t.value);
      ctx.beginPath(); ctx.moveTo(PAD.l, y); ctx.lineTo(w - PAD.r, y); ctx.stroke();
      ctx.fillText(t.text, PAD.l - 6, y + 4);
    }
    xTicks(ctx, X, x0, x1, w, h);
    if (xlabel) { ctx.textAlign = "right"; ctx.fillText(xlabel, w - PAD.r, h - 2); }
  }

  // x labels that never run into each other: as many as fit, 70 px apart at least.
  function xTicks(ctx, X, x0, x1, w, h) {
    ctx.textAlign = "center";
    let right = -Infinity;
    for (const t of ticks(x0, x1, Math.max(2, Math.floor((w - PAD.l - PAD.r) / 70)))) {
      const x = X(t.value), half = ctx.measureText(t.text).width / 2;
      if (x - half < right + 8 || x + half > w) continue;
      ctx.fillText(t.text, x, h - PAD.b + 16);
      right = x + half;
    }
  }

  function marker(ctx, shape, x, y, r) {
    ctx.beginPath();
    if (shape === "circle") ctx.arc(x, y, r, 0, 2 * Math.PI);
    else if (shape === "square") ctx.rect(x - r, y - r, 2 * r, 2 * r);
    else if (shape === "triangle") { ctx.moveTo(x, y - r); ctx.lineTo(x + r, y + r); ctx.lineTo(x - r, y + r); ctx.closePath(); }
    else if (shape === "diamond") { ctx.moveTo(x, y - r); ctx.lineTo(x + r, y); ctx.lineTo(x, y + r); ctx.lineTo(x - r, y); ctx.closePath(); }
    else if (shape === "bar") ctx.rect(x - r / 2, y - r, r, 2 * r);
    else {  // cross or plus: two strokes
      const a = shape === "plus" ? 0 : Math.PI / 4;
      ctx.lineWidth = 2.5;
      for (const t of [a, a + Math.PI / 2]) {
        ctx.moveTo(x - r * Math.cos(t), y - r * Math.sin(t));
        ctx.lineTo(x + r * Math.cos(t), y + r * Math.sin(t));
      }
      ctx.stroke(); return;
    }
    ctx.fill();
  }

  // ---------- joints plot (with drag-to-mark failure interval) ----------
  function jointScale(w, h) {
    const t = state.demo.times, t0 = t[0], t1 = t[t.length - 1];
    let lo = Infinity, hi = -Infinity;
    for (const rows of [state.demo.positions, state.proposal ? state.proposal.positions : []]) {
      for (const row of rows) for (const v of row) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    }
    // A flat line still gets a readable axis: at least ±0.1 % of its size, never ±1e-15.
    const pad = Math.max((hi - lo) * 0.05, 1e-3 * Math.max(1, Math.abs(lo), Math.abs(hi)));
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
    axes(ctx, w, h, 0, s.t1 - s.t0, s.lo, s.hi, "t [s]");  // time from the start, not epoch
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
    const every = Math.max(1, Math.floor(times.length / 8));
    state.demo.joint_names.forEach((_, k) => {
      const color = COLORS[k % COLORS.length];
      ctx.strokeStyle = color;
      line(state.demo.positions, k, true, 1.6);
      const rows = state.proposal ? state.proposal.positions : state.demo.positions;
      if (state.proposal) line(rows, k, false, 2.2);
      ctx.setLineDash([]); ctx.fillStyle = color; ctx.strokeStyle = color;
      for (let i = Math.floor(every * k / 7); i < rows.length; i += every) {
        marker(ctx, SHAPES[k % SHAPES.length], s.x(times[i]), s.y(rows[i][k]), 4.5);
      }
    });
    ctx.setLineDash([]);
    $("legend").replaceChildren(...state.demo.joint_names.map((n, k) => {
      const item = node("span", {}, node("span", { class: "glyph", "aria-hidden": "true" }, GLYPHS[SHAPES[k % SHAPES.length]]), ` ${n}`);
      item.style.setProperty("--c", COLORS[k % COLORS.length]);
      return item;
    }));
  }

  function showInterval() {
    $("clear-interval").hidden = !state.interval;
    if (document.activeElement !== $("fail-from") && document.activeElement !== $("fail-to")) {
      $("fail-from").value = state.interval ? fmt(state.interval[0], 4) : "";
      $("fail-to").value = state.interval ? fmt(state.interval[1], 4) : "";
    }
    $("drag-text").textContent = state.interval
      ? `Marked ${fmt(state.interval[0], 3)}–${fmt(state.interval[1], 3)} s as where it failed; press Failure to send it. `
      : HINT;
  }

  // The same interval, typed: two number fields reached with Tab (WCAG 2.1.1, 2.5.7).
  function typedInterval() {
    const a = parseFloat($("fail-from").value), b = parseFloat($("fail-to").value);
    if (!state.demo || !Number.isFinite(a) || !Number.isFinite(b)) return;
    const t = state.demo.times, lo = t[0], hi = t[t.length - 1];
    const from = Math.min(hi, Math.max(lo, Math.min(a, b))), to = Math.min(hi, Math.max(lo, Math.max(a, b)));
    state.interval = to > from ? [from, to] : null;
    showInterval(); drawJoints();
  }

  function enableDrag() {
    for (const id of ["fail-from", "fail-to"]) {
      $(id).addEventListener("change", typedInterval);
      $(id).addEventListener("blur", typedInterval);
    }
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
    xTicks(ctx, X, x0, x1, w, h);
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
  // What the answers so far say, in plain words: how far from the demonstration a
  // proposal has worked, and from where it failed (δ's bounds, in the details line).
  function known(s) {
    if (s.delta_max === null) {
      return s.delta_min > 0 ? `works up to ${fmt(s.delta_min)}, no failure yet` : "nothing answered yet";
    }
    return s.delta_min > 0 ? `works up to ${fmt(s.delta_min)}, fails from ${fmt(s.delta_max)}`
      : `fails from ${fmt(s.delta_max)}`;
  }

  function render() {
    const s = state.session;
    $("s-name").textContent = s.name || `Session ${s.id}`;
    $("crumb").textContent = `${s.robot || ""} · session ${s.id}`;
    $("s-iter").textContent = s.current_proposal ? `${s.current_proposal.n + 1} of ${s.max_iterations}` : `${s.iteration} of ${s.max_iterations}`;
    $("s-delta").textContent = s.current_proposal ? fmt(s.current_proposal.delta) : "–";
    $("s-bounds").textContent = `[${fmt(s.delta_min)}, ${s.delta_max === null ? "?" : fmt(s.delta_max)}]`;
    $("s-known").textContent = known(s);
    $("s-state").textContent = s.state;
    $("s-search").textContent = s.search === "robust" ? "noise-tolerant" : "Algorithm 1";
    $("s-search-plain").textContent = s.search === "robust"
      ? "closer in, allowing for a mistaken answer" : "twice as far until one fails, then in between";
    $("confidence").hidden = !s.confidence;
    $("confidence").textContent = s.confidence
      ? `${s.confidence}. Answers are weighed as evidence: a wrong tap is outvoted by the next ones.` : "";
    const cur = s.current_proposal;
    const checking = !!cur && cur.safety === "checking";
    const canLabel = !!token() && s.state === "active" && !!cur && !state.busy && !checking;
    renderSafety(s, cur);
    $("model-note").hidden = !s.model_note;
    $("model-note").textContent = s.model_note ? `Model note: ${s.model_note}.` : "";
    const combo = state.demo && state.demo.combination;
    $("combined-note").hidden = !combo;
    $("combined-note").textContent = combo
      ? `The reference combines demonstrations ${combo.members.join(", ")}: proposals stay close where they agree and are freer where they differ.`
        + (combo.flagged.length ? ` Left out, as not the same motion: ${combo.flagged.map((f) => f.id).join(", ")}.` : "")
      : "";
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
    // Every episode with its label, as a dataset, at any time.
    const sid = encodeURIComponent(s.id);
    $("downloads").replaceChildren("Download the episodes: ",
      ...["lerobot", "mcap", "json", "csv"].flatMap((f, i) => [i ? " · " : "",
        node("a", { href: `/api/sessions/${sid}/dataset?format=${f}`, download: "" },
          { lerobot: "LeRobot dataset", mcap: "MCAP (Foxglove)", json: "JSON", csv: "CSV" }[f])]));
    drawJoints(); drawDeltas(); drawRough();
    updateRunBox();
    announce(s, cur);
    if (window.Forkful.onSession) window.Forkful.onSession(s);
  }

  // One polite announcement per change of what the caretaker is asked, said once; an
  // unsafe verdict is said at once (role=alert).
  function announce(s, cur) {
    let text;
    if (s.state === "done") text = `Session done. ${s.best_proposal_id === null ? "No proposal succeeded." : `Best: proposal ${s.best_proposal_id + 1}.`}`;
    else if (cur) {
      const check = cur.safety === "checking" ? "being checked in simulation"
        : cur.safety === "safe" ? "passed the simulation check"
          : cur.safety === "unsafe" ? "unsafe in simulation" : "not checked in simulation";
      text = `Proposal ${cur.n + 1} of ${s.max_iterations}, δ ${fmt(cur.delta)}, ${check}.`;
    }
    if (text && text !== state.announced) { state.announced = text; $("announce").textContent = text; }
    const unsafe = cur && cur.safety === "unsafe" && s.state === "active" ? $("safety").textContent : "";
    if (unsafe && unsafe !== state.alerted) { state.alerted = unsafe; $("alert").textContent = unsafe; }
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
    // A proposal's samples never change, and the rest of it (a check's outcome, its
    // label) comes in the session's history: only another proposal is fetched.
    const summary = (state.session.history || []).find((p) => p.n === n);
    if (n === null || n === undefined) state.proposal = null;
    else if (!state.proposal || state.proposal.n !== n || !summary) {
      state.proposal = await api(`/sessions/${sessionId}/proposals/${n}`);
    } else {
      state.proposal = { ...state.proposal, ...summary };
    }
    render();
  }

  async function label(success) {
    const cur = state.session && state.session.current_proposal;
    if (!cur || state.busy) return;
    // Focus goes to the message line and stays there: were it put back on Success or
    // Failure once the next proposal is checked, a second Enter would answer a proposal
    // the person has not watched. Tab or Shift+Tab reaches the answers again.
    state.busy = true;
    $("message").focus();
    render();
    const body = { success };
    if (!success && state.interval) body.failure_intervals = [state.interval];
    let drawn = false;
    state.heard = -1;
    try {
      // One request: with samples=inline the reply is the session as it now stands, its
      // history in, and the next proposal with its samples, so nothing is fetched again
      // to draw them (the session and the proposal again cost the server twice the label).
      const res = await api(`/sessions/${sessionId}/proposals/${cur.n}/label?samples=inline`, { method: "POST", body: JSON.stringify(body) });
      $("message").textContent = `Recorded ${success ? "success" : "failure"} for δ = ${fmt(cur.delta)}.` +
        (res.next_proposal ? ` Next: δ = ${fmt(res.next_proposal.delta)}.` : " Session done.");
      state.interval = null; showInterval();
      state.session = res.session;
      state.proposal = res.next_proposal;  // null once done: refresh() shows the best
      drawn = res.next_proposal !== null;
    } catch (err) {
      $("message").textContent = err.status === 401 || err.status === 403
        ? `Not allowed: ${err.message}` : `Could not record the label: ${err.message}`;
      if (err.status === 401) sessionStorage.removeItem("forkful-token");
    } finally {
      state.busy = false;
      if (drawn && state.heard <= state.session.iteration) render();
      else await refresh().catch(() => {});
    }
  }

  // ---------- run the proposal on a connected robot (hold to run) ----------
  async function updateRunBox() {
    const s = state.session, cur = s && s.current_proposal;
    // Only a safe proposal of an active session, on a page with a token, may run; the
    // robot's driver is asked for only then, once a proposal (or after a run), not at
    // every redraw: a label redraws twice, and each answer cost the server 0.9 ms.
    const may = !!token() && !!s && !!s.robot && s.state === "active" && !!cur && cur.safety === "safe";
    if (!may) { $("run-box").hidden = true; return; }
    const asked = `${s.robot} ${cur.n}`;
    if (state.driverFor !== asked) {
      state.driverFor = asked;
      try { state.driver = (await api(`/robots/${s.robot}`)).driver; } catch (_) { state.driver = null; }
    }
    $("run-box").hidden = !state.driver;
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
        state.driver = done && done.driver;
        const m = done && done.driver && done.driver.motion;
        $("run-text").textContent = m ? `Finished: ${m.state}${m.reason ? ` (${m.reason})` : ""}. Now answer below.` : `${err.message}`;
      }
    }, 200);
  }

  // The live indicator follows the page's own event stream: the session's on a session
  // page, the jobs' on the list page. A skill page has none (it shows what it loaded), so
  // it shows no indicator rather than one that stays "offline".
  function live(on) {
    $("live").hidden = false;
    $("live").classList.toggle("on", on);
    $("live-text").textContent = on ? "live" : "offline";
    $("live").title = on ? "this page updates live" : "not updating: reconnecting";
  }

  function listen() {
    const source = new EventSource(`/api/sessions/${sessionId}/events`);
    source.onopen = () => live(true);
    source.onerror = () => live(false);
    const update = () => refresh().catch((e) => { $("message").textContent = e.message; });
    // While this page's label is on its way, what is heard waits for its reply, which
    // label() draws; it refreshes after that only for news the reply cannot have had
    // (state.heard: the newest session iteration heard, Infinity for any other event).
    // A label's event is news only past the iteration the page shows: its own is not.
    const news = (iteration) => {
      if (state.busy) state.heard = Math.max(state.heard, iteration);
      else if (!state.session || iteration > state.session.iteration) update();
    };
    source.addEventListener("label", (event) => {
      const heard = JSON.parse(event.data).session;
      news(heard ? heard.iteration : Infinity);
    });
    for (const kind of ["state", "safety", "session"]) source.addEventListener(kind, () => news(Infinity));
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
          node("span", { class: `badge ${s.state === "done" ? "finished" : "active"}` }, s.state),
          ` ${s.robot || ""}`, node("br"),
          `${s.iteration} of ${s.max_iterations} answered · ${known(s)}`,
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
    // A bag: list its topics to pick one (JointState for joints, PoseStamped for poses).
    const listTopics = async () => {
      const bag = $("up-format").value === "bag" && $("up-file").files[0];
      $("up-topic-label").hidden = !bag;
      if (!bag) return;
      const form = new FormData();
      form.append("file", $("up-file").files[0]);
      try {
        const res = await fetch("/api/demonstrations/topics", { method: "POST", body: form,
          headers: { Authorization: `Bearer ${token()}` } });
        const topics = await res.json();
        if (!res.ok) throw new Error(topics.detail || res.statusText);
        $("up-topic").replaceChildren(...topics.map((t) => node("option", { value: t.topic },
          `${t.topic} (${t.type}, ${t.messages} messages)`)));
        $("up-message").textContent = "";
      } catch (err) { $("up-message").textContent = `Cannot read this bag: ${err.message}`; }
    };
    const showFields = () => {  // only the fields that apply to the chosen format
      const format = $("up-format").value;
      $("up-kind-label").hidden = !["text", "bag"].includes(format);
      $("up-arm-label").hidden = format !== "text";
      $("up-cut-label").hidden = !["bag", "human_fork"].includes(format);
      $("up-kinesthetic-label").hidden = format === "human_fork";  // a person's, not the arm's
    };
    $("up-format").addEventListener("change", showFields);
    showFields();
    $("up-format").addEventListener("change", listTopics);
    $("up-file").addEventListener("change", listTopics);
    $("upload").addEventListener("submit", async (event) => {
      event.preventDefault();
      const form = new FormData();
      form.append("file", $("up-file").files[0]);
      const format = $("up-format").value;
      form.append("format", format);
      form.append("robot", $("up-robot").value);
      if (!$("up-kind-label").hidden) form.append("kind", $("up-kind").value);
      if (!$("up-arm-label").hidden && $("up-arm").value !== "") form.append("arm", $("up-arm").value);
      if (format === "bag" && $("up-topic").value) form.append("topic", $("up-topic").value);
      if (!$("up-cut-label").hidden) {
        if ($("up-start").value !== "") form.append("start", $("up-start").value);
        if ($("up-end").value !== "") form.append("end", $("up-end").value);
      }
      if (!$("up-kinesthetic-label").hidden) {
        form.append("source", $("up-kinesthetic").checked ? "kinesthetic" : "upload");
      }
      $("up-message").textContent = "Uploading…";
      try {
        const res = await fetch("/api/demonstrations", { method: "POST", body: form,
          headers: { Authorization: `Bearer ${token()}` } });
        const demo = await res.json();
        if (!res.ok) throw new Error(demo.detail || res.statusText);
        const start = async () => {
          const session = await api("/sessions", { method: "POST",
            body: JSON.stringify({ demonstration_id: demo.id, name: demo.name }) });
          location.search = `?session=${encodeURIComponent(session.id)}`;
        };
        if (demo.placed) $("up-message").textContent = `Uploaded: ${demo.placed}.`;
        if (demo.own_check && !demo.own_check.safe) {  // every proposal near it would fail too
          const anyway = node("button", { type: "button" }, "Start the session anyway");
          anyway.addEventListener("click", () => start().catch((err) => {
            $("up-message").textContent = `Not started: ${err.message}`;
          }));
          $("up-message").replaceChildren(`Uploaded, but ${demo.own_check.advice}. `, anyway);
          return;
        }
        await start();
      } catch (err) {
        $("up-message").textContent = `Not uploaded: ${err.message}`;
      }
    });
  }

  // ---------- the big STOP (every page) ----------
  // Any Forkful page may stop, with or without a token: the header marks a stop from one
  // of this server's own pages (docs/security.md, "STOP without a token").
  async function stopEverything() {
    const box = $("stop-message");
    box.hidden = false;
    box.textContent = "Stopping…";
    try {
      const res = await api("/stop", { method: "POST", body: JSON.stringify({ emergency: false }),
                                       headers: { "X-Forkful-Stop": "1" } });
      box.textContent = `STOPPED: ${res.stopped.length ? res.stopped.join(", ") : "no robot was connected"}; feeding ${res.feeding}; plating ${res.plating}.`;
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
  window.Forkful = { $, api, node, fmt, token, params, live, onSession: null };
  if (!sessionId && params.get("skill")) $("live").hidden = true;
  if (sessionId) showSession(); else if (!params.get("skill")) showList();
})();
