// The participant page: one session at a time, the 20 s turn clock, the robot's answer.
// All rules live on the server; this page only shows the state and sends the moves.
"use strict";
const $ = (id) => document.getElementById(id);
const ui = { key: null, session: null, state: null, selected: null, busy: false, deadline: null, timer: null, startedAt: null };

async function api(method, path, body) {
  const res = await fetch(path, {
    method, headers: { "Content-Type": "application/json", "X-Participant-Key": ui.key || "" },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const doc = await res.json().catch(() => ({ detail: res.statusText }));
  if (!res.ok) throw new Error(doc.detail || res.statusText);
  return doc;
}

function show(id) { for (const s of ["login", "overview", "game", "done"]) $(s).classList.toggle("hidden", s !== id); }
function error(msg) { $("error").textContent = msg || ""; }

function cubeEl(name, colour) {
  const el = document.createElement("div");
  el.className = "cube"; el.style.background = colour || "#888"; el.textContent = name; el.dataset.cube = name;
  return el;
}

function colourOf(name) {
  const c = ui.state.puzzle.cubes.find((c) => c.name === name);
  return c ? c.colour : "#888";
}

function renderBoard(positions) {
  const bySlot = Object.fromEntries(positions.map((p) => [p.slot, p.cube]));
  const board = $("board"); board.innerHTML = "";
  for (const slot of ui.state.puzzle.slots) {
    const el = document.createElement("div");
    el.className = "slot" + (bySlot[slot] ? " filled" : ""); el.dataset.slot = slot;
    if (bySlot[slot]) el.appendChild(cubeEl(bySlot[slot], colourOf(bySlot[slot])));
    const label = document.createElement("span"); label.className = "label"; label.textContent = "slot " + slot;
    el.appendChild(label);
    el.addEventListener("click", () => onSlot(slot));
    board.appendChild(el);
  }
  const used = new Set(positions.map((p) => p.cube));
  const free = $("free"); free.innerHTML = "";
  for (const c of ui.state.puzzle.cubes) {
    if (used.has(c.name)) continue;
    const el = cubeEl(c.name, c.colour);
    if (ui.selected === c.name) el.classList.add("selected");
    el.addEventListener("click", () => { if (!ui.busy) { ui.selected = c.name; renderBoard(positions); } });
    free.appendChild(el);
  }
}

function renderTimes() {
  $("task-time").textContent = String(Math.round(ui.state.task_time_s));
  $("turn-no").textContent = String(ui.state.next_turn);
  $("wall-time").textContent = ui.startedAt ? String(Math.round((Date.now() - ui.startedAt) / 1000)) : "0";
}

function setBusy(busy) {
  ui.busy = busy;
  $("pass").disabled = busy;
  document.body.dataset.phase = busy ? "robot" : "human";
}

function stopClock() { if (ui.timer) clearInterval(ui.timer); ui.timer = null; $("clock").textContent = "–"; }

function startClock(seconds) {
  stopClock();
  ui.deadline = Date.now() + seconds * 1000;
  const tick = () => {
    const left = Math.max(0, (ui.deadline - Date.now()) / 1000);
    $("clock").textContent = Math.ceil(left) + " s";
    $("clock").classList.toggle("low", left <= 5);
    renderTimes();
    if (left <= 0) { stopClock(); play({ timeout: true }); }
  };
  tick(); ui.timer = setInterval(tick, 200);
}

function humanTurn() {
  setBusy(false);
  renderBoard(ui.state.board.positions); renderTimes();
  startClock(ui.state.turn_time_left_s == null ? ui.state.turn_limit_s : ui.state.turn_time_left_s);
}

function finish() {
  stopClock();
  $("done-time").textContent = String(Math.round(ui.state.task_time_s));
  $("done-turns").textContent = String(ui.state.turns.length);
  show("done");
}

async function play(move) {
  if (ui.busy) return;
  setBusy(true); stopClock(); error("");
  const elapsed = ui.deadline ? Math.max(0, ui.state.turn_limit_s - (ui.deadline - Date.now()) / 1000) : null;
  const before = ui.state.board.positions.slice();
  try {
    const out = await api("POST", `/v1/sessions/${ui.session}/turns`, { turn: ui.state.next_turn, client_duration_s: elapsed, ...move });
    const t = out.turn;
    ui.selected = null; ui.state = out.state;
    if (t.cube) before.push({ slot: t.slot, cube: t.cube });
    renderBoard(before); renderTimes();
    if (t.robot_action === null) { $("robot-says").textContent = "You completed the puzzle."; finish(); return; }
    $("robot-says").textContent = t.timed_out ? "Time is up: your turn passes. The robot is thinking…" : "The robot is thinking…";
    setTimeout(() => {
      $("robot-says").textContent = "Robot: " + t.robot_says;
      document.body.dataset.robotAction = t.robot_action;
      if (ui.state.status === "finished") { renderBoard(ui.state.board.positions); finish(); }
      else humanTurn();
    }, 1000 * (t.robot_shown_after_s || 0));
  } catch (e) {
    error(e.message);
    setBusy(false);
    await openSession(ui.session, false);  // the server's state is the truth
  }
}

function onSlot(slot) {
  if (ui.busy || !ui.selected) return;
  play({ cube: ui.selected, slot });
}

async function openSession(id, doStart) {
  ui.session = id;
  ui.state = doStart ? await api("POST", `/v1/sessions/${id}/start`) : await api("GET", `/v1/sessions/${id}`);
  ui.startedAt = ui.state.started_at ? ui.state.started_at * 1000 : Date.now();
  $("puzzle-name").textContent = `${ui.state.puzzle.name} (${ui.state.puzzle.size} cubes)`;
  document.body.dataset.session = id;
  show("game");
  const last = ui.state.turns[ui.state.turns.length - 1];
  $("robot-says").textContent = last && last.robot_says ? "Robot: " + last.robot_says : "";
  if (ui.state.status === "finished") { finish(); return; }
  humanTurn();
}

async function overview() {
  const me = await api("GET", "/v1/me");
  $("who").textContent = me.id;
  const list = $("protocol"); list.innerHTML = "";
  for (const s of me.sessions) {
    const li = document.createElement("li");
    li.textContent = `${s.kind === "training" ? "Training" : "Puzzle"} (${s.puzzle_id}): ${s.status}` +
      (s.status === "finished" ? `, ${Math.round(s.task_time_s)} s` : "");
    list.appendChild(li);
  }
  const current = me.sessions.find((s) => s.id === me.current_session);
  $("start").classList.toggle("hidden", !current); $("all-done").classList.toggle("hidden", !!current);
  $("start").textContent = current && current.status === "active" ? "Resume the puzzle" : "Start the next puzzle";
  $("start").onclick = () => openSession(current.id, true).catch((e) => alert(e.message));
  show("overview");
  if (current && current.status === "active") await openSession(current.id, true);  // resume after a reload or a crash
}

async function login(key) {
  ui.key = key.trim();
  try { await overview(); location.hash = "key=" + encodeURIComponent(ui.key); }
  catch (e) { show("login"); alert(e.message); }
}

$("login-go").onclick = () => login($("key").value);
$("pass").onclick = () => play({ pass: true });
$("next").onclick = () => overview();
const fromHash = new URLSearchParams(location.hash.slice(1)).get("key");
if (fromHash) login(fromHash); else show("login");
