// The page: one WebSocket to the bridge, pinged every 100 ms (the bridge keeps the arm's heartbeat
// going only while these pings arrive), the camera view, the stroke's controls, status and settings.
import {CameraView} from "./camera_view.js";
import {Scanner} from "./scanning.js";
import {TeachPanel} from "./teach_panel.js";

const PING_MS = 100;
const LOST_AFTER_MS = 1000;   // no pong for this long: the bridge is not answering
const $ = (id) => document.getElementById(id);
// The page's messages come 30 times a second or more (arm state, pongs); writing the DOM only where
// a value changed keeps Chromium from laying out and compositing the page again for nothing.
function setText(id, text) { const el = $(id); if (el.textContent !== text) el.textContent = text; }
function setClass(id, name) { const el = $(id); if (el.className !== name) el.className = name; }

const metrics = {frames: 0, fps: 0, mask: false, picks: {}};   // read by the browser tests and the benchmark
window.hairbot = {metrics};

let ws = null, lastHeard = 0, connected = false, session = null, services = null, arm = null, frameMeta = null;
let clickSeq = 0;

const view = new CameraView($("view"), (x, y, frameSeq) => {
  const click_id = `c${++clickSeq}`;
  metrics.picks[click_id] = {t_click: performance.now()};
  send({type: "pick", x, y, frame_seq: frameSeq, click_id});
});
view.onDrawn = () => {
  const now = performance.now();
  for (const m of Object.values(metrics.picks)) {
    if (m.path_ready && m.t_path === undefined) m.t_path = now - m.t_click;
    if (m.preview_ready && m.t_preview === undefined) m.t_preview = now - m.t_click;
    if (m.answer_ready && m.t_answer === undefined) m.t_answer = now - m.t_click;
    if (m.verdict_ready && m.t_verdict === undefined) m.t_verdict = now - m.t_click;
  }
};
const scanner = new Scanner(view, () => [$("stop"), $("view"), $("accept"), $("another"), $("comb-start"), $("comb-pause"),
                                         $("comb-end")].filter(usable));
window.hairbot.scanner = scanner;

function usable(el) {
  if (el === $("stop")) return true;
  if (el === $("view")) return connected && session && !session.running && !(services && services.blocked.pick);
  return !el.disabled;
}

function send(msg) {
  if (ws && ws.readyState === WebSocket.OPEN) { ws.send(JSON.stringify(msg)); return true; }
  return false;
}

function stop() {
  // The WebSocket when it is up; otherwise a plain POST, in case only the socket broke.
  if (!send({type: "stop"})) fetch("/stop", {method: "POST", credentials: "same-origin"}).catch(() => {});
  $("notice").textContent = "STOP sent.";
  $("notice").className = "notice level-stop";
}

function connect() {
  const url = new URL("/ws", location.href);
  url.protocol = location.protocol === "https:" ? "wss:" : "ws:";
  url.search = location.search;   // carries ?token= when the page was opened with one
  ws = new WebSocket(url);
  ws.binaryType = "arraybuffer";
  ws.onopen = () => { lastHeard = performance.now(); setConnected(true); };
  ws.onclose = () => { setConnected(false); ws = null; setTimeout(connect, 1000); };
  ws.onmessage = (e) => { lastHeard = performance.now(); typeof e.data === "string" ? onText(JSON.parse(e.data)) : onFrame(e.data); };
}

function setConnected(on) {
  connected = on;
  $("lost").hidden = on;
  $("connection").textContent = on ? "Connected" : "Connection lost";
  $("connection").className = "connection " + (on ? "ok" : "down");
  render();
}

async function onFrame(buffer) {
  let seq = -1;
  try {
    const headLen = new DataView(buffer).getUint32(0, true);
    const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 4, headLen)));
    seq = header.seq;
    await view.showFrame(header, new Blob([new Uint8Array(buffer, 4 + headLen)], {type: "image/jpeg"}));
    frameMeta = header;
    metrics.frames++;
    metrics.mask = header.mask;
  } finally {
    send({type: "frame_ack", seq});   // even after a bad frame: the bridge sends the next only after this
  }
}

function onText(msg) {
  if (msg.type === "pong") return;   // heard (lastHeard): nothing on the page changes
  if (msg.type === "session") session = msg;
  else if (msg.type === "services") services = msg;
  else if (msg.type === "arm") arm = msg;
  else if (msg.type === "region") { showRegion(msg); return; }
  else if (msg.type === "settings") showSettings(msg);
  else if (msg.type === "teach") { teach.onState(msg); return; }
  else if (msg.type === "teach_note") { teach.onNote(msg); return; }
  else if (msg.type === "teach_frame") { teach.onFrame(msg); return; }
  if (msg.type === "session") {
    const req = msg.request, m = req && metrics.picks[req.click_id];
    if (m) {
      m.path_ready = m.path_ready || !!msg.path;
      m.preview_ready = m.preview_ready || !!msg.preview;
      m.verdict_ready = m.verdict_ready || (!!msg.path && msg.phase !== "planning");   // the arm's preview, or why not
      if (m.verdict_ready && m.t_verdict_msg === undefined) m.t_verdict_msg = performance.now() - m.t_click;   // arrived, not yet drawn
    }
    const mine = metrics.picks[msg.answers];   // the pick the notice answers (not a message sent before it)
    if (mine) mine.answer_ready = true;   // the bridge's first word on that click, whatever it is
    metrics.answers = msg.answers;
  }
  render();
}

function render() {
  const live = connected && session;
  const pickBlocked = services ? services.blocked.pick : "";
  const acceptBlocked = services ? services.blocked.accept : "";
  if (!connected) {
    setText("notice", "Connection to the robot lost: nothing can be picked or accepted until it is back.");
    setClass("notice", "notice level-error");
  } else if (session) {
    setText("notice", session.notice);
    setClass("notice", `notice level-${session.level}`);
  }
  $("view").setAttribute("aria-disabled", String(!live || !!pickBlocked || session.running));  // a click still says why
  $("accept").disabled = !(live && session.phase === "review" && !acceptBlocked);
  $("another").disabled = !(live && (session.phase === "review" || session.phase === "planning"));
  setText("blocked", [pickBlocked, session && session.phase === "review" ? acceptBlocked : ""].filter(Boolean).join(" "));
  setText("stop-extra", services ? services.stop_note : "");
  renderCombing(live, pickBlocked || acceptBlocked);
  const p = session && session.preview;
  setText("p-duration", p ? `${p.duration_s.toFixed(1)} s` : "-");
  setText("p-speed", p ? `${p.peak_comb_speed.toFixed(3)} m/s (${(p.peak_comb_speed * 100).toFixed(1)} cm/s)` : "-");
  // 0 means the planner made no force estimate: say so rather than promise a force-free stroke.
  const force = p && p.expected_force_n > 0 ? `${p.expected_force_n.toFixed(1)} N` : "not estimated";
  setText("p-force", p ? force + (p.unreachable ? `, ${p.unreachable} points out of reach` : "") : "-");
  renderArm();
  renderServices();
  const stroke = session && session.running && arm && arm.known && arm.trajectory_id === session.stroke_id;
  view.setPlan(session && session.path, p && (p.comb_px || session.path), p && p.duration_s, stroke ? arm.comb_px : null,
               session && session.request);
}

let combingShown = false;
function renderCombing(live, blocked) {
  const comb = session && session.combing;
  $("comb-start").disabled = !(live && !comb && !session.running && !blocked);
  $("comb-each").disabled = !!comb;
  if (comb) $("comb-each").checked = comb.accept_each;   // what the bridge holds, not what was clicked
  else if (combingShown) $("comb-each").checked = false;   // the accept was for that session only
  combingShown = !!comb;
  $("comb-pause").disabled = !(live && comb && comb.accept_each);
  $("comb-pause").textContent = comb && comb.paused ? "Resume" : "Pause";
  $("comb-end").disabled = !(live && comb && !session.running);
  $("another").textContent = comb ? "Skip this stroke" : "Try another point";
  let words = (session && session.combing_summary) || "";
  if (comb) {
    const n = comb.neatness;
    words = `${comb.strokes_done} stroke${comb.strokes_done === 1 ? "" : "s"} done, ${Math.round(comb.combed * 100)} % of the hair in view combed`
      + (n.length ? `, neatness ${n[0].toFixed(3)} to ${n[n.length - 1].toFixed(3)}` : "")
      + (comb.accept_each ? (comb.paused ? "; paused" : "; each stroke accepted for this session") : "; each stroke waits for Accept");
  }
  setText("comb-progress", words);
}

function renderArm() {
  if (!arm) return;
  const bar = $("force-bar");
  if (!arm.known) {
    setText("arm-status", arm.age_s === null ? "no word from the arm yet" : `no word from the arm for ${arm.age_s} s`);
    setText("arm-force", "-");
    if (bar.style.width !== "0px") bar.style.width = "0px";
  } else {
    setText("arm-status", `${arm.status} (${arm.backend === "sim" ? "simulated arm" : "JACO arm"})`);
    const giving = arm.yield_mm >= 1 ? `, comb giving way ${arm.yield_mm.toFixed(0)} mm` : "";
    setText("arm-force", `${arm.force_n.toFixed(1)} N (limit ${arm.force_limit_n.toFixed(1)} N${giving})`);
    const share = Math.min(arm.force_n / arm.force_limit_n, 1), width = `${(share * 100).toFixed(1)}%`;
    if (bar.style.width !== width) bar.style.width = width;
    setClass("force-bar", "meter-fill" + (share > 0.8 ? " high" : ""));
    const progress = session && arm.trajectory_id === session.stroke_id ? arm.progress : 0;
    if ($("progress").value !== progress) $("progress").value = progress;
  }
  const h = arm.head;
  setText("arm-head", !h ? "not tracked (no head reference)" : h.ok
    ? (h.off_mm === null ? "seen" : `seen, ${h.off_mm.toFixed(0)} mm from where the arm was set up for`)
    : `not seen well enough: ${h.reason}`);
  view.setHead(h && h.ok ? h.px : null);
  const e = arm.last_event;
  const reason = arm.known && arm.stop_reason ? arm.stop_reason : e && e.event !== "started" && e.event !== "done" && e.reason;
  setText("arm-reason", [arm.settings_warning, reason ? `Last stop: ${reason}` : ""].filter(Boolean).join(" "));
}

let servicesShown = null;
function renderServices() {
  if (!services || services === servicesShown) return;   // rebuilt only for a new services message
  servicesShown = services;
  const list = $("services");
  list.replaceChildren(...services.services.map((s) => {
    const li = document.createElement("li");
    li.className = s.up ? "up" : "down";
    li.textContent = `${s.role} (${s.name}): ${s.up ? "running" : "not running"}`;
    return li;
  }));
}

// --- settings ------------------------------------------------------------------------------

const UNITS = {force_limit_n: (v) => `${v.toFixed(1)} N`, comb_speed_m_s: (v) => `${v.toFixed(2)} m/s (${Math.round(v * 100)} cm/s)`,
               straightness: (v) => v.toFixed(1)};

function showRegion(msg) {
  view.setRegion(msg.known ? msg : null);
  metrics.regionCells = msg.known ? msg.ok.length : null;
  if (!msg.known) { setText("region-note", "Where a stroke can start: not known yet."); return; }
  const how = msg.complete ? "" : ` (checking: ${msg.tried} of ${msg.probes} spots tried)`;
  setText("region-note", msg.ok.length
    ? `Green squares with a dashed edge: a stroke can start there; a click in one starts at the spot checked in it${how}.`
    : `No spot in view gives a stroke the arm can comb${how}.`);
}

function showSettings(msg) {
  for (const [name, lim] of Object.entries(msg.limits)) {
    const value = msg.values[name];
    if (name === "profile") {
      if (document.activeElement !== $("profile")) $("profile").value = value;
      continue;
    }
    if (name === "method") {
      document.querySelectorAll('input[name="method"]').forEach((r) => { r.checked = r.value === value; });
      continue;
    }
    const input = $(name);
    input.min = lim.lo; input.max = lim.hi;
    if (document.activeElement !== input) input.value = value;
    $(`${name}-out`).textContent = UNITS[name](Number(input.value));
  }
  $("straightness").disabled = msg.values.method !== "straight";
  $("settings-error").textContent = msg.error || "";
}

for (const name of Object.keys(UNITS)) {
  const input = $(name);
  input.addEventListener("input", () => { $(`${name}-out`).textContent = UNITS[name](Number(input.value)); });
  input.addEventListener("change", () => send({type: "settings", values: {[name]: Number(input.value)}}));
}
document.querySelectorAll('input[name="method"]').forEach((r) => {
  r.addEventListener("change", () => send({type: "settings", values: {method: r.value}}));
});
$("profile").addEventListener("change", () => {
  if ($("profile").checkValidity()) send({type: "settings", values: {profile: $("profile").value}});
  else $("settings-error").textContent = "A person's name here: letters, digits, - and _ only.";
});

const teach = new TeachPanel(send, () => (frameMeta ? frameMeta.seq : null));

// --- page preferences (this device's input, so kept in this browser) -------------------------

const prefs = JSON.parse(localStorage.getItem("hairbot.prefs") || "{}");
$("scanning").checked = !!prefs.scanning;
$("scan-interval").value = prefs.scanInterval || 1.5;
$("scan-interval-out").textContent = `${$("scan-interval").value} s`;
scanner.setInterval(Number($("scan-interval").value));
scanner.enable($("scanning").checked);
function savePrefs() {
  localStorage.setItem("hairbot.prefs", JSON.stringify({scanning: $("scanning").checked, scanInterval: Number($("scan-interval").value)}));
}
$("scanning").addEventListener("change", () => {
  scanner.enable($("scanning").checked);
  // Off the checkbox, so the very next switch press scans; Space on the checkbox itself still turns scanning off.
  if ($("scanning").checked) $("scanning").blur();
  savePrefs();
});
$("scan-interval").addEventListener("change", () => {
  $("scan-interval-out").textContent = `${$("scan-interval").value} s`;
  scanner.setInterval(Number($("scan-interval").value));
  savePrefs();
});

// --- buttons and keys ------------------------------------------------------------------------

$("stop").addEventListener("click", stop);
$("accept").addEventListener("click", () => {
  const p = session && session.preview;
  if (p) send({type: "accept", trajectory_id: p.trajectory_id, content_hash: p.content_hash});
});
$("another").addEventListener("click", () => send({type: "try_another"}));
$("comb-start").addEventListener("click", () => send({type: "comb_start", accept_each: $("comb-each").checked}));
$("comb-pause").addEventListener("click", () => {
  const comb = session && session.combing;
  if (comb) send({type: comb.paused ? "comb_resume" : "comb_pause"});
});
$("comb-end").addEventListener("click", () => send({type: "comb_end"}));
window.addEventListener("keydown", (e) => {
  if (e.key === "Escape") { stop(); e.preventDefault(); e.stopPropagation(); return; }
  if (scanner.on && (e.key === " " || e.key === "Enter") && e.target !== $("scanning")) {
    scanner.press(); e.preventDefault(); e.stopPropagation();
  }
}, true);

setInterval(() => {
  send({type: "ping", t: performance.now()});
  if (connected && performance.now() - lastHeard > LOST_AFTER_MS) setConnected(false);
  else if (!connected && ws && ws.readyState === WebSocket.OPEN && performance.now() - lastHeard < LOST_AFTER_MS) setConnected(true);
}, PING_MS);
setInterval(() => {
  metrics.fps = metrics.frames - (metrics.lastFrames || 0);
  metrics.lastFrames = metrics.frames;
  $("view-fps").textContent = frameMeta ? `${metrics.fps} frames/s${frameMeta.mask ? "" : ", hair not found yet"}` : "";
}, 1000);
connect();
