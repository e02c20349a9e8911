// Shared harness of the browser tests: command-line flags, a tiny test runner, a real
// semnav-server child process (restartable on the same port and database) and headless Debian
// chromium through playwright-core.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = path.dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
export const flag = (name, fallback) => {
  const i = args.indexOf(name);
  return i >= 0 && i + 1 < args.length ? args[i + 1] : fallback;
};
export const serverPath = flag('--server');
export const artifacts = path.resolve(flag('--artifacts', path.join(os.tmpdir(), 'semnav-browser-artifacts')));
export const webRoot = path.resolve(flag('--web-root', path.join(here, '..', '..', 'web_client')));
export const chromiumPath = flag('--chromium', process.env.CHROMIUM || '/usr/bin/chromium');
// Upper bound for waiting on the page or the server to answer (a click's effect, an API request's
// answer drawn; never an assertion). Waits on simulated progress use waitSim.
export const WAIT_MS = 20000;
// Wall-clock safety net of waitSim: this long without any sim time passing is a hung server or
// page (a loaded 2-core machine runs the simulation at 0.06-0.2x real time, never at 0).
export const HANG_MS = 2 * 60 * 1000;

fs.mkdirSync(artifacts, { recursive: true });
export const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'semnav-browser-'));

// ---- tiny harness ------------------------------------------------------------------------------
let passed = 0, failed = 0;
export class AssertionError extends Error {}
export function check(cond, message) {
  if (!cond) throw new AssertionError(message);
}
export async function test(name, fn) {
  const t0 = Date.now();
  try {
    await fn();
    passed++;
    console.log(`ok   - ${name} (${Date.now() - t0} ms)`);
    return true;
  } catch (e) {
    failed++;
    console.log(`FAIL - ${name}: ${e instanceof AssertionError ? e.message : e.stack || e}`);
    return false;
  }
}
export function fail(message) {
  failed++;
  console.log(`FAIL - ${message}`);
}

// ---- server ------------------------------------------------------------------------------------
export class Server {
  constructor(name, extraArgs = []) {
    this.db = path.join(tmp, `${name}.db`);
    this.extraArgs = extraArgs;
    this.port = 0;
    this.proc = null;
    this.log = '';
    this.base = null;
  }

  // Starts the server (on the port of the previous run, if any) and resolves its base URL.
  start() {
    return new Promise((resolve, reject) => {
      const argv = ['--port', String(this.port), '--host', '127.0.0.1', '--db', this.db, '--web-root', webRoot,
        ...this.extraArgs];
      const proc = spawn(serverPath, argv, { stdio: ['ignore', 'pipe', 'pipe'] });
      this.proc = proc;
      this.stopping = false;
      let out = '', listening = false;
      const timer = setTimeout(() => reject(new Error(`server did not report listening in time:\n${this.log}`)), 60000);
      proc.stdout.on('data', (d) => {
        out += d; this.log += d;
        const m = out.match(/semnav-server listening on (http:\/\/[^\s/]+)\//);
        if (m && !listening) {  // per process: an old one still prints while it stops
          listening = true;
          clearTimeout(timer);
          this.base = m[1];
          this.port = Number(new URL(m[1]).port);
          resolve(m[1]);
        }
      });
      proc.stderr.on('data', (d) => { this.log += d; });
      proc.on('exit', (code, sig) => {
        clearTimeout(timer);
        if (listening && proc === this.proc && !this.stopping) {
          // Died under the test (a crash): waits in sim time would never end, so fail now.
          fail(`semnav-server exited during the test (code ${code}, signal ${sig}); its last output:\n${this.tail(40)}`);
          finish();
        }
        reject(new Error(`server exited early (code ${code}, signal ${sig}):\n${this.log}`));
      });
    });
  }

  async stop() {
    const proc = this.proc;
    this.base = null;
    if (!proc || proc.exitCode !== null || proc.signalCode !== null) return;
    const exited = new Promise((r) => proc.once('exit', r));
    this.stopping = true;
    proc.kill('SIGTERM');
    const t = setTimeout(() => proc.kill('SIGKILL'), 10000);
    await exited;
    clearTimeout(t);
  }

  tail(lines = 30) { return this.log.split('\n').slice(-lines).join('\n'); }
}

// Starts `server` or reports the failure and exits; returns its base URL.
export async function startOrExit(server) {
  try {
    const base = await server.start();
    console.log(`server: ${base} (web root ${webRoot})`);
    return base;
  } catch (e) {
    fail(`start server: ${e.message}`);
    return finish();
  }
}

// Runs body(context, page) in a fresh browser context, then closes it and stops the server;
// prints the summary and exits.
export async function session(server, name, contextOptions, body) {
  let context = null, page = null;
  try {
    context = await newContext(name, contextOptions);
    page = context.pages()[0] || await context.newPage();
    await body(page);
  } catch (e) {
    fail(`browser session: ${e.stack || e}`);
  } finally {
    // A failed run leaves its trace (if the test started one, startTrace) next to the screenshots.
    if (failed && page && await page.evaluate(() => Array.isArray(window.__trace)).catch(() => false)) {
      await dumpTrace(page, `${name}-trace.jsonl`).catch(() => {});
    }
    if (context) await context.close().catch(() => {});
    // How long the run was in sim time and wall time (the CTest TIMEOUTs allow for slow machines).
    if (server.base) {
      const h = await getJson(server.base, '/api/v1/health').catch(() => null);
      const f = (v, n) => (v == null ? '?' : v.toFixed(n));
      if (h) console.log(`server: ${f(h.sim_time, 1)} s of sim time in ${f(h.uptime_s, 1)} s of wall time (realtime factor ${f(h.realtime_factor, 2)} now)`);
    }
    await server.stop();
  }
  finish(server.tail());
}

// Client (viewport) coordinates of a map point, for mouse and touch input.
export function clientPoint(page, x, y) {
  return page.evaluate(({ x, y }) => {
    const s = window.semnav.worldToScreen(x, y);
    const r = document.getElementById('map').getBoundingClientRect();
    return { x: r.left + s.x, y: r.top + s.y };
  }, { x, y });
}

// fetch, failing as a hung server when there is no answer within HANG_MS.
async function fetchWithin(url, init = {}) {
  try {
    return await fetch(url, { ...init, signal: AbortSignal.timeout(HANG_MS) });
  } catch (e) {
    if (e.name !== 'TimeoutError') throw e;
    throw new AssertionError(`hung: ${init.method || 'GET'} ${new URL(url).pathname} unanswered for ${HANG_MS / 1000} s ` +
      '(the safety net, not a speed check)');
  }
}

export async function getJson(base, p) {
  const r = await fetchWithin(base + p);
  check(r.ok, `GET ${p} answered ${r.status}`);
  return r.json();
}

export async function sendJson(base, method, p, body) {
  const r = await fetchWithin(base + p, {
    method, headers: { 'Content-Type': 'application/json' }, body: body === undefined ? undefined : JSON.stringify(body),
  });
  const text = await r.text();
  return { status: r.status, ok: r.ok, body: text ? JSON.parse(text) : null };
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// ---- waiting in simulated time -----------------------------------------------------------------
// Waits until pred(state, arg) is truthy and returns its value, or returns false once `simS`
// seconds of sim time have passed without it. Simulated progress is bounded in simulated time: a
// machine that runs the simulation slower than real time only makes the wait longer in wall time.
// `on` is a page or a server's base URL:
// - a page: pred runs in the page on window.semnav.lastState (the state the viewer shows; it may
//   read the DOM too) and its value must be JSON. It is evaluated from its source with
//   page.evaluate, polled from here: the viewer's Content-Security-Policy (no 'unsafe-eval')
//   forbids building it with new Function inside a waitForFunction poll. It sees no variables of
//   the test: pass them in `arg` (JSON).
// - a base URL: pred runs here on GET /api/v1/state and may be async (e.g. fetch the landmarks).
// HANG_MS of wall time in which no sim time passes fails the test as a hung server or page; a
// server that exits fails it at once (Server).
export async function waitSim(on, pred, simS, arg = null) {
  const inPage = typeof on !== 'string';
  const expr = inPage && `(async () => {
    const s = window.semnav && window.semnav.lastState;
    if (!s) return null;
    const v = await (${pred.toString()})(s, ${JSON.stringify(arg)});
    return { t: s.sim_time, v: v === undefined ? null : v };
  })()`;
  let t0 = null, t = null, moved = Date.now();
  for (;;) {
    let r = null;
    if (inPage) {
      r = await on.evaluate(expr);
    } else {
      const s = await getJson(on, '/api/v1/state');
      r = { t: s.sim_time, v: await pred(s, arg) };
    }
    if (r) {
      if (r.v) return r.v;
      if (r.t !== t) moved = Date.now();
      t = r.t;
      if (t0 === null) t0 = t;
      if (t - t0 > simS) return false;
    }
    if (Date.now() - moved > HANG_MS) throw new AssertionError(await hungMessage(inPage ? new URL(on.url()).origin : on, t, inPage));
    await sleep(100);
  }
}

// The failure of the safety net: the sim clock as last seen and as the server's health has it now.
async function hungMessage(base, t, inPage) {
  const h = await fetch(base + '/api/v1/health', { signal: AbortSignal.timeout(10000) }).then((r) => r.json())
    .catch((e) => ({ error: `GET /api/v1/health: ${e.message}` }));
  return `hung: no sim time passed ${inPage ? 'in the page ' : ''}for ${HANG_MS / 1000} s of wall time ` +
    `(the safety net, not a speed check; last seen at t=${t == null ? '?' : t.toFixed(2)} s); the server's health: ` +
    (h.error ? h.error : `sim_time ${h.sim_time}, realtime_factor ${h.realtime_factor}`);
}

// ---- browser helpers ---------------------------------------------------------------------------
const CHROMIUM_ARGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync'];
export async function newContext(name, options) {
  const dir = fs.mkdtempSync(path.join(tmp, `profile-${name}-`));
  const context = await chromium.launchPersistentContext(dir, {
    executablePath: chromiumPath, headless: true, args: CHROMIUM_ARGS, ...options,
  });
  context.setDefaultTimeout(WAIT_MS);
  return context;
}

// Collects uncaught page errors and console errors; `allowed` matches expected console errors.
// A task heartbeat the robot loop did not take within the API's command timeout (2 s of wall
// time; a loaded machine's loop can miss it) is answered 503 and never runs. The page renews the
// task every 0.5 s and ignores that answer (app.js keepTaskAlive), so it is no problem of the
// page: heartbeats that stop coming show as the task aborting ("heartbeat lapsed"). The first is
// logged.
const isHeartbeat = (url) => /^\/api\/v1\/tasks\/\d+\/heartbeat$/.test(new URL(url).pathname);
const LATE = /did not answer in time|answer did not come in time/;

export function watchPage(page, label, allowed = /status of 409/) {
  const problems = [];
  let late = 0;
  page.on('pageerror', (e) => problems.push(`${label}: uncaught ${e.message}`));
  page.on('console', (m) => {
    if (m.type() !== 'error' || allowed.test(m.text())) return;
    const url = m.location() && m.location().url;
    if (url && /status of 503/.test(m.text()) && isHeartbeat(url)) return;  // its body is checked below
    problems.push(`${label}: console error ${m.text()}${url ? ` (${url})` : ''}`);
  });
  // A server error's body says why (e.g. 503 "robot loop did not answer in time"). Allowed as
  // the console error Chromium logs for it is allowed.
  page.on('response', async (r) => {
    const logged = `Failed to load resource: the server responded with a status of ${r.status()}`;
    if (r.status() < 500 || allowed.test(logged)) return;
    let body = '';
    try { body = (await r.text()).slice(0, 300); } catch { /* page gone */ }
    if (r.status() === 503 && isHeartbeat(r.url()) && LATE.test(body)) {
      if (late++ === 0) console.log(`     ${label}: a heartbeat was answered 503 (the loop was late): ${body}`);
      return;
    }
    problems.push(`${label}: ${r.request().method()} ${new URL(r.url()).pathname} -> ${r.status()} ${body}`);
  });
  return problems;
}

export const nextFrames = (page) =>
  page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));

export async function waitLive(page, timeout = WAIT_MS) {
  await page.waitForFunction(() => window.semnav && window.semnav.map && window.semnav.connected &&
    window.semnav.lastState && window.semnav.lastState.robot && window.semnav.frames > 0, null, { timeout });
  await nextFrames(page);  // at least one frame drawn with the state present
}

// RGBA of the canvas at CSS-pixel points (x, y) relative to the canvas.
export function samplePixels(page, points) {
  return page.evaluate((pts) => {
    const c = document.getElementById('map');
    const k = c.width / c.getBoundingClientRect().width;
    const ctx = c.getContext('2d');
    return pts.map((p) => Array.from(ctx.getImageData(Math.round(p.x * k), Math.round(p.y * k), 1, 1).data));
  }, points);
}

// How many canvas pixels in a CSS-px box around (x, y) satisfy a colour predicate given as the
// source of a function ([r, g, b]) => boolean.
export function countPixels(page, x, y, halfW, halfH, predicateSource) {
  return page.evaluate(({ x, y, halfW, halfH, src }) => {
    const pred = new Function('return ' + src)();
    const c = document.getElementById('map');
    const k = c.width / c.getBoundingClientRect().width;
    const x0 = Math.max(0, Math.round((x - halfW) * k)), y0 = Math.max(0, Math.round((y - halfH) * k));
    const w = Math.min(c.width - x0, Math.round(2 * halfW * k)), h = Math.min(c.height - y0, Math.round(2 * halfH * k));
    if (w <= 0 || h <= 0) return 0;
    const d = c.getContext('2d').getImageData(x0, y0, w, h).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (pred([d[i], d[i + 1], d[i + 2]])) n++;
    return n;
  }, { x, y, halfW, halfH, src: predicateSource });
}

export const isRobotBlue = ([r, g, b]) => b > 150 && r < 90 && g < 150;
export const isDark = ([r, g, b]) => r + g + b < 240;
export const isLight = ([r, g, b]) => r > 225 && g > 225 && b > 225;

export async function checkRobotDrawn(page) {
  const pos = await page.evaluate(() => window.semnav.robotScreenPos());
  check(pos && Number.isFinite(pos.x) && Number.isFinite(pos.y), 'robotScreenPos() gave no position');
  const size = await page.evaluate(() => {
    const r = document.getElementById('map').getBoundingClientRect();
    return { w: r.width, h: r.height };
  });
  check(pos.x >= 0 && pos.y >= 0 && pos.x < size.w && pos.y < size.h,
    `robot is off the canvas at (${pos.x.toFixed(0)}, ${pos.y.toFixed(0)}) in ${size.w}x${size.h}`);
  // Sample the centre and a ring at 60 % of the footprint radius, away from the heading mark.
  const r = pos.radius * 0.6;
  const pts = [{ x: pos.x, y: pos.y }, { x: pos.x - r, y: pos.y }, { x: pos.x, y: pos.y + r }, { x: pos.x, y: pos.y - r }];
  const px = await samplePixels(page, pts);
  const blue = px.filter(isRobotBlue).length;
  check(blue >= 3, `robot colour not found at its screen position: ${JSON.stringify(px)}`);
  return pos;
}

// Elements wider than the viewport, buttons under 40 px and horizontal scrolling, at the page's
// current viewport.
export function layoutProblems(page) {
  return page.evaluate(() => {
    const vw = document.documentElement.clientWidth;
    const over = [];
    for (const el of document.querySelectorAll('body *')) {
      const r = el.getBoundingClientRect();
      if (r.width === 0 && r.height === 0) continue;
      if (r.right > vw + 0.5 || r.left < -0.5) over.push(`${el.tagName.toLowerCase()}#${el.id}.${el.className} [${r.left.toFixed(0)},${r.right.toFixed(0)}]`);
    }
    const small = [...document.querySelectorAll('button')]
      .filter((b) => b.offsetParent !== null)
      .map((b) => ({ id: b.id || b.textContent, ...b.getBoundingClientRect().toJSON() }))
      .filter((b) => b.width < 40 || b.height < 40).map((b) => b.id);
    return { vw, scrollWidth: document.documentElement.scrollWidth, over, small, innerWidth: window.innerWidth };
  });
}

// Usability of app controls at the current viewport: for each selector, whether it is visible,
// whether any two of them overlap, and whether, scrolled into view, the control itself receives
// a tap at its centre and at its four inner corners (nothing - a banner, the header, the map's
// tools - covers it). A control in a fixed-position bar (the phone's e-stop bar) stays put while
// the page scrolls under it: it must not overlap another fixed control, it must take the taps with
// the page scrolled to the top and to the bottom, and every other control, scrolled into view,
// must lie wholly clear of it. Returns { boxes, problems }.
export function controlProblems(page, selectors) {
  return page.evaluate((sels) => {
    const problems = [];
    const boxes = {};
    const els = [];
    for (const sel of sels) {
      const el = document.querySelector(sel);
      if (!el) { problems.push(`${sel}: missing`); continue; }
      const r = el.getBoundingClientRect();
      const cs = getComputedStyle(el);
      if (el.offsetParent === null || r.width === 0 || r.height === 0 || cs.visibility !== 'visible' || Number(cs.opacity) === 0) {
        problems.push(`${sel}: not visible`);
        continue;
      }
      els.push([sel, el]);
    }
    // Whether the element is in a fixed-position box (it does not scroll with the page).
    const fixed = (el) => {
      for (let e = el; e && e !== document.documentElement; e = e.parentElement) if (getComputedStyle(e).position === 'fixed') return true;
      return false;
    };
    const isFixed = new Map(els.map(([sel, el]) => [sel, fixed(el)]));
    // Overlap in document coordinates (independent of scrolling); of two fixed controls, in the
    // viewport.
    const docBox = (el) => {
      const r = el.getBoundingClientRect();
      const dx = fixed(el) ? 0 : scrollX, dy = fixed(el) ? 0 : scrollY;
      return { l: r.left + dx, t: r.top + dy, r: r.right + dx, b: r.bottom + dy };
    };
    const overlap = (a, b) => [Math.min(a.r, b.r) - Math.max(a.l, b.l), Math.min(a.b, b.b) - Math.max(a.t, b.t)];
    for (let i = 0; i < els.length; i++) {
      const a = docBox(els[i][1]);
      boxes[els[i][0]] = { x: a.l, y: a.t, w: a.r - a.l, h: a.b - a.t, fixed: isFixed.get(els[i][0]) };
      for (let j = i + 1; j < els.length; j++) {
        if (isFixed.get(els[i][0]) !== isFixed.get(els[j][0])) continue;  // checked scrolled, below
        const [ox, oy] = overlap(a, docBox(els[j][1]));
        if (ox > 0.5 && oy > 0.5) problems.push(`${els[i][0]} overlaps ${els[j][0]} (${ox.toFixed(0)}x${oy.toFixed(0)} px)`);
      }
    }
    const tapProblem = (sel, el) => {
      const r = el.getBoundingClientRect();
      const inset = Math.min(4, r.width / 4, r.height / 4);
      const pts = [[(r.left + r.right) / 2, (r.top + r.bottom) / 2], [r.left + inset, r.top + inset], [r.right - inset, r.top + inset],
        [r.left + inset, r.bottom - inset], [r.right - inset, r.bottom - inset]];
      for (const [x, y] of pts) {
        const hit = document.elementFromPoint(x, y);
        if (!(hit && (hit === el || el.contains(hit)))) {
          const what = hit ? `${hit.tagName.toLowerCase()}${hit.id ? '#' + hit.id : ''}${hit.className ? '.' + String(hit.className).split(' ')[0] : ''}` : 'nothing';
          return `${sel}: a tap at (${x.toFixed(0)}, ${y.toFixed(0)}) hits ${what}`;
        }
      }
      return null;
    };
    const fixedEls = els.filter(([sel]) => isFixed.get(sel));
    for (const [sel, el] of els) {
      if (isFixed.get(sel)) {
        for (const [where, y] of [['top', 0], ['bottom', document.documentElement.scrollHeight]]) {
          window.scrollTo(0, y);
          const p = tapProblem(sel, el);
          if (p) { problems.push(`${p} (page scrolled to the ${where})`); break; }
        }
        continue;
      }
      el.scrollIntoView({ block: 'center', inline: 'nearest' });
      const p = tapProblem(sel, el);
      if (p) problems.push(p);
      const r = el.getBoundingClientRect();
      for (const [fsel, fel] of fixedEls) {
        const f = fel.getBoundingClientRect();
        const [ox, oy] = overlap({ l: r.left, t: r.top, r: r.right, b: r.bottom }, { l: f.left, t: f.top, r: f.right, b: f.bottom });
        if (ox > 0.5 && oy > 0.5) problems.push(`${sel}, scrolled into view, is under ${fsel} (${ox.toFixed(0)}x${oy.toFixed(0)} px)`);
      }
    }
    window.scrollTo(0, 0);
    return { boxes, problems };
  }, selectors);
}

// Prints the summary line CTest matches, cleans up and exits.
export function finish(extraLog = '') {
  if (failed && extraLog) console.log(`server log:\n${extraLog}`);
  fs.rmSync(tmp, { recursive: true, force: true });
  console.log(`artifacts: ${artifacts}`);
  console.log(`browser: ${passed} passed, ${failed} failed`);
  process.exit(failed ? 1 : 0);
}

if (!serverPath) {
  console.error(`usage: ${path.basename(process.argv[1])} --server <semnav-server> --artifacts <dir>`);
  console.log('browser: 0 passed, 1 failed');
  process.exit(2);
}

// One line on what the robot is doing, for failure messages: pose, the command it was sent and
// what the safety gate did to it, its task (type, state, reason, phase, feedback text) and where
// the simulated user is.
export function robotSummary(page) {
  return page.evaluate(() => {
    const s = window.semnav.lastState;
    if (!s) return 'no robot state yet';
    const f = (v) => (v == null ? '?' : Number(v).toFixed(2));
    const p = s.robot.pose, c = s.command || {}, g = s.safety || {}, t = (s.tasks || [])[0];
    const u = s.sim && s.sim.people.find((q) => q.is_user);
    const st = t && t.feedback && t.feedback.strings ? t.feedback.strings : {};
    return `t=${f(s.sim_time)} robot (${f(p.x)}, ${f(p.y)}, ${f(p.theta)}) cmd (${f(c.linear)}, ${f(c.angular)})` +
      ` gate "${g.reason || ''}" clearance ${f(g.clearance_m)} m; ` +
      (t ? `task ${t.type}/${t.state}${t.reason ? ` (${t.reason})` : ''} ${st.behavior || ''}/${st.phase || ''} "${t.feedback ? t.feedback.text : ''}"` : 'no task') +
      (u ? `; user (${f(u.x)}, ${f(u.y)})` : '');
  });
}

// A compact trace of what the robot did, sampled in the page every 100 ms of wall time (one row
// per new state): [sim_time, robot x, y, theta, v, user truth [x, y], tracks [[id, x, y]],
// "task type/state behaviour/phase feedback text", gate clearance, command sent [v, w], gate
// reason]. dumpTrace writes it (JSON lines) to the artifacts directory, for a failed step. Every
// new contact of the simulated base is kept in window.__contacts.
export async function startTrace(page) {
  await page.evaluate(() => {
    window.__trace = [];
    // Every new contact of the simulated base (sim.contacts going up), with what was going on.
    window.__contacts = [];
    let last = -1, contacts = 0;
    setInterval(() => {
      const s = window.semnav.lastState;
      if (!s || s.sim_time === last) return;
      last = s.sim_time;
      if (s.sim && s.sim.contacts > contacts) {
        contacts = s.sim.contacts;
        const t = (s.tasks || [])[0], r = s.robot.pose;
        const near = s.sim.people.map((p) => `${p.name} at ${Math.hypot(p.x - r.x, p.y - r.y).toFixed(2)} m`).join(', ');
        window.__contacts.push(`t=${s.sim_time.toFixed(2)} robot (${r.x.toFixed(2)}, ${r.y.toFixed(2)}, ${r.theta.toFixed(2)}) ` +
          `v (${s.robot.velocity.linear.toFixed(2)}, ${s.robot.velocity.angular.toFixed(2)}) ${t ? `${t.type}/${t.state} "${t.feedback.text}"` : 'no task'}; ${near}`);
      }
      const u = s.sim && s.sim.people.find((p) => p.is_user), t = (s.tasks || [])[0];
      const f = (v) => Math.round(v * 100) / 100;
      const st = t && t.feedback && t.feedback.strings ? t.feedback.strings : {};
      window.__trace.push([f(s.sim_time), f(s.robot.pose.x), f(s.robot.pose.y), f(s.robot.pose.theta),
        f(s.robot.velocity.linear), u ? [f(u.x), f(u.y)] : null, s.people.map((p) => [p.track_id, f(p.x), f(p.y)]),
        t ? `${t.type}/${t.state} ${st.behavior}/${st.phase} ${t.feedback.text}` : '',
        s.safety && s.safety.clearance_m != null ? f(s.safety.clearance_m) : null,
        s.command ? [f(s.command.linear), f(s.command.angular)] : null, s.safety ? s.safety.reason : null]);
    }, 100);
  });
}
export async function dumpTrace(page, name) {
  const rows = await page.evaluate(() => window.__trace || []);
  fs.writeFileSync(path.join(artifacts, name), rows.map((r) => JSON.stringify(r)).join('\n') + '\n');
  console.log(`     trace: ${path.join(artifacts, name)} (${rows.length} states)`);
}
