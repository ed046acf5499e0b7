// AdaptPNP dashboard: plain JavaScript, no build step, no CDN. Talks to the gateway's public API (/v1/...) and
// its read-only dashboard views (/dashboard/api/...). With API keys on, the key typed in the header is kept in
// localStorage and sent as "Authorization: Bearer <key>" on every request, the event streams included (they are
// read with fetch(), since EventSource cannot send headers); images are fetched the same way and shown as blobs.
"use strict";

const KEY = "adaptpnp.apiKey";
const TERMINAL = ["succeeded", "failed", "cancelled"];
const KINDS = ["plan", "sample", "select", "execute", "reflect"];
let streams = [];
let paperCache = null;

// ---------------------------------------------------------------- plumbing
function apiKey() { return localStorage.getItem(KEY) || ""; }
function authHeaders(extra) {
  const h = Object.assign({}, extra || {});
  const k = apiKey();
  if (k) h["Authorization"] = "Bearer " + k;
  return h;
}
async function api(path, opts) {
  opts = opts || {};
  const r = await fetch(path, Object.assign({}, opts, { headers: authHeaders(opts.headers) }));
  if (!r.ok) {
    let detail = r.statusText;
    try { detail = (await r.json()).detail || detail; } catch (_) { /* not JSON */ }
    throw new Error(`${r.status}: ${detail}`);
  }
  return r.json();
}
function loadImage(img, path) {
  fetch(path, { headers: authHeaders() })
    .then((r) => { if (!r.ok) throw new Error(`${r.status}`); return r.blob(); })
    .then((b) => { img.src = URL.createObjectURL(b); img.dataset.loaded = "1"; })
    .catch((e) => { img.alt = `could not load ${path}: ${e.message}`; img.dataset.loaded = "error"; });
  return img;
}
function banner(text) {
  const b = document.getElementById("banner");
  b.textContent = text || "";
  b.classList.toggle("hidden", !text);
}
function sleep(ms) { return new Promise((r) => setTimeout(r, ms)); }

// Server-sent events over fetch. once: stop when the server ends the stream (a task's stream ends with the task).
function sse(path, onEvent, once) {
  const ctrl = new AbortController();
  let stopped = false;
  let last = null;
  (async () => {
    let delay = 500;
    while (!stopped) {
      try {
        const h = authHeaders({ Accept: "text/event-stream" });
        if (last) h["Last-Event-ID"] = last;
        const r = await fetch(path, { headers: h, signal: ctrl.signal });
        if (r.status === 401) { banner("The gateway wants an API key: type it at the top right."); return; }
        if (!r.ok) throw new Error(`${r.status}`);
        const reader = r.body.getReader();
        const dec = new TextDecoder();
        let buf = "";
        for (;;) {
          const { value, done } = await reader.read();
          if (done) break;
          buf += dec.decode(value, { stream: true });
          let i;
          while ((i = buf.indexOf("\n\n")) >= 0) {
            const chunk = buf.slice(0, i);
            buf = buf.slice(i + 2);
            const ev = { type: "message", data: "", id: null };
            for (const line of chunk.split("\n")) {
              if (line.startsWith(":")) continue;
              const [field, ...rest] = line.split(":");
              const val = rest.join(":").replace(/^ /, "");
              if (field === "event") ev.type = val;
              else if (field === "data") ev.data += val;
              else if (field === "id") ev.id = val;
            }
            if (!ev.data) continue;
            if (ev.id) last = ev.id;
            try { onEvent(ev.type, JSON.parse(ev.data)); } catch (e) { console.error(e); }
          }
        }
        if (once) return;
        delay = 500;
      } catch (e) {
        if (stopped) return;
      }
      await sleep(delay);
      delay = Math.min(delay * 2, 10000);
    }
  })();
  const s = { close() { stopped = true; ctrl.abort(); } };
  streams.push(s);
  return s;
}

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === null || v === undefined || v === false) continue;
    if (k === "class") e.className = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else if (k === "testid") e.dataset.testid = v;
    else e.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return e;
}
function badge(status) { return el("span", { class: `badge ${status}`, testid: "status" }, status); }
function fmt(v, digits) { return v === null || v === undefined ? "-" : Number(v).toFixed(digits); }
function when(iso) { return iso ? new Date(iso).toLocaleString() : "-"; }
function artifact(taskId, name) { return `/dashboard/api/tasks/${encodeURIComponent(taskId)}/artifacts/${encodeURIComponent(name)}`; }

// ---------------------------------------------------------------- task list
function listPage(view) {
  let rows = [];
  const status = el("select", { testid: "filter-status" },
    el("option", { value: "" }, "any status"), ...["queued", "running", ...TERMINAL].map((s) => el("option", { value: s }, s)));
  const bench = el("select", { testid: "filter-benchmark" }, el("option", { value: "" }, "any benchmark"));
  const text = el("input", { placeholder: "search instruction or id", testid: "filter-text" });
  const count = el("span", { class: "muted" });
  const body = el("tbody", { testid: "task-rows" });
  api("/v1/benchmarks").then((b) => b.benchmarks.forEach((x) => bench.append(el("option", { value: x.name }, x.name)))).catch(() => {});
  function draw() {
    const q = text.value.trim().toLowerCase();
    const shown = rows.filter((r) => (!status.value || r.status === status.value)
      && (!bench.value || r.benchmark === bench.value)
      && (!q || `${r.id} ${r.instruction}`.toLowerCase().includes(q)));
    count.textContent = `${shown.length} of ${rows.length} tasks (live)`;
    body.replaceChildren(...shown.map((r) => el("tr", { class: "row", testid: "task-row", "data-task": r.id, onclick: () => { location.hash = `#/task/${r.id}`; } },
      el("td", {}, badge(r.status)),
      el("td", {}, r.instruction),
      el("td", {}, r.benchmark ? `${r.benchmark} #${r.seed}` : `custom #${r.seed}`),
      el("td", {}, r.attempt),
      el("td", {}, r.success === null ? (r.error_code || "-") : (r.success ? "reached" : (r.error_code || "missed"))),
      el("td", {}, r.position_error_m === null ? "-" : `${fmt(r.position_error_m * 100, 1)} cm / ${fmt(r.orientation_error_deg, 1)}°`),
      el("td", { class: "muted" }, when(r.created_at)),
      el("td", { class: "mono muted" }, r.id.slice(0, 8)))));
  }
  [status, bench].forEach((s) => s.addEventListener("change", draw));
  text.addEventListener("input", draw);
  view.replaceChildren(
    el("h1", {}, "Tasks"),
    el("div", { class: "filters" }, status, bench, text, count),
    el("table", {}, el("thead", {}, el("tr", {}, ...["status", "instruction", "scene", "attempt", "outcome", "final error", "created", "id"].map((h) => el("th", {}, h)))), body));
  sse("/dashboard/api/tasks/stream", (type, data) => { if (type === "tasks") { rows = data.tasks; banner(""); draw(); } }, false);
}

// ---------------------------------------------------------------- task page
function taskPage(view, taskId) {
  const events = el("ol", { class: "mono muted", testid: "event-log" });
  const body = el("div", {}, el("p", { class: "muted" }, "loading..."));
  view.replaceChildren(body);
  let pending = null;
  let lastView = null;
  async function refresh() {
    pending = null;
    try {
      lastView = await api(`/dashboard/api/tasks/${encodeURIComponent(taskId)}`);
      banner("");
      renderTask(body, lastView, events);
    } catch (e) { banner(`task ${taskId}: ${e.message}`); }
  }
  function soon() { if (!pending) pending = setTimeout(refresh, 250); }
  refresh();
  sse(`/v1/tasks/${encodeURIComponent(taskId)}/events`, (type, ev) => {
    events.prepend(el("li", {}, `${new Date(ev.time).toLocaleTimeString()} ${type}${ev.data && ev.data.kind ? " " + ev.data.kind : ""}${ev.data && ev.data.message ? ": " + ev.data.message : ""}`));
    soon();
  }, true);
}

function resultCard(v) {
  const t = v.task, r = t.result, tol = (v.target && v.target.tolerances) || {};
  const rows = [];
  if (r) {
    rows.push(el("tr", {}, el("td", {}, "outcome"), el("td", { class: r.success ? "pass" : "fail", testid: "outcome" }, r.success ? "target reached" : "target not reached")));
    if (r.position_error_m !== null && r.position_error_m !== undefined) {
      const ok = tol.position_m === undefined || r.position_error_m <= tol.position_m;
      rows.push(el("tr", { testid: "position-error" }, el("td", {}, "position error"), el("td", { class: ok ? "pass" : "fail" },
        `${fmt(r.position_error_m * 100, 2)} cm`, el("span", { class: "muted" }, tol.position_m !== undefined ? ` (tolerance ${fmt(tol.position_m * 100, 1)} cm)` : ""))));
    }
    if (r.orientation_error_deg !== null && r.orientation_error_deg !== undefined) {
      const ok = tol.orientation_deg === undefined || r.orientation_error_deg <= tol.orientation_deg;
      rows.push(el("tr", { testid: "orientation-error" }, el("td", {}, "orientation error"), el("td", { class: ok ? "pass" : "fail" },
        `${fmt(r.orientation_error_deg, 1)}°`, el("span", { class: "muted" }, tol.orientation_deg !== undefined ? ` (tolerance ${fmt(tol.orientation_deg, 1)}°)` : ""))));
    }
    if (r.in_region !== null && r.in_region !== undefined) rows.push(el("tr", {}, el("td", {}, "in region"), el("td", { class: r.in_region ? "pass" : "fail" }, String(r.in_region))));
    rows.push(el("tr", {}, el("td", {}, "replans"), el("td", {}, r.replans)));
    rows.push(el("tr", {}, el("td", {}, "message"), el("td", {}, r.message)));
  }
  return el("div", { class: "card", testid: "result" },
    el("h2", {}, "Result"),
    r ? el("table", { class: "metrics" }, el("tbody", {}, rows)) : el("p", { class: "muted" }, `not finished (${t.status})`),
    t.error ? el("div", { class: "error", testid: "task-error" }, `${t.error.code}: ${t.error.message}`) : null);
}

function jobChip(j) {
  const step = j.step_index === null ? "" : ` step ${j.step_index}`;
  return el("div", { class: `job ${j.status}`, testid: "job-chip", "data-kind": j.kind, "data-status": j.status, title: j.error ? `${j.error.code}: ${j.error.message}` : j.id },
    el("div", { class: "kind" }, `${j.kind}${step}`),
    el("div", { class: "muted" }, `${j.status}${j.duration_s !== null ? " · " + fmt(j.duration_s, 2) + " s" : ""}${j.runs > 1 ? " · run " + j.runs : ""}`));
}

function candidatesBlock(taskId, sample, select) {
  const cands = (sample.summary.candidates || []);
  const chosen = select && select.summary ? select.summary.index : null;
  const grid = el("div", { class: "candidates", testid: "candidates" });
  const box = el("details", { testid: "candidates-toggle" },
    el("summary", {}, `${cands.length} rendered candidates of ${sample.summary.n_feasible ?? "?"} feasible / ${sample.summary.n_sampled ?? "?"} sampled${chosen !== null && chosen !== undefined ? `; chose #${chosen}` : ""}`),
    grid);
  box.addEventListener("toggle", () => {
    if (!box.open || grid.childElementCount) return;
    for (const c of cands) {
      const img = el("img", { alt: `candidate ${c.index}` });
      if (c.image) loadImage(img, artifact(taskId, c.image));
      grid.append(el("div", { class: `candidate${c.index === chosen ? " chosen" : ""}`, testid: "candidate", "data-chosen": c.index === chosen ? "1" : "0" },
        img,
        el("div", {}, el("b", {}, `#${c.index}`), c.index === chosen ? " ★ chosen" : "", ` score ${fmt(c.score, 3)}`),
        el("div", { class: "muted" }, c.pose ? `(${c.pose.position.map((x) => fmt(x, 3)).join(", ")}) yaw ${fmt(c.pose.yaw_deg, 1)}°` : "")));
    }
  });
  return el("div", {}, select && select.summary && select.summary.reasoning ? el("div", { class: "muted" }, `selector: ${select.summary.reasoning}`) : null, box);
}

function attemptBlock(v, attempt, jobs) {
  const taskId = v.task.id;
  const status = jobs.some((j) => j.status === "failed") ? "failed" : jobs.some((j) => j.status === "running" || j.status === "queued") ? "running" : "succeeded";
  const plan = jobs.find((j) => j.kind === "plan");
  const reflect = jobs.find((j) => j.kind === "reflect");
  const labels = plan && plan.summary.plan ? plan.summary.plan : [];
  const steps = [];
  labels.forEach((label, i) => {
    const sj = jobs.filter((j) => j.step_index === i);
    const sample = sj.find((j) => j.kind === "sample");
    const select = sj.find((j) => j.kind === "select");
    const exec = sj.find((j) => j.kind === "execute");
    const parts = [el("h3", {}, `step ${i}: ${label}`)];
    if (sample && sample.summary && sample.summary.candidates) parts.push(candidatesBlock(taskId, sample, select));
    if (exec && exec.status !== "queued" && exec.summary && "success" in exec.summary) {
      parts.push(el("div", { class: exec.summary.success ? "pass" : "fail" },
        `execute: ${exec.summary.success ? "reached the sub-goal" : "failed"}; error to sub-goal ${exec.summary.position_error_m === null || exec.summary.position_error_m === undefined ? "-" : fmt(exec.summary.position_error_m * 100, 1) + " cm"} / ${fmt(exec.summary.orientation_error_deg, 1)}°, ${exec.summary.actions} actions, ${fmt(exec.summary.sim_time_s, 1)} s simulated`));
      if (exec.summary.target) parts.push(el("div", { class: "muted" }, `target: ${exec.summary.target}`));
    }
    for (const j of sj) if (j.error) parts.push(el("div", { class: "error", testid: "job-error" }, `${j.kind} step ${i}: ${j.error.code}: ${j.error.message}`));
    steps.push(el("div", { testid: "step" }, parts));
  });
  const planErrors = jobs.filter((j) => j.error && j.step_index === null && j.kind !== "reflect");
  const skeleton = v.plans[String(attempt)];
  const obsName = plan && plan.summary.observation;
  const obs = obsName ? loadImage(el("img", { alt: `attempt ${attempt} observation`, testid: "observation-img" }), artifact(taskId, obsName)) : null;
  const topName = plan && plan.summary.observation_top;
  const top = topName ? loadImage(el("img", { alt: `attempt ${attempt} top view`, testid: "observation-top-img" }), artifact(taskId, topName)) : null;
  return el("div", { class: `attempt ${status}`, testid: "attempt", "data-attempt": attempt },
    el("h2", {}, `Attempt ${attempt}${attempt > 0 ? " (replan " + attempt + ")" : ""} `, badge(status)),
    el("div", { class: "timeline", testid: "timeline" }, jobs.map(jobChip)),
    el("div", { class: "grid" },
      el("div", { class: "observation" }, obs, top, el("div", { class: "muted" }, top ? "observation when planning (scene and top views)" : "observation when planning")),
      el("div", {},
        labels.length ? el("div", {}, el("b", {}, "plan skeleton"), plan.summary.backend ? el("span", { class: "muted" }, ` (${plan.summary.backend})`) : null,
          el("ol", { class: "skeleton", testid: "skeleton" }, labels.map((l) => el("li", {}, l)))) : el("p", { class: "muted" }, plan ? `planning (${plan.status})` : "waiting for a plan"),
        plan && plan.summary.reasoning ? el("details", {}, el("summary", {}, "planner reasoning"), el("p", {}, plan.summary.reasoning)) : null,
        skeleton ? el("details", {}, el("summary", {}, "full plan (JSON)"), el("pre", { class: "mono" }, JSON.stringify(skeleton, null, 1))) : null,
        planErrors.map((j) => el("div", { class: "error", testid: "job-error" }, `${j.kind}: ${j.error.code}: ${j.error.message}`)),
        steps,
        reflect && reflect.summary && (reflect.summary.cause || reflect.summary.reflection_skipped) ? el("div", { class: "reflection", testid: "reflection" },
          el("b", {}, "reflection: "), reflect.summary.cause || reflect.summary.reflection_skipped,
          reflect.summary.advice ? el("div", {}, el("b", {}, "advice: "), reflect.summary.advice) : null) : null)));
}

function replayCard(v) {
  const img = el("img", { alt: "replay", testid: "replay-img", class: "hidden" });
  const note = el("div", { class: "muted" }, v.has_motion ? "The arm and objects as recorded by the executor, step by step." : "No step executed yet.");
  const button = el("button", { testid: "replay-button", disabled: !v.has_motion, onclick: () => {
    note.textContent = "rendering the replay (a few seconds)...";
    loadImage(img, `/dashboard/api/tasks/${encodeURIComponent(v.task.id)}/replay?n=${v.jobs.length}`);
    img.onload = () => { img.classList.remove("hidden"); note.textContent = "Replay of the recorded motion (animated GIF)."; };
  } }, "Play replay");
  const rrd = v.artifacts.find((a) => a.endsWith(".rrd"));
  return el("div", { class: "card replay" }, el("h2", {}, "Replay"), button, note, img,
    rrd ? el("p", {}, "Rerun recording: ", el("a", { href: "#", onclick: (e) => { e.preventDefault(); download(artifact(v.task.id, rrd), rrd); } }, rrd), el("span", { class: "muted" }, " (open with `rerun " + rrd + "`)")) : null);
}

function download(path, name) {
  fetch(path, { headers: authHeaders() }).then((r) => r.blob()).then((b) => {
    const a = el("a", { href: URL.createObjectURL(b), download: name });
    document.body.append(a); a.click(); a.remove();
  });
}

function renderTask(body, v, events) {
  const t = v.task;
  const byAttempt = {};
  for (const j of v.jobs) (byAttempt[j.attempt] = byAttempt[j.attempt] || []).push(j);
  const attempts = Object.keys(byAttempt).map(Number).sort((a, b) => a - b);
  const openCandidates = [...body.querySelectorAll("details[data-testid=candidates-toggle]")].map((d) => d.open);
  const replayShown = body.querySelector("[data-testid=replay-img]:not(.hidden)");
  body.replaceChildren(
    el("h1", {}, t.instruction, " ", badge(t.status)),
    el("p", { class: "muted" }, `${t.benchmark ? "benchmark " + t.benchmark : "custom scene"} · seed ${t.seed} · attempt ${t.attempt} of at most ${t.options.max_replans + 1} · created ${when(t.created_at)} · `, el("span", { class: "mono", testid: "task-id" }, t.id)),
    el("div", { class: "grid" },
      el("div", {}, resultCard(v), replayShown ? replayShown.closest(".card") : replayCard(v),
        el("div", { class: "card" }, el("h2", {}, "Events"), events)),
      el("div", { testid: "attempts" }, attempts.map((a) => attemptBlock(v, a, byAttempt[a])))));
  body.querySelectorAll("details[data-testid=candidates-toggle]").forEach((d, i) => { if (openCandidates[i]) d.open = true; });
}

// ---------------------------------------------------------------- submit
function submitPage(view) {
  const bench = el("select", { name: "benchmark", testid: "submit-benchmark" });
  const instruction = el("input", { name: "instruction", testid: "submit-instruction", style: "width:100%" });
  const seed = el("input", { name: "seed", type: "number", value: "0", min: "0", testid: "submit-seed" });
  const replans = el("input", { type: "number", value: "3", min: "0", max: "10", testid: "submit-replans" });
  const candidates = el("input", { type: "number", value: "64", min: "1", max: "4096", testid: "submit-candidates" });
  const subgoals = el("select", {}, el("option", { value: "pose" }, "pose (the method)"), el("option", { value: "keypoint" }, "keypoint (w/o pose ablation)"));
  const mode = el("select", { testid: "submit-mode" }, el("option", { value: "benchmark" }, "benchmark task"), el("option", { value: "custom" }, "custom scene (JSON)"));
  const spec = el("textarea", { placeholder: "a SceneSpec as JSON (see openapi/gateway.yaml, CustomScene)", testid: "submit-spec" });
  const status = el("p", { class: "muted", testid: "submit-status" });
  const known = {};
  api("/v1/benchmarks").then((b) => {
    for (const x of b.benchmarks) { known[x.name] = x; bench.append(el("option", { value: x.name }, `${x.name} (${x.kind})`)); }
    instruction.value = (known[bench.value] || {}).instruction || "";
  }).catch((e) => banner(`benchmarks: ${e.message}`));
  bench.addEventListener("change", () => { instruction.value = (known[bench.value] || {}).instruction || ""; });
  const benchRow = [el("label", {}, "benchmark"), bench];
  const specRow = [el("label", {}, "scene spec"), spec];
  function toggle() { const custom = mode.value === "custom"; benchRow.concat(specRow).forEach((e) => e.classList.toggle("hidden", false)); benchRow.forEach((e) => e.classList.toggle("hidden", custom)); specRow.forEach((e) => e.classList.toggle("hidden", !custom)); }
  mode.addEventListener("change", toggle);
  const form = el("form", { class: "card", testid: "submit-form", onsubmit: async (e) => {
    e.preventDefault();
    const body = { instruction: instruction.value.trim(), options: { max_replans: Number(replans.value), n_candidates: Number(candidates.value), subgoals: subgoals.value } };
    try {
      if (mode.value === "custom") { body.scene = { spec: JSON.parse(spec.value) }; body.options.seed = Number(seed.value); }
      else body.scene = { benchmark: bench.value, seed: Number(seed.value) };
    } catch (err) { status.textContent = `the scene spec is not valid JSON: ${err.message}`; return; }
    status.textContent = "submitting...";
    try {
      const r = await api("/v1/tasks", { method: "POST", body: JSON.stringify(body), headers: { "Content-Type": "application/json" } });
      location.hash = `#/task/${r.task_id}`;
    } catch (err) { status.textContent = `refused: ${err.message}`; }
  } },
    el("div", { class: "form" }, el("label", {}, "scene"), mode, ...benchRow, ...specRow,
      el("label", {}, "instruction"), instruction, el("label", {}, "seed"), seed,
      el("label", {}, "max replans"), replans, el("label", {}, "candidates per step"), candidates,
      el("label", {}, "sub-goals"), subgoals,
      el("span", {}), el("button", { type: "submit", testid: "submit-button" }, "Submit task")),
    status);
  view.replaceChildren(el("h1", {}, "Submit a task"), form);
  toggle();
}

// ---------------------------------------------------------------- benchmark
async function benchPage(view) {
  const input = el("input", { type: "file", accept: ".json,application/json", multiple: true, testid: "bench-file" });
  const out = el("div", { testid: "bench-table" }, el("p", { class: "muted" }, "Choose one or more results.json files written by `adaptpnp bench`."));
  view.replaceChildren(el("h1", {}, "Benchmark results beside the paper"), el("div", { class: "card" }, input), out);
  if (!paperCache) paperCache = await (await fetch("/dashboard/static/paper.json")).json();
  input.addEventListener("change", async () => {
    const runs = [];
    for (const f of input.files) {
      try { runs.push({ name: f.name, results: JSON.parse(await f.text()) }); } catch (e) { banner(`${f.name}: not JSON (${e.message})`); }
    }
    out.replaceChildren(benchTable(paperCache, runs));
  });
}

function benchTable(paper, runs) {
  const order = paper.task_order;
  const tasks = [...new Set(runs.flatMap((r) => r.results.tasks_run || Object.keys(r.results.tasks || {})))]
    .sort((a, b) => (order.indexOf(a) < 0 ? 99 : order.indexOf(a)) - (order.indexOf(b) < 0 ? 99 : order.indexOf(b)));
  const cols = tasks.length ? tasks : order;
  const rows = [];
  const paperRows = Object.entries(paper.table_ii).concat(Object.entries(paper.table_iv).filter(([k]) => k !== "AdaptPNP"));
  for (const [name, cells] of paperRows) {
    rows.push(el("tr", { testid: "paper-row" }, el("td", {}, `${name} (paper)`), cols.map((t) => el("td", {}, t in cells ? `${cells[t]}/${paper.trials}` : "-"))));
  }
  for (const r of runs) {
    const res = r.results, per = res.tasks || {};
    const label = `measured: ${res.method || "adaptpnp"}, ${res.planner || "?"} planner${res.ablation ? ", " + res.ablation : ""} (${r.name})`;
    rows.push(el("tr", { class: "ours", testid: "ours-row" }, el("td", {}, label),
      cols.map((t) => el("td", {}, per[t] ? `${per[t].successes}/${per[t].trials}${per[t].errored ? ` (${per[t].errored} errored)` : ""}` : "-"))));
  }
  return el("table", {}, el("thead", {}, el("tr", {}, el("th", {}, ""), cols.map((t) => el("th", {}, paper.task_labels[t] || t)))), el("tbody", {}, rows));
}

// ---------------------------------------------------------------- router
function route() {
  streams.forEach((s) => s.close());
  streams = [];
  banner("");
  const view = document.getElementById("view");
  const h = location.hash || "#/";
  if (h.startsWith("#/task/")) taskPage(view, decodeURIComponent(h.slice(7)));
  else if (h === "#/submit") submitPage(view);
  else if (h === "#/bench") benchPage(view);
  else listPage(view);
}

document.getElementById("api-key").value = apiKey();
document.getElementById("key-form").addEventListener("submit", (e) => {
  e.preventDefault();
  const v = document.getElementById("api-key").value.trim();
  if (v) localStorage.setItem(KEY, v); else localStorage.removeItem(KEY);
  route();
});
window.addEventListener("hashchange", route);
route();
