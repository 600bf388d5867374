// The experimenter page: create participants, assign the protocol and the robot's case,
// follow the sessions, download the data. Every call carries the experimenter token.
"use strict";
const $ = (id) => document.getElementById(id);
let token = new URLSearchParams(location.hash.slice(1)).get("token") || sessionStorage.getItem("hrcopt-token") || "";

async function api(method, path, body) {
  const res = await fetch(path, { method, headers: { "Content-Type": "application/json", Authorization: "Bearer " + token },
    body: body === undefined ? undefined : JSON.stringify(body) });
  const doc = await res.json().catch(() => ({ detail: res.statusText }));
  if (!res.ok) throw new Error(doc.detail || res.statusText);
  return doc;
}

const times = (s) => s.split(",").map((x) => Number(x.trim()));
const link = (key) => `${location.origin}/#key=${encodeURIComponent(key)}`;

async function refresh() {
  try {
    const people = await api("GET", "/v1/admin/participants");
    $("auth-state").textContent = "token accepted"; $("auth").classList.add("hidden");
    sessionStorage.setItem("hrcopt-token", token);
    const rows = [];
    for (const p of people) for (const s of p.sessions) rows.push(`<tr><td>${p.id}</td><td>${s.position}</td><td>${s.puzzle_id} (${s.kind})</td>` +
      `<td>${s.case}${s.i1 != null ? ` (${s.i1}, ${s.i2})` : ""}</td><td>${s.status}</td><td>${s.turns}</td><td>${s.task_time_s}</td><td>${s.resumes}</td>` +
      `<td>${s.position === 1 ? `<a href="${link(p.access_key)}" target="_blank">open</a>` : ""}</td></tr>`);
    $("sessions").innerHTML = rows.join("");
    const rep = await api("GET", "/v1/admin/report");
    $("report").innerHTML = rep.sessions.map((r) => `<tr><td>${r.session_id}</td><td>${r.puzzle_id}</td><td>${r.human_actions}</td>` +
      `<td>${r.measured_case}: ${r.measured_total_s} s</td><td>${r.deduced_case}: ${r.deduced_total_s} s</td></tr>`).join("");
  } catch (e) { $("auth-state").textContent = e.message; $("auth").classList.remove("hidden"); }
}

async function download(name) {
  const res = await fetch(`/v1/admin/export/${name}`, { headers: { Authorization: "Bearer " + token } });
  if (!res.ok) { alert((await res.json()).detail); return; }
  const a = document.createElement("a"); a.href = URL.createObjectURL(await res.blob()); a.download = name; a.click();
}

$("case").onchange = () => $("model").classList.toggle("hidden", $("case").value !== "C3");
$("protocol").onchange = () => $("puzzles").classList.toggle("hidden", $("protocol").value !== "custom");
$("token-go").onclick = () => { token = $("token").value.trim(); refresh(); };
$("refresh").onclick = refresh;
$("create").onclick = async () => {
  $("error").textContent = "";
  const body = { case: $("case").value, human_times: times($("human").value), robot_times: times($("robot").value),
    turn_limit_s: Number($("limit").value) };
  if ($("delay").value.trim()) body.robot_delay_s = Number($("delay").value);
  if ($("seed").value.trim()) body.seed = Number($("seed").value);
  if (body.case === "C3") { body.i1 = Number($("i1").value); body.i2 = Number($("i2").value); }
  if ($("protocol").value === "custom") body.puzzles = $("puzzles").value.split(",").map((s) => s.trim()).filter(Boolean);
  try {
    const p = await api("POST", "/v1/admin/participants", body);
    $("created").innerHTML = `Participant <strong>${p.id}</strong>, access code <code>${p.access_key}</code>: ` +
      `<a href="${link(p.access_key)}" target="_blank">${link(p.access_key)}</a> (${p.sessions.map((s) => s.puzzle_id).join(", ")})`;
    refresh();
  } catch (e) { $("error").textContent = e.message; }
};
for (const t of ["participants", "sessions", "puzzles", "turns"]) for (const f of ["csv", "parquet"]) {
  const b = document.createElement("button"); b.textContent = `${t}.${f}`; b.onclick = () => download(`${t}.${f}`);
  $("downloads").appendChild(b); $("downloads").append(" ");
}
if (token) refresh();
