// semnav viewer: draws the map, robot, scan and people from the live stream and drives the robot.
import { api, ApiError, describeError, setApiToken } from './api.js';
import { LAYERS, MapView, landmarkClass, planeHeight } from './map_view.js';
import { UserWalker, SCENARIOS, makeScenarioContext, pointTargetFor } from './sim.js';

const TELEOP_PERIOD_MS = 200;       // resend period while a drive button is held (deadman 0.5 s)
const TELEOP_LINEAR = 0.5;          // m/s
const TELEOP_ANGULAR = 1.0;         // rad/s
const MAX_EVENTS = 8;
const RECONNECT_MIN_MS = 500;
const RECONNECT_MAX_MS = 10000;

const $ = (id) => document.getElementById(id);
const view = new MapView($('map'));

const app = {
  lastState: null,
  map: null,
  connected: false,
  events: [],
  lastSeq: 0,
  landmarks: null,
  errors: 0,
  taskLabels: new Map(),   // task id -> the label the page asked to go to
  selected: null,          // landmark id whose details are shown
  pointMode: false,        // the next map click makes the simulated user point there
  scenario: null,          // {name, canceled} while a scenario runs
  stateListeners: new Set(),
  reconnects: 0,
};

// ---- debug hooks (read-only) ------------------------------------------------------------------
window.semnav = Object.freeze({
  get lastState() { return app.lastState; },
  get drawnState() { return view.drawnState; },  // the state the map canvas was last drawn from
  get map() { return app.map; },
  get noMap() { return view.noMap; },  // the robot has no metric map (the view frames the robot)
  get landmarks() { return app.landmarks; },
  get costs() { return view.costs; },
  get connected() { return app.connected; },
  get reconnects() { return app.reconnects; },
  get selected() { return app.selected; },
  get walkRoute() { return view.walkRoute; },
  get scenario() { return app.scenario ? { name: app.scenario.name, step: app.scenario.step } : null; },
  userScreenPos: () => view.userScreenPos(),
  landmarkCenter: (l) => MapView.landmarkCenter(l),
  get frames() { return view.frames; },
  get scale() { return view.scale; },
  robotScreenPos: () => view.robotScreenPos(),
  // The camera's field of view in the map frame ({x, y, dir, half}), null without a camera.
  cameraFov: () => (app.lastState && app.lastState.camera && app.lastState.robot
    ? MapView.cameraFov(app.lastState.robot.pose, app.lastState.camera) : null),
  worldToScreen: (x, y) => view.toScreen(x, y),
  // The text labels of the last frame, as placed (canvas CSS px): [{text, kind, id, anchor, home
  // (the usual spot), box (where drawn), displaced, leader}], kind user or person (sim truth),
  // target (the followed track) or track, landmark, sign or object.
  get drawnLabels() { return view.drawnLabels; },
  // What of the canvas the map tools and the legend cover, {top, bottom} CSS px: fit and centre
  // keep the map out of them.
  get insets() { return { ...view.insets }; },
  // The whole occupancy grid as drawn, in viewport (client) coordinates, or null.
  mapClientBounds: () => view.mapClientBounds(),
});

// ---- errors -----------------------------------------------------------------------------------
let errorTimer = null;
function showError(err) {
  app.errors++;
  $('error-text').textContent = typeof err === 'string' ? err : describeError(err);
  $('error').hidden = false;
  clearTimeout(errorTimer);
  errorTimer = setTimeout(() => { $('error').hidden = true; }, 8000);
}
$('error-close').addEventListener('click', () => { $('error').hidden = true; });

// ---- map --------------------------------------------------------------------------------------
let mapLoading = null;
function loadMap() {
  if (!mapLoading) mapLoading = loadMapOnce().finally(() => { mapLoading = null; });
  return mapLoading;
}
async function loadMapOnce() {
  for (let attempt = 0; ; attempt++) {
    try {
      const map = await api.map();
      view.setMap(map);
      app.map = map;
      return;
    } catch (e) {
      // A real robot without a metric map (no --map): nothing to retry, the view frames the robot.
      if (e && e.status === 503 && /no metric map/.test(e.message || '')) {
        view.setNoMap();
        app.map = null;
        return;
      }
      if (attempt === 0) showError(`Cannot load the map. ${describeError(e)}`);
      await new Promise((r) => setTimeout(r, Math.min(RECONNECT_MAX_MS, RECONNECT_MIN_MS * 2 ** attempt)));
    }
  }
}

// ---- semantic map (landmark hulls, wall lines, optimized trajectory) ------------------------------
let landmarksInFlight = false, landmarksAgain = false;
async function refreshLandmarks() {
  if (landmarksInFlight) { landmarksAgain = true; return; }
  landmarksInFlight = true;
  try {
    const sem = await api.landmarks();
    app.landmarks = sem;
    view.setLandmarks(sem);
    renderGoToLabels(sem);
    renderDetails();
  } catch (e) {
    /* the next map_changed event retries */
  } finally {
    landmarksInFlight = false;
    if (landmarksAgain) { landmarksAgain = false; refreshLandmarks(); }
  }
}

// ---- status bar -------------------------------------------------------------------------------
const fmt = (v, d = 2) => (Number.isFinite(v) ? v.toFixed(d) : '–');

function setConnection(state, text) {
  const el = $('conn');
  el.dataset.state = state;
  el.textContent = text;
  $('offline-banner').hidden = state === 'live' || !app.everConnected;
  if (state === 'down') $('offline-banner').textContent = `Connection to the robot lost — ${text.replace(/^offline · /, '')}`;
}

// Which robot the server drives: hidden for the built-in simulator, a pill otherwise ("replay ·
// commands not executed", "ros").
function renderRobot(r) {
  const el = $('robot-backend');
  const backend = r && r.backend ? r.backend : 'sim';
  el.hidden = backend === 'sim';
  el.dataset.backend = backend;
  el.dataset.executed = String(!r || r.commands_executed !== false);
  let text = backend === 'replay' ? 'replay' : backend === 'ros' ? 'ROS robot' : backend;
  if (r && r.commands_executed === false) text += ' · commands not executed';
  if (r && r.pose_source === 'fixed') text += ' · pose fixed';
  el.textContent = text;
  $('truth-layer').hidden = backend !== 'sim';
}

function renderStatus(s) {
  renderRobot(s.robot);
  $('sim-time').textContent = `${fmt(s.sim_time, 1)} s`;
  const p = s.robot && s.robot.pose;
  $('pose').textContent = p ? `${fmt(p.x)}, ${fmt(p.y)} m · ${fmt(p.theta * 180 / Math.PI, 0)}°` : '–';
  const v = s.robot && s.robot.velocity;
  $('speed').textContent = v ? `${fmt(v.linear)} m/s · ${fmt(v.angular)} rad/s` : '–';
  setEstopUi(!!(s.estop && s.estop.engaged));
  renderTask(s.tasks || []);
  renderSafety(s.safety);
  keepTaskAlive(s.tasks || []);
  renderLabeling(s.labeling || []);
}

// ---- tasks ----------------------------------------------------------------------------------
const ENDED = ['succeeded', 'canceled', 'aborted'];
const REASONS = {
  arrived: 'arrived',
  preempted: 'another task took over',
  canceled: 'stopped on request',
  'target lost': 'the person was lost from sight',
  'heartbeat lapsed': 'the app stopped answering',
};
const plainReason = (r) => REASONS[r] || r;

function duration(s) {
  if (!Number.isFinite(s)) return null;
  if (s < 1.5) return 'a moment';
  if (s < 60) return `${Math.round(s)} s`;
  const m = Math.floor(s / 60), r = Math.round(s - 60 * m);
  return r ? `${m} min ${r} s` : `${m} min`;
}

// The newest task (the running one comes first) in plain words: a headline, a detail line and the
// fraction of the path done (go_to) for the progress bar.
function describeTask(t) {
  if (!t) return { text: 'The robot is idle.', detail: '', done: null };
  const v = (t.feedback && t.feedback.values) || {};
  const fb = (t.feedback && t.feedback.text) || '';
  const running = !ENDED.includes(t.state);
  let text, detail = [], done = null;
  if (t.type === 'follow') {
    const who = t.feedback && t.feedback.target_person != null ? `person T${t.feedback.target_person}` : 'you';
    if (t.state === 'accepted') text = 'Starting to follow…';
    else if (running) text = `Following ${who}`;
    else if (t.state === 'succeeded') text = 'Done following.';
    else if (t.state === 'canceled') text = `Stopped following (${plainReason(t.reason) || 'on request'}).`;
    else text = `Stopped following: ${plainReason(t.reason) || 'the task failed'}.`;
    if (running && Number.isFinite(v.distance_m)) detail.push(`${fmt(v.distance_m, 1)} m away`);
  } else if (t.type === 'go_to') {
    const where = app.taskLabels.get(t.id);
    const place = where ? `“${where}”` : 'the goal';
    if (t.state === 'accepted') text = `Planning a path to ${place}…`;
    else if (running) {
      const rem = v.distance_remaining_m, eta = duration(v.eta_s);
      text = `Going to ${place}`;
      if (Number.isFinite(rem)) text += `: ${fmt(rem, 1)} m to go`;
      if (eta) text += `, arriving in about ${eta}`;
      if (Number.isFinite(v.blocked_s) && v.blocked_s > 1) detail.push(`waiting for the way to clear (${Math.round(v.blocked_s)} s)`);
      if (Number.isFinite(v.replans) && v.replans > 0) detail.push(`replanned ${v.replans}×`);
      if (Number.isFinite(rem) && Number.isFinite(v.path_length_m) && v.path_length_m > 0) {
        done = Math.max(0, Math.min(1, 1 - rem / v.path_length_m));
      }
    } else if (t.state === 'succeeded') { text = `Arrived at ${place}.`; done = 1; }
    else if (t.state === 'canceled') text = `Stopped going to ${place} (${plainReason(t.reason) || 'on request'}).`;
    else text = `Could not reach ${place}: ${plainReason(t.reason) || 'the task failed'}.`;
  } else {
    text = `${t.type}: ${t.state}${t.reason ? ` (${plainReason(t.reason)})` : ''}`;
  }
  if (fb) detail.push(fb);
  detail.push(`task #${t.id}`);
  return { text, detail: detail.join(' · '), done };
}

// Motion safety: what the command gate did to the last command.
function renderSafety(safety) {
  const el = $('safety-status');
  if (!safety) { el.textContent = 'safety: –'; el.dataset.stopped = 'false'; return; }
  el.dataset.stopped = String(!!safety.stopped);
  el.dataset.reason = safety.reason || '';
  const clear = Number.isFinite(safety.clearance_m) ? ` · clearance ${fmt(safety.clearance_m)} m` : '';
  if (safety.stopped) el.textContent = `safety: stopped — ${safety.reason}${clear}`;
  else if (safety.reason) el.textContent = `safety: slowed to ${fmt(100 * safety.scale, 0)}% — ${safety.reason}${clear}`;
  else el.textContent = `safety: ok${clear}`;
}

// A task started with a heartbeat (following, by default) aborts when no app renews it for the
// server's heartbeat timeout (2 s): while the stream is live this page renews the running one
// every 0.5 s. A closed page or a lost connection stops the pings, and the robot stops.
const HEARTBEAT_MS = 500;
let heartbeat = { id: null, timer: null };
function stopHeartbeat() {
  if (heartbeat.timer) clearInterval(heartbeat.timer);
  heartbeat = { id: null, timer: null };
}
function keepTaskAlive(tasks) {
  const t = activeTask(tasks);
  const id = t && t.heartbeat && app.connected ? t.id : null;
  if (id === heartbeat.id) return;
  stopHeartbeat();
  if (id === null) return;
  const ping = () => api.heartbeat(id).catch((err) => {
    if (err instanceof ApiError && (err.status === 404 || err.status === 409)) stopHeartbeat();
  });
  heartbeat = { id, timer: setInterval(ping, HEARTBEAT_MS) };
  ping();
}

function activeTask(tasks) {
  return tasks.find((t) => t.state === 'accepted' || t.state === 'executing') || null;
}

// Context-aware following (paper §6.2): the behaviour and its phase in plain words.
const BEHAVIOR_WORDS = { labeling_stop: 'labeling stop', door_passing: 'door passing' };
const PHASE_WORDS = {
  signal: 'signal: the user stopped',
  approach: 'approach: moving to a better pose',
  execution: 'execution: holding the pose',
  release: 'release: the user moved on',
};
function describeContext(t) {
  const st = (t && t.feedback && t.feedback.strings) || {};
  const behavior = st.behavior || 'none';
  const phase = st.phase || 'following';
  if (!t || t.type !== 'follow') return { behavior: 'none', phase: 'following', text: 'context: –' };
  if ((t.feedback.values || {}).context_aware === 0) {
    return { behavior, phase, text: 'context: off (plain following)' };
  }
  if (behavior === 'none') return { behavior, phase, text: 'context: plain following' };
  const poses = (t.feedback.scored_poses || []).filter((p) => p.valid);
  const best = poses.reduce((m, p) => Math.max(m, p.score), -Infinity);
  const scored = poses.length ? ` · ${poses.length} poses scored, best ${fmt(best)}` : '';
  return {
    behavior, phase,
    text: `context: ${BEHAVIOR_WORDS[behavior] || behavior} — ${PHASE_WORDS[phase] || phase}${scored}`,
  };
}

function renderTask(tasks) {
  const latest = tasks[0] || null;
  const d = describeTask(latest);
  const el = $('task-status');
  el.textContent = d.text;
  el.dataset.state = latest ? latest.state : 'idle';
  el.dataset.type = latest ? latest.type : '';
  el.dataset.task = latest ? String(latest.id) : '';
  $('task-detail').textContent = d.detail;
  $('task-meter').hidden = d.done === null;
  if (d.done !== null) $('task-meter').firstElementChild.style.width = `${(100 * d.done).toFixed(0)}%`;
  $('btn-stop-task').disabled = !activeTask(tasks);
  const c = describeContext(activeTask(tasks));
  const ce = $('context-phase');
  ce.textContent = c.text;
  ce.dataset.phase = c.phase;
  ce.dataset.behavior = c.behavior;
}

$('btn-follow').addEventListener('click', async () => {
  try {
    await api.startTask({ type: 'follow' });
  } catch (e) {
    showError(e);
  }
});
// ---- interactive labeling (paper §4.3, Fig. 3) ---------------------------------------------------
const LABEL_WORDS = {
  waiting: 'point at the surface now',
  locating: 'looking for the objects on the table…',
  committing: 'storing the label…',
  ambiguous: 'which one did you mean?',
  labeled: 'labeled',
  no_target: 'the gesture pointed at no mapped surface',
  timed_out: 'no pointing gesture seen in time',
  canceled: 'canceled',
  failed: 'could not store the label',
};
let shownConfirm = null;  // session id whose candidates are shown
function renderLabeling(sessions) {
  const s = sessions[0] || null;
  const el = $('label-status');
  if (!s) { el.textContent = 'no labeling request'; return; }
  const object = s.kind === 'object';
  let words = LABEL_WORDS[s.state] || s.state;
  if (object && s.state === 'waiting') words = 'point at the object now';
  if (object && s.state === 'no_target') words = 'the gesture pointed at no object';
  let text = `"${s.label}": ${words}`;
  if (s.state === 'labeled' && s.landmark_id != null) {
    text += object ? ` (object landmark ${s.landmark_id})` : ` (landmark ${s.landmark_id})`;
  }
  if (s.reason && s.state !== 'labeled') text += ` — ${s.reason}`;
  el.textContent = text;
  el.dataset.state = s.state;
  view.setLabeling(s);
  const box = $('label-confirm');
  if (s.state === 'ambiguous') {
    box.hidden = false;
    if (shownConfirm !== s.id) {
      shownConfirm = s.id;
      $('label-candidates').replaceChildren(...s.candidates.map((c) => {
        const b = document.createElement('button');
        b.type = 'button';
        if (object) {
          const p = c.position || [0, 0, 0];
          b.textContent = `object at (${p[0].toFixed(2)}, ${p[1].toFixed(2)}) (D ${c.d_mah.toFixed(2)})`;
          b.dataset.candidate = String(c.candidate_id);
        } else {
          b.textContent = `landmark ${c.landmark_id} (D ${c.d_mah.toFixed(2)})`;
          b.dataset.landmark = String(c.landmark_id);
        }
        b.addEventListener('click', async () => {
          try {
            if (object) await api.confirmCandidate(s.id, c.candidate_id);
            else await api.confirmLabeling(s.id, c.landmark_id);
          } catch (e) { showError(e); }
        });
        return b;
      }));
    }
  } else {
    box.hidden = true;
    shownConfirm = null;
  }
}
for (const [button, kind, example] of [['btn-label-plane', 'plane', 'Table'], ['btn-label-object', 'object', 'Can']]) {
  $(button).addEventListener('click', async () => {
    const label = $('label-text').value.trim();
    if (!label) { showError(`Type a label first, e.g. ${example}.`); return; }
    try {
      await api.startLabeling(label, kind);
    } catch (e) {
      showError(e);
    }
  });
}
$('btn-label-cancel').addEventListener('click', async () => {
  const s = app.lastState && (app.lastState.labeling || [])[0];
  if (!s) return;
  try { await api.cancelLabeling(s.id); } catch (e) { showError(e); }
});

// ---- go to a labeled place (paper §6.1) ------------------------------------------------------
// Distinct labels of the semantic map; several landmarks sharing one are a region.
// Door signs are goals by their text, their room number and their room name ("214 Robotics Lab").
function knownLabels(sem) {
  const counts = new Map();
  const signs = new Set();
  for (const l of (sem && sem.landmarks) || []) {
    if (l.label) counts.set(l.label, (counts.get(l.label) || 0) + 1);
    if (l.kind === 'door_sign' && l.text) {
      signs.add(l.text);
      const m = /^(\S+)\s+(.+)$/.exec(l.text);
      if (m) { signs.add(m[1]); signs.add(m[2]); }
    }
  }
  for (const t of signs) if (!counts.has(t)) counts.set(t, 1);
  return [...counts.entries()].sort((a, b) => a[0].localeCompare(b[0]));
}

function renderGoToLabels(sem) {
  const list = $('goto-labels');
  list.replaceChildren();
  const labels = knownLabels(sem);
  for (const [label, n] of labels) {
    const o = document.createElement('option');
    o.value = label;
    if (n > 1) o.label = `${label} (region of ${n})`;
    list.appendChild(o);
  }
  $('goto-known').textContent = labels.length
    ? `known: ${labels.map(([l, n]) => (n > 1 ? `${l} (${n})` : l)).join(', ')}`
    : 'no labeled places yet';
}

$('goto-form').addEventListener('submit', async (e) => {
  e.preventDefault();
  const label = $('goto-label').value.trim();
  if (!label) { showError('Type the label of a place first, e.g. Table.'); return; }
  await goTo({ type: 'go_to', label }, label);
});

async function goTo(body, name) {
  try {
    const t = await api.startTask(body);
    if (t && t.id != null) app.taskLabels.set(t.id, name);
    if (app.lastState) renderTask(app.lastState.tasks || []);
  } catch (err) {
    showError(err);
  }
}

$('btn-stop-task').addEventListener('click', async () => {
  const t = app.lastState && activeTask(app.lastState.tasks || []);
  if (!t) return;
  try {
    await api.cancelTask(t.id);
  } catch (e) {
    showError(e);
  }
});

function setEstopUi(engaged) {
  const el = $('estop-state');
  el.dataset.engaged = String(engaged);
  el.textContent = engaged ? 'E-STOP ENGAGED' : 'E-stop off';
  $('estop-banner').hidden = !engaged;
  document.body.classList.toggle('estopped', engaged);
}

// ---- events -----------------------------------------------------------------------------------
function addEvent(ev) {
  if (typeof ev.seq === 'number') {
    if (ev.seq <= app.lastSeq) return;  // duplicate after a reconnect
    app.lastSeq = ev.seq;
  }
  app.events.unshift(ev);
  app.events.length = Math.min(app.events.length, MAX_EVENTS);
  const list = $('events');
  list.replaceChildren(...app.events.map((e) => {
    const li = document.createElement('li');
    li.dataset.event = e.event || '';
    const t = document.createElement('span');
    t.className = 'ev-time';
    t.textContent = `${fmt(e.sim_time, 1)} s`;
    const name = document.createElement('span');
    name.className = 'ev-name';
    name.textContent = e.event || 'event';
    const msg = document.createElement('span');
    msg.className = 'ev-msg';
    msg.textContent = e.message || '';
    li.append(t, name, msg);
    return li;
  }));
}

// ---- live stream with reconnect ---------------------------------------------------------------
let backoff = RECONNECT_MIN_MS;
async function connect() {
  const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
  setConnection('connecting', 'connecting…');
  let query = '';
  if (api.hasToken()) {
    try {
      query = `?ticket=${encodeURIComponent((await api.ticket()).ticket)}`;
    } catch (e) {
      scheduleReconnect();  // a 401 has shown the token form
      return;
    }
  }
  let ws;
  try {
    ws = new WebSocket(`${proto}//${location.host}/api/v1/stream${query}`);
  } catch (e) {
    scheduleReconnect();
    return;
  }
  ws.onopen = () => {
    if (app.everConnected) {
      app.reconnects++;
      // The server may have restarted: fetch the map and the semantic map again.
      loadMap();
    }
    app.everConnected = true;
    app.connected = true;
    refreshLandmarks();
    app.lastSeq = 0;  // the server pushes only events newer than the connection (seq may restart)
    backoff = RECONNECT_MIN_MS;
    setConnection('live', 'live');
  };
  ws.onmessage = (msg) => {
    let m;
    try { m = JSON.parse(msg.data); } catch { return; }
    if (m.type === 'state') {
      app.lastState = m;
      view.setState(m);
      renderStatus(m);
      walker.onState(m);
      renderSim(m);
      for (const f of [...app.stateListeners]) f(m);
    } else if (m.type === 'event') {
      addEvent(m);
      if (m.event === 'map_changed' || m.event === 'landmark_labeled' || m.event === 'robot_placed')
        refreshLandmarks();
    }
  };
  ws.onclose = () => {
    const was = app.connected;
    app.connected = false;
    stopHeartbeat();  // the app lost the robot: let the follow task lapse
    if (was) {
      releaseAll();  // never keep driving blind
      walker.stop();
    }
    scheduleReconnect();
  };
  ws.onerror = () => { /* onclose follows */ };
}

// A server on the network needs its API token: ask for it once; the next retry uses it.
window.addEventListener('semnav-unauthorized', () => {
  const form = $('token-form');
  if (!form.hidden) return;
  form.hidden = false;
  setConnection('down', 'token needed');
  $('token-input').focus();
});
$('token-form').addEventListener('submit', (ev) => {
  ev.preventDefault();
  const token = $('token-input').value.trim();
  if (!token) return;
  setApiToken(token);
  $('token-input').value = '';
  $('token-form').hidden = true;
  backoff = RECONNECT_MIN_MS;
  if (!app.map) loadMap();
});

function scheduleReconnect() {
  const wait = backoff;
  backoff = Math.min(RECONNECT_MAX_MS, backoff * 2);
  let left = Math.ceil(wait / 1000);
  setConnection('down', `offline · retry in ${left}s`);
  const tick = setInterval(() => {
    left -= 1;
    if (left > 0) setConnection('down', `offline · retry in ${left}s`);
  }, 1000);
  setTimeout(() => { clearInterval(tick); connect(); }, wait);
}

// ---- teleop -----------------------------------------------------------------------------------
const held = new Set();      // 'forward' | 'back' | 'left' | 'right'
let teleopTimer = null;
let sending = false;

function currentCommand() {
  const lin = (held.has('forward') ? 1 : 0) - (held.has('back') ? 1 : 0);
  const ang = (held.has('left') ? 1 : 0) - (held.has('right') ? 1 : 0);
  return { linear: lin * TELEOP_LINEAR, angular: ang * TELEOP_ANGULAR };
}

async function sendCommand(cmd) {
  try {
    await api.cmdVel(cmd.linear, cmd.angular);
  } catch (e) {
    showError(e);
  }
}

function sendTick() {
  if (held.size === 0 || sending) return;
  sending = true;
  sendCommand(currentCommand()).finally(() => { sending = false; });
}

function updateButtons() {
  for (const b of document.querySelectorAll('.dir')) b.classList.toggle('active', held.has(b.dataset.dir));
}

function press(dir) {
  if (held.has(dir)) return;
  held.add(dir);
  updateButtons();
  sendTick();
  if (!teleopTimer) teleopTimer = setInterval(sendTick, TELEOP_PERIOD_MS);
}

function release(dir) {
  if (!held.delete(dir)) return;
  updateButtons();
  if (held.size === 0) {
    clearInterval(teleopTimer);
    teleopTimer = null;
    sendCommand({ linear: 0, angular: 0 });
  } else {
    sendTick();
  }
}

function releaseAll() {
  for (const d of [...held]) release(d);
}

for (const b of document.querySelectorAll('.dir')) {
  const dir = b.dataset.dir;
  b.addEventListener('pointerdown', (e) => {
    e.preventDefault();
    b.setPointerCapture(e.pointerId);
    press(dir);
  });
  for (const type of ['pointerup', 'pointercancel', 'lostpointercapture']) {
    b.addEventListener(type, () => release(dir));
  }
  b.addEventListener('contextmenu', (e) => e.preventDefault());
  // Keyboard activation of a focused button (Enter/Space) acts as a short press.
  b.addEventListener('keydown', (e) => {
    if ((e.key === ' ' || e.key === 'Enter') && !e.repeat) { e.preventDefault(); press(dir); }
  });
  b.addEventListener('keyup', (e) => {
    if (e.key === ' ' || e.key === 'Enter') release(dir);
  });
}

const KEYS = { ArrowUp: 'forward', ArrowDown: 'back', ArrowLeft: 'left', ArrowRight: 'right' };
window.addEventListener('keydown', (e) => {
  const dir = KEYS[e.key];
  if (!dir) return;
  e.preventDefault();
  press(dir);
});
window.addEventListener('keyup', (e) => {
  const dir = KEYS[e.key];
  if (dir) release(dir);
});
window.addEventListener('blur', releaseAll);
document.addEventListener('visibilitychange', () => { if (document.hidden) releaseAll(); });

// ---- e-stop -----------------------------------------------------------------------------------
$('btn-estop').addEventListener('click', async () => {
  releaseAll();
  try {
    const r = await api.estop();
    setEstopUi(!!(r && r.engaged));
  } catch (e) {
    showError(e);
  }
});
$('btn-release').addEventListener('click', async () => {
  try {
    const r = await api.releaseEstop();
    setEstopUi(!!(r && r.engaged));
  } catch (e) {
    showError(e);
  }
});

// ---- view tools -------------------------------------------------------------------------------
$('center').addEventListener('click', () => {
  if (!view.centerOnRobot()) showError('No robot pose yet: waiting for the live stream.');
});
$('follow').addEventListener('click', () => {
  view.follow = !view.follow;
  $('follow').setAttribute('aria-pressed', String(view.follow));
  if (view.follow) view.centerOnRobot();
});
$('map').addEventListener('viewmoved', () => $('follow').setAttribute('aria-pressed', 'false'));
$('fit').addEventListener('click', () => {
  view.follow = false;
  $('follow').setAttribute('aria-pressed', 'false');
  view.userMoved = false;
  view.fitMap();
});
// The planner's social costs, refreshed once a second while shown.
let costsTimer = null;
async function refreshCosts() {
  try {
    const costs = await api.socialCosts();
    // Costs may have been switched off while the request was in flight.
    if ($('costs').getAttribute('aria-pressed') === 'true') view.setCosts(costs);
  } catch (e) {
    /* next refresh retries */
  }
}
$('costs').addEventListener('click', () => {
  const on = $('costs').getAttribute('aria-pressed') !== 'true';
  $('costs').setAttribute('aria-pressed', String(on));
  clearInterval(costsTimer);
  if (on) {
    refreshCosts();
    costsTimer = setInterval(refreshCosts, 1000);
  } else {
    view.setCosts(null);
  }
});
// Map layers: the Layers panel's check boxes, remembered in this browser.
const LAYER_KEY = 'semnav.hiddenLayers';
function loadHiddenLayers() {
  try {
    const v = JSON.parse(localStorage.getItem(LAYER_KEY) || '[]');
    return Array.isArray(v) ? v.filter((l) => LAYERS.includes(l)) : [];
  } catch (e) {
    return [];
  }
}
const hiddenAtLoad = loadHiddenLayers();
for (const box of document.querySelectorAll('#layers-panel input[data-layer]')) {
  const name = box.dataset.layer;
  box.checked = !hiddenAtLoad.includes(name);
  view.setLayer(name, box.checked);
  box.addEventListener('change', () => {
    view.setLayer(name, box.checked);
    const hidden = new Set(loadHiddenLayers());
    if (box.checked) hidden.delete(name); else hidden.add(name);
    try { localStorage.setItem(LAYER_KEY, JSON.stringify([...hidden])); } catch (e) { /* private mode: not remembered */ }
  });
}
$('layers').addEventListener('click', () => {
  const panel = $('layers-panel');
  const open = panel.hidden;
  if (open) {  // just under the map tools, however many rows they wrap to (above the canvas on a phone)
    const stage = panel.parentElement.getBoundingClientRect(), tools = document.querySelector('.map-tools').getBoundingClientRect();
    panel.style.top = `${Math.round(Math.max(0, tools.bottom - stage.top) + 6)}px`;
  }
  panel.hidden = !open;
  $('layers').setAttribute('aria-expanded', String(open));
});
const zoomCenter = (f) => view.zoomAt(f, view.cssWidth / 2, view.cssHeight / 2);
// What of the canvas the map tools (floating over its top on a desktop) and the legend (over its
// bottom) cover: the view fits and centres the map in the rest, so neither hides any of it.
function mapInsets() {
  const c = $('map').getBoundingClientRect();
  const overlaps = (r) => r.width > 0 && r.height > 0 && r.bottom > c.top && r.top < c.bottom && r.right > c.left && r.left < c.right;
  let top = 0, bottom = 0;
  for (const b of document.querySelectorAll('.map-tools button')) {
    const r = b.getBoundingClientRect();
    if (overlaps(r)) top = Math.max(top, r.bottom - c.top + 6);
  }
  const legend = document.querySelector('.legend').getBoundingClientRect();
  if (overlaps(legend)) bottom = Math.max(bottom, c.bottom - legend.top + 4);
  return { top: Math.round(top), bottom: Math.round(bottom) };
}
const insetObserver = new ResizeObserver(() => view.setInsets(mapInsets()));
for (const el of [$('map'), document.querySelector('.map-tools'), document.querySelector('.legend')]) insetObserver.observe(el);
$('zoom-in').addEventListener('click', () => zoomCenter(1.4));
$('zoom-out').addEventListener('click', () => zoomCenter(1 / 1.4));

// ---- landmark details and renaming ----------------------------------------------------------------
const CLASS_WORDS = { surface: 'table top (horizontal plane)', floor: 'floor', wall: 'wall (vertical plane)', line: 'wall line', point: 'point', door_sign: 'door sign' };
function landmarkFacts(l) {
  const facts = [['kind', CLASS_WORDS[landmarkClass(l)] || l.kind], ['label', l.label || '— (none)']];
  if (l.kind === 'door_sign' && l.text) facts.push(['sign text', l.text]);
  const h = planeHeight(l);
  if (h !== null && Math.abs(h) > 0.1) facts.push(['height', `${fmt(h)} m`]);
  if (Array.isArray(l.hull) && l.hull.length >= 3) {
    const xs = l.hull.map((v) => v[0]), ys = l.hull.map((v) => v[1]);
    facts.push(['extent', `${fmt(Math.max(...xs) - Math.min(...xs), 1)} × ${fmt(Math.max(...ys) - Math.min(...ys), 1)} m`]);
  }
  if (l.line) facts.push(['length', `${fmt(Math.hypot(l.line.to[0] - l.line.from[0], l.line.to[1] - l.line.from[1]), 1)} m`]);
  const c = MapView.landmarkCenter(l);
  if (c) facts.push(['at', `${fmt(c.x, 1)}, ${fmt(c.y, 1)} m`]);
  facts.push(['seen', `${l.observations} times, ${fmt(l.first_seen, 0)}–${fmt(l.last_seen, 0)} s`]);
  return facts;
}

function renderDetails() {
  const box = $('lm-details');
  const l = app.selected != null && app.landmarks
    ? (app.landmarks.landmarks || []).find((q) => q.id === app.selected) : null;
  if (!l) { box.hidden = true; return; }
  box.hidden = false;
  $('lm-title').textContent = `Landmark ${l.id}${l.label ? ` “${l.label}”` : ''}`;
  $('lm-facts').replaceChildren(...landmarkFacts(l).flatMap(([k, v]) => {
    const dt = document.createElement('dt'); dt.textContent = k;
    const dd = document.createElement('dd'); dd.textContent = v;
    return [dt, dd];
  }));
  box.dataset.landmark = String(l.id);
  $('lm-clear').disabled = !l.label;
  $('lm-goto').disabled = false;
}

function selectLandmark(id) {
  app.selected = id;
  view.select(id);
  const l = id != null && app.landmarks ? (app.landmarks.landmarks || []).find((q) => q.id === id) : null;
  $('lm-label').value = l ? l.label : '';
  renderDetails();
}

$('lm-close').addEventListener('click', () => selectLandmark(null));
$('lm-rename-form').addEventListener('submit', async (e) => {
  e.preventDefault();
  const id = app.selected;
  const label = $('lm-label').value.trim();
  if (id == null) return;
  if (!label) { showError('Type a name first, or use Clear label.'); return; }
  try {
    await api.setLabel(id, label);
    await refreshLandmarks();
  } catch (err) {
    showError(err);
  }
});
$('lm-clear').addEventListener('click', async () => {
  if (app.selected == null) return;
  try {
    await api.clearLabel(app.selected);
    $('lm-label').value = '';
    await refreshLandmarks();
  } catch (err) {
    showError(err);
  }
});
$('lm-goto').addEventListener('click', () => {
  const l = app.landmarks && (app.landmarks.landmarks || []).find((q) => q.id === app.selected);
  if (l) goTo({ type: 'go_to', landmark_id: l.id }, l.label || `landmark ${l.id}`);
});

// ---- simulation: walk the user, make them point, run scenarios ---------------------------------------
const walker = new UserWalker({
  getState: () => app.lastState,
  getMap: () => app.map,
  onRoute: (r) => view.setWalkRoute(r ? [...r] : null),
  onError: (e) => showError(e),
});

function setHint(text) {
  $('map-hint').hidden = !text;
  $('map-hint').textContent = text || '';
}

function setPointMode(on) {
  app.pointMode = on;
  view.pointMode = on;
  $('btn-point').setAttribute('aria-pressed', String(on));
  setHint(on ? 'Click where the user should point (a table, a wall, a sign)' : '');
}

function renderSim(s) {
  $('sim-card').hidden = !s.simulated;
  if (!s.simulated) return;
  const u = s.sim && (s.sim.people || []).find((p) => p.is_user);
  let text = u ? `${u.name || 'the user'} is at ${fmt(u.x, 1)}, ${fmt(u.y, 1)} m` : 'no simulated user';
  if (view.walkRoute) text += ` · walking, ${view.walkRoute.length} waypoint${view.walkRoute.length > 1 ? 's' : ''} left`;
  $('sim-status').textContent = text;
}

$('map').addEventListener('userdrop', async (e) => {
  const { x, y } = e.detail;
  try {
    await walker.walkTo(x, y);
  } catch (err) {
    showError(`Cannot walk there: ${err.message}`);
  }
});

$('map').addEventListener('mapclick', async (e) => {
  const { x, y, landmark } = e.detail;
  if (app.pointMode) {
    setPointMode(false);
    const target = pointTargetFor(x, y, landmark);
    view.setPointTarget({ x: target[0], y: target[1] });
    setTimeout(() => view.setPointTarget(null), 5000);
    walker.stop();
    try {
      await api.simUserPoint(target);
    } catch (err) {
      showError(err);
    }
    return;
  }
  selectLandmark(landmark ? landmark.id : null);
});

$('btn-point').addEventListener('click', () => setPointMode(!app.pointMode));
$('btn-walk-stop').addEventListener('click', async () => {
  walker.stop();
  const u = walker.user();
  if (u) {
    try { await api.simUserWalk([u.x, u.y]); } catch (err) { showError(err); }
  }
});

function subscribe(f) {
  app.stateListeners.add(f);
  return () => app.stateListeners.delete(f);
}

function renderScenario(text, state) {
  const el = $('scenario-status');
  el.textContent = text;
  el.dataset.state = state;
  const running = state === 'running';
  $('btn-scenario-cancel').hidden = !running;
  for (const b of document.querySelectorAll('#scenarios button')) b.disabled = running;
}

async function runScenario(name) {
  const sc = SCENARIOS[name];
  if (!sc || app.scenario) return;
  const run = { name, step: '', canceled: false };
  app.scenario = run;
  const ctx = makeScenarioContext({
    getState: () => app.lastState,
    getLandmarks: () => app.landmarks,
    subscribe,
    walker,
    isCanceled: () => run.canceled,
    log: (text) => { run.step = text; renderScenario(`${sc.title}: ${text}…`, 'running'); },
    startGoTo: async (label) => {
      const t = await api.startTask({ type: 'go_to', label });
      if (t && t.id != null) app.taskLabels.set(t.id, label);
      return t;
    },
  });
  renderScenario(`${sc.title}: starting…`, 'running');
  try {
    const result = await sc.run(ctx);
    renderScenario(`${sc.title}: done — ${result}.`, 'done');
  } catch (err) {
    renderScenario(`${sc.title}: ${run.canceled ? 'canceled' : `stopped — ${describeError(err).replace(/^Unexpected error: /, '')}`}.`,
      run.canceled ? 'canceled' : 'failed');
  } finally {
    app.scenario = null;
    walker.stop();
    const el = $('scenario-status');
    $('btn-scenario-cancel').hidden = true;
    for (const b of document.querySelectorAll('#scenarios button')) b.disabled = false;
    el.dataset.state = el.dataset.state === 'running' ? 'done' : el.dataset.state;
  }
}

$('scenarios').replaceChildren(...Object.entries(SCENARIOS).map(([name, sc]) => {
  const b = document.createElement('button');
  b.type = 'button';
  b.dataset.scenario = name;
  b.textContent = sc.title;
  b.addEventListener('click', () => runScenario(name));
  return b;
}));
$('btn-scenario-cancel').addEventListener('click', () => {
  if (app.scenario) app.scenario.canceled = true;
  walker.stop();
});

loadMap();
connect();
