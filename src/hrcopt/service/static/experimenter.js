// The experimenter page: create participants, assign the protocol (the puzzles, or sessions
// of a task the server serves) and the robot's case, follow the sessions (paged), download the data. Every call carries the experimenter token;
// without one the page asks for it. A token in the link (#token=...) is kept for this tab and
// taken out of the address bar at once.
"use strict";
const $ = (id) => document.getElementById(id);
const PARTICIPANTS_PER_PAGE = 10;
const REPORT_ROWS_PER_PAGE = 20;
const view = { page: 0, total: 0, reportPage: 0, report: [], tasks: null };
const PUZZLE_CASES = ["C2", "C1", "C3"];

const fromHash = new URLSearchParams(location.hash.slice(1)).get("token");
if (fromHash) history.replaceState(null, "", location.pathname + location.search);
let token = fromHash || sessionStorage.getItem("hrcopt-token") || "";

async function api(method, path, body) {
  let res;
  try {
    res = await fetch(path, { method, headers: { "Content-Type": "application/json", Authorization: "Bearer " + token },
      body: body === undefined ? undefined : JSON.stringify(body) });
  } catch (e) {
    throw Object.assign(new Error("the server cannot be reached"), { status: 0 });
  }
  const doc = await res.json().catch(() => null);
  if (!res.ok) throw Object.assign(new Error((doc && doc.detail) || res.statusText), { status: res.status });
  return { doc, total: Number(res.headers.get("X-Total-Count") || 0) };
}

function cell(row, text) { const td = document.createElement("td"); td.textContent = text; row.appendChild(td); return td; }
const times = (s) => s.split(",").map((x) => Number(x.trim()));
const link = (key) => `${location.origin}/#key=${encodeURIComponent(key)}`;

function askForToken(message) {
  document.body.dataset.auth = "none";
  $("auth").classList.remove("hidden"); $("work").classList.add("hidden");
  $("auth-state").textContent = "";
  $("auth-error").textContent = message || "";
  $("token").focus();
}

function renderSessions(people) {
  const body = $("sessions");
  body.replaceChildren();
  for (const p of people) for (const s of p.sessions) {
    const tr = document.createElement("tr");
    cell(tr, p.id); cell(tr, String(s.position)); cell(tr, `${s.puzzle_id} (${s.kind})`);
    cell(tr, s.case + (s.i1 != null ? ` (${s.i1}, ${s.i2})` : "")); cell(tr, s.status); cell(tr, String(s.turns));
    cell(tr, String(s.task_time_s)); cell(tr, String(s.resumes));
    const td = cell(tr, "");
    if (s.position === 1) {
      const a = document.createElement("a");
      a.href = link(p.access_key); a.target = "_blank"; a.rel = "noopener"; a.textContent = "open";
      td.appendChild(a);
    }
    body.appendChild(tr);
  }
  const pages = Math.max(1, Math.ceil(view.total / PARTICIPANTS_PER_PAGE));
  $("page").textContent = `page ${view.page + 1} of ${pages} (${view.total} participants)`;
  $("prev").disabled = view.page === 0; $("next").disabled = view.page + 1 >= pages;
}

function renderReport() {
  const body = $("report");
  body.replaceChildren();
  const start = view.reportPage * REPORT_ROWS_PER_PAGE;
  for (const r of view.report.slice(start, start + REPORT_ROWS_PER_PAGE)) {
    const tr = document.createElement("tr");
    cell(tr, r.session_id); cell(tr, r.puzzle_id); cell(tr, r.human_actions);
    cell(tr, `${r.measured_case}: ${r.measured_total_s} s`); cell(tr, `${r.deduced_case}: ${r.deduced_total_s} s`);
    body.appendChild(tr);
  }
  const pages = Math.max(1, Math.ceil(view.report.length / REPORT_ROWS_PER_PAGE));
  $("report-page").textContent = `page ${view.reportPage + 1} of ${pages} (${view.report.length} sessions)`;
  $("report-prev").disabled = view.reportPage === 0; $("report-next").disabled = view.reportPage + 1 >= pages;
}

async function refresh() {
  if (!token) { askForToken(); return; }
  try {
    const { doc: people, total } = await api("GET", `/v1/admin/participants?limit=${PARTICIPANTS_PER_PAGE}&offset=${view.page * PARTICIPANTS_PER_PAGE}`);
    view.total = total;
    sessionStorage.setItem("hrcopt-token", token);
    document.body.dataset.auth = "ok";
    $("auth-state").textContent = "token accepted";
    $("auth").classList.add("hidden"); $("work").classList.remove("hidden");
    $("error").textContent = "";
    renderSessions(people);
    if (view.tasks === null) { view.tasks = (await api("GET", "/v1/admin/tasks")).doc; renderTasks(); }
    view.report = (await api("GET", "/v1/admin/report")).doc.sessions;
    renderReport();
  } catch (e) {
    if (e.status === 401) { sessionStorage.removeItem("hrcopt-token"); askForToken(e.message); }
    else $("error").textContent = e.message;  // e.g. the database is locked, read-only or damaged
  }
}

function options(select, names, chosen) {
  select.replaceChildren();
  for (const n of names) {
    const o = document.createElement("option"); o.value = n; o.textContent = n; o.selected = n === chosen; select.appendChild(o);
  }
}

function renderTasks() {
  for (const t of view.tasks) {
    const o = document.createElement("option"); o.value = t.task; o.textContent = `task ${t.task}`; $("task").appendChild(o);
  }
}

// A task's participant: its metric sets (the file's default first chosen), a number of sessions,
// no puzzle protocol and no puzzle durations (the task's own).
function onTask() {
  const task = view.tasks.find((t) => t.task === $("task").value);
  options($("case"), task ? task.metric_sets : PUZZLE_CASES, task ? task.metrics : "C2");
  $("puzzle-fields").classList.toggle("hidden", !!task); $("sessions-field").classList.toggle("hidden", !task);
  $("model").classList.toggle("hidden", !!task || $("case").value !== "C3");
}

async function download(name) {
  const query = name.startsWith("participants.") && $("with-keys").checked ? "?access_keys=true" : "";
  const res = await fetch(`/v1/admin/export/${name}${query}`, { headers: { Authorization: "Bearer " + token } });
  if (!res.ok) { $("error").textContent = ((await res.json().catch(() => null)) || {}).detail || res.statusText; return; }
  const a = document.createElement("a"); a.href = URL.createObjectURL(await res.blob()); a.download = name; a.click();
}

$("case").onchange = () => $("model").classList.toggle("hidden", !!$("task").value || $("case").value !== "C3");
$("task").onchange = onTask;
$("protocol").onchange = () => $("puzzles").classList.toggle("hidden", $("protocol").value !== "custom");
$("token-form").addEventListener("submit", (e) => { e.preventDefault(); token = $("token").value.trim(); view.page = 0; refresh(); });
$("refresh").onclick = refresh;
$("prev").onclick = () => { view.page = Math.max(0, view.page - 1); refresh(); };
$("next").onclick = () => { view.page += 1; refresh(); };
$("report-prev").onclick = () => { view.reportPage = Math.max(0, view.reportPage - 1); renderReport(); };
$("report-next").onclick = () => { view.reportPage += 1; renderReport(); };
$("create-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  $("error").textContent = "";
  const body = { case: $("case").value, turn_limit_s: Number($("limit").value) };
  if ($("delay").value.trim()) body.robot_delay_s = Number($("delay").value);
  if ($("task").value) {  // the task's robot models its human by the task's behaviour
    body.task = $("task").value; body.sessions = Number($("task-sessions").value);
  } else {
    body.human_times = times($("human").value); body.robot_times = times($("robot").value);
    if ($("seed").value.trim()) body.seed = Number($("seed").value);
    if (body.case === "C3") { body.i1 = Number($("i1").value); body.i2 = Number($("i2").value); }
    if ($("protocol").value === "custom") body.puzzles = $("puzzles").value.split(",").map((s) => s.trim()).filter(Boolean);
  }
  try {
    const { doc: p } = await api("POST", "/v1/admin/participants", body);
    const out = $("created");
    out.replaceChildren();
    const strong = document.createElement("strong"); strong.textContent = p.id;
    const code = document.createElement("code"); code.textContent = p.access_key;
    const a = document.createElement("a"); a.href = link(p.access_key); a.target = "_blank"; a.rel = "noopener"; a.textContent = link(p.access_key);
    out.append("Participant ", strong, ", access code ", code, ": ", a, ` (${p.sessions.map((s) => s.puzzle_id).join(", ")})`);
    view.page = Math.max(0, Math.ceil((view.total + 1) / PARTICIPANTS_PER_PAGE) - 1);  // the new one is last
    refresh();
  } catch (err) { $("error").textContent = err.message; }
});
for (const t of ["participants", "sessions", "puzzles", "turns"]) for (const f of ["csv", "parquet"]) {
  const b = document.createElement("button"); b.type = "button"; b.textContent = `${t}.${f}`; b.onclick = () => download(`${t}.${f}`);
  $("downloads").appendChild(b); $("downloads").append(" ");
}
refresh();
