// The participant page: one session at a time, the turn clock, the robot's answer.
// All rules live on the server (the turn's deadline too); this page shows the state, sends the
// moves, and works with the keyboard alone: cubes and slots are buttons (Tab, Enter or Space,
// Escape puts a chosen cube back). A session of a task (not the puzzle) shows the task's state
// (units done, flags) and the human's possible actions as buttons. The server cannot be reached: "Connection lost, retrying"
// and the same request again (a turn carries its number, so a retry never records it twice; a busy answer's receipt goes
// with it, so the move keeps the time the server first received it). The server is the clock: the turn's clock counts
// down to the deadline the server gave, and keeps counting while a move is retried.
"use strict";
const $ = (id) => document.getElementById(id);
const ui = { key: null, session: null, state: null, selected: null, busy: false, deadline: null, timer: null, startedAt: null,
  warned: false };
// the pause before each retry: the server says "Retry-After: 1"
const RETRY_MS = [250, 500, 1000];
// a "time is up" is sent this long after the page's deadline, which is never before the server's
const TIMEOUT_MARGIN_MS = 250;
const HISTORY = 5;
const LOW_S = 5;  // seconds left in a turn when the clock warns

class HttpError extends Error {
  constructor(status, detail, doc) { super(detail); this.status = status; this.doc = doc || {}; }
}

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

async function request(method, path, body) {
  let res;
  try {
    res = await fetch(path, {
      method, headers: { "Content-Type": "application/json", "X-Participant-Key": ui.key || "" },
      body: body === undefined ? undefined : JSON.stringify(body),
    });
  } catch (e) {
    throw new HttpError(0, "connection lost");
  }
  const doc = await res.json().catch(() => ({ detail: res.statusText }));
  if (!res.ok) throw new HttpError(res.status, doc.detail || res.statusText, doc);
  return doc;
}

function connection(lost, detail) {
  $("connection").classList.toggle("hidden", !lost);
  // a busy or unavailable study (503) in the participant's words: what the server says is for the experimenter
  $("connection").textContent = lost ? (detail ? "The study is busy for a moment, retrying…" : "Connection lost, retrying…") : "";
  document.body.dataset.connection = lost ? "lost" : "ok";
}

// Retried while the server cannot be reached or is busy (503); the turn clock keeps running.
async function api(method, path, body) {
  for (let attempt = 0; ; attempt++) {
    try {
      const doc = await request(method, path, body);
      connection(false);
      return doc;
    } catch (e) {
      if (e.status !== 0 && e.status !== 503) { connection(false); throw e; }
      connection(true, e.status === 503 ? e.message : null);
      if (e.doc.receipt && body) body = { ...body, receipt: e.doc.receipt };  // the move keeps its time
      await sleep(RETRY_MS[Math.min(attempt, RETRY_MS.length - 1)]);
    }
  }
}

function show(id) {
  for (const s of ["login", "overview", "game", "done"]) $(s).classList.toggle("hidden", s !== id);
  if (id !== "game") document.body.dataset.phase = id;
}
function error(msg) { $("error").textContent = msg || ""; }
function say(text) { $("robot-says").textContent = text || ""; }

function cubeOf(name) { return ui.state.puzzle.cubes.find((c) => c.name === name); }

function paint(el, cube) {
  el.style.backgroundColor = cube.colour;
  el.style.color = cube.label_colour;  // black or white: the higher contrast (at least 4.5:1)
}

function renderBoard(positions, focus) {
  const bySlot = Object.fromEntries(positions.map((p) => [p.slot, p.cube]));
  const board = $("board");
  board.replaceChildren();
  for (const slot of ui.state.puzzle.slots) {
    const el = document.createElement("button");
    el.type = "button"; el.className = "slot" + (bySlot[slot] ? " filled" : ""); el.dataset.slot = slot;
    el.setAttribute("aria-label", bySlot[slot] ? `slot ${slot}: ${bySlot[slot]} cube` : `slot ${slot}, empty`);
    el.disabled = ui.busy || !!bySlot[slot] || !ui.selected;
    if (bySlot[slot]) {
      const cube = document.createElement("span");
      cube.className = "cube"; cube.textContent = bySlot[slot]; cube.dataset.cube = bySlot[slot];
      paint(cube, cubeOf(bySlot[slot]));
      el.appendChild(cube);
    }
    const label = document.createElement("span");
    label.className = "label"; label.textContent = "slot " + slot;
    el.appendChild(label);
    el.addEventListener("click", () => onSlot(slot));
    board.appendChild(el);
  }
  const used = new Set(positions.map((p) => p.cube));
  const free = $("free");
  free.replaceChildren();
  for (const c of ui.state.puzzle.cubes) {
    if (used.has(c.name)) continue;
    const el = document.createElement("button");
    el.type = "button"; el.className = "cube"; el.textContent = c.name; el.dataset.cube = c.name;
    el.setAttribute("aria-label", `${c.name} cube`);
    el.setAttribute("aria-pressed", String(ui.selected === c.name));
    el.disabled = ui.busy;
    paint(el, c);
    el.addEventListener("click", () => onCube(c.name));
    free.appendChild(el);
  }
  $("pass").disabled = ui.busy;
  if (focus) { const target = document.querySelector(focus); if (target && !target.disabled) target.focus(); }
}

function onCube(name) {
  if (ui.busy) return;
  ui.selected = ui.selected === name ? null : name;
  renderBoard(ui.state.board.positions, ui.selected ? "#board .slot:not(.filled)" : `#free [data-cube='${name}']`);
}

function onSlot(slot) {
  if (ui.busy || !ui.selected) return;
  play({ cube: ui.selected, slot });
}

document.addEventListener("keydown", (e) => {
  if (e.key === "Escape" && ui.selected && !ui.busy) {
    const name = ui.selected;
    ui.selected = null;
    renderBoard(ui.state.board.positions, `#free [data-cube='${name}']`);
  }
});

// -- a task session: its state and the human's actions -----------------------------------------
function isTask() { return !!ui.state.task_state; }

function renderTask(focus) {
  const t = ui.state.task_state;
  $("task-progress").textContent = `Done: ${t.done} of ${t.units}` + (t.complete ? " (complete)" : "");
  const flags = $("task-flags");
  flags.replaceChildren();
  for (const f of t.flags) {
    const li = document.createElement("li");
    li.textContent = `${f.label}: ${f.set ? "yes" : "no"}`;
    li.dataset.flag = f.name; li.dataset.set = String(f.set);
    flags.appendChild(li);
  }
  const actions = $("actions");
  actions.replaceChildren();
  for (const a of t.actions) {
    const el = document.createElement("button");
    el.type = "button"; el.textContent = a.description; el.dataset.action = a.name;
    el.disabled = ui.busy || !a.legal || t.complete;
    el.addEventListener("click", () => { if (!ui.busy) play({ action: a.name }); });
    actions.appendChild(el);
  }
  if (focus) { const target = document.querySelector(focus); if (target && !target.disabled) target.focus(); }
}

function actionWords(name) {
  const a = ui.state.task_state.actions.find((x) => x.name === name);
  return a ? a.description : name;
}

function render(focus) {
  if (isTask()) renderTask(focus ? "#actions button:not(:disabled)" : null);
  else renderBoard(ui.state.board.positions, focus ? "#free .cube" : null);
}

function renderTimes() {
  $("task-time").textContent = String(Math.round(ui.state.task_time_s));
  $("turn-no").textContent = String(ui.state.next_turn);
  $("wall-time").textContent = ui.startedAt ? String(Math.round((Date.now() - ui.startedAt) / 1000)) : "0";
}

function describeTurn(t) {
  const robot = t.robot_explains || (isTask() ? "You completed the task." : "You completed the puzzle.");
  if (t.timed_out || robot.startsWith("You passed")) return `Turn ${t.k}: ${robot}`;  // the robot's words say it
  const you = isTask() ? `You chose to ${actionWords(t.human_action)}.` :
    t.human_action === "w" ? "You passed." : `You put the ${t.cube} cube in slot ${t.slot}.`;
  return `Turn ${t.k}: ${you} ${robot}`;
}

function renderHistory() {
  const list = $("history");
  list.replaceChildren();
  for (const t of ui.state.turns.slice(-HISTORY)) {
    const li = document.createElement("li");
    li.textContent = describeTurn(t);
    list.appendChild(li);
  }
}

function setBusy(busy) {
  ui.busy = busy;
  document.body.dataset.phase = busy ? "robot" : "human";
}

function stopClock() { if (ui.timer) clearInterval(ui.timer); ui.timer = null; $("clock").textContent = "–"; }

// A state from the server, and the turn's deadline it gives: the time left (after the robot's
// answer shows), counted from when the state arrived.
function setState(state) {
  ui.state = state;
  const left = state.turn_time_left_s == null ? state.turn_limit_s : state.turn_time_left_s;
  ui.deadline = Date.now() + 1000 * ((state.turn_starts_in_s || 0) + left);
}

// Said aloud once a turn when LOW_S seconds are left (the clock turns red then): an assertive live
// region for screen readers, and the browser's speech where it has one.
function warnLow(secondsLeft) {
  if (secondsLeft > LOW_S || secondsLeft <= 0 || ui.warned) return;
  ui.warned = true;
  const text = `${Math.ceil(secondsLeft)} seconds left in your turn.`;
  $("clock-warning").textContent = text;
  if ("speechSynthesis" in window) window.speechSynthesis.speak(new SpeechSynthesisUtterance(text));
}

function startClock() {
  stopClock();
  ui.warned = false; $("clock-warning").textContent = "";
  const tick = () => {
    const secondsLeft = Math.max(0, (ui.deadline - Date.now()) / 1000);
    $("clock").textContent = Math.ceil(secondsLeft) + " s";
    $("clock").classList.toggle("low", secondsLeft <= LOW_S);
    warnLow(secondsLeft);
    renderTimes();
    // the turn's time is up at the server's deadline; a move being sent (and retried) meanwhile keeps the clock going
    if (!ui.busy && Date.now() >= ui.deadline + TIMEOUT_MARGIN_MS) play({ timeout: true });
  };
  tick(); ui.timer = setInterval(tick, 200);
}

function humanTurn() {
  setBusy(false);
  render(true);
  renderTimes(); renderHistory();
  startClock();
}

function finish() {
  stopClock();
  $("done-time").textContent = String(Math.round(ui.state.task_time_s));
  const n = ui.state.turns.length;
  $("done-turns").textContent = `${n} turn${n === 1 ? "" : "s"}`;
  show("done");
  $("next").focus();
}

async function play(move) {
  if (ui.busy) return;
  setBusy(true); error("");
  const elapsed = Math.max(0, ui.state.turn_limit_s - (ui.deadline - Date.now()) / 1000);
  const before = isTask() ? null : ui.state.board.positions.slice();
  if (isTask()) renderTask();  // its buttons disabled while the turn is sent; the clock runs on
  let out;
  try {
    out = await api("POST", `/v1/sessions/${ui.session}/turns`,
      { turn: ui.state.next_turn, client_duration_s: Math.min(elapsed, 3600), ...move });
  } catch (e) {
    error(e.message);
    setBusy(false);
    await openSession(ui.session, false);  // the server's state is the truth
    return;
  }
  const t = out.turn;
  ui.selected = null; setState(out.state);
  stopClock();
  if (before) {
    if (t.cube) before.push({ slot: t.slot, cube: t.cube });
    renderBoard(before);  // the human's move, as played
  }
  renderTimes();
  if (t.robot_action === null) {
    if (isTask()) renderTask();
    say(isTask() ? "You completed the task." : "You completed the puzzle."); renderHistory(); finish(); return;
  }
  say(t.timed_out ? "Time was up, so your turn passed. The robot is thinking…" : "The robot is thinking…");
  setTimeout(() => {
    render(false);                           // first the robot's move on the board (the task's state),
    say(t.robot_explains);                   // then the words that describe it
    document.body.dataset.robotAction = t.robot_action;
    if (ui.state.status === "finished") { renderHistory(); finish(); } else humanTurn();
  }, 1000 * (t.robot_shown_after_s || 0));
}

async function openSession(id, doStart) {
  ui.session = id;
  setState(doStart ? await api("POST", `/v1/sessions/${id}/start`) : await api("GET", `/v1/sessions/${id}`));
  ui.startedAt = ui.state.started_at ? ui.state.started_at * 1000 : Date.now();
  const task = ui.state.task_state;
  $("puzzle-name").textContent = task ? `${task.description} (${task.units} to do)` : `${ui.state.puzzle.name} (${ui.state.puzzle.size} cubes)`;
  $("puzzle-view").classList.toggle("hidden", !!task); $("task-view").classList.toggle("hidden", !task);
  $("done-title").textContent = task ? "Task complete!" : "Puzzle complete!";
  document.body.dataset.session = id;
  show("game");
  const last = ui.state.turns[ui.state.turns.length - 1];
  say(last ? last.robot_explains : "");
  if (ui.state.status === "finished") { finish(); return; }
  const startsIn = ui.state.turn_starts_in_s || 0;
  if (startsIn > 0) {  // a reload while the robot's answer shows: the turn starts when the server says
    stopClock(); setBusy(true); render(false);
    await sleep(1000 * startsIn);
    if (ui.session !== id) return;
  }
  humanTurn();
}

async function overview() {
  const me = await api("GET", "/v1/me");
  $("who").textContent = me.id;
  const list = $("protocol");
  list.replaceChildren();
  for (const s of me.sessions) {
    const li = document.createElement("li");
    const what = s.task !== "assembly" ? "Session" : s.kind === "training" ? "Training" : "Puzzle";
    li.textContent = `${what} (${s.puzzle_id}): ${s.status}` +
      (s.status === "finished" ? `, ${Math.round(s.task_time_s)} s` : "");
    list.appendChild(li);
  }
  const current = me.sessions.find((s) => s.id === me.current_session);
  $("start").classList.toggle("hidden", !current); $("all-done").classList.toggle("hidden", !!current);
  const tasks = me.sessions.some((s) => s.task !== "assembly");
  const thing = tasks ? "task" : "puzzle";
  $("page-title").textContent = tasks ? "Work on the task with the robot" : "Build the puzzle with the robot";
  $("overview-title").textContent = tasks ? "Your sessions" : "Your puzzles";
  $("all-done").textContent = tasks ? "All sessions are done. Thank you!" : "All puzzles are done. Thank you!";
  $("next").textContent = tasks ? "Back to my sessions" : "Back to my puzzles";
  $("start").textContent = current && current.status === "active" ? `Resume the ${thing}` : `Start the next ${thing}`;
  $("start").onclick = () => openSession(current.id, true).catch((e) => error(e.message));
  show("overview");
  if (current && current.status === "active") await openSession(current.id, true);  // resume after a reload or a crash
  else if (current) $("start").focus();
}

async function login(key) {
  ui.key = key.trim();
  $("login-error").textContent = "";
  try {
    await overview();
    sessionStorage.setItem("hrcopt-key", ui.key);
  } catch (e) {
    sessionStorage.removeItem("hrcopt-key");
    show("login");
    $("login-error").textContent = e.status === 404 ? "This access code is not known. Check it with the experimenter." : e.message;
    $("key").focus();
  }
}

$("login-form").addEventListener("submit", (e) => { e.preventDefault(); login($("key").value); });
$("pass").onclick = () => play({ pass: true });
$("next").onclick = () => overview();
// The access code may come in the link (#key=...): it is kept for this tab only and taken out
// of the address bar at once.
const fromHash = new URLSearchParams(location.hash.slice(1)).get("key");
if (fromHash) history.replaceState(null, "", location.pathname + location.search);
const known = fromHash || sessionStorage.getItem("hrcopt-key");
if (known) login(known); else { show("login"); $("key").focus(); }
