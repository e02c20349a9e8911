#!/usr/bin/env node
// End-to-end test of the web viewer: a real semnav-server, headless Debian chromium, the page's
// debug hooks (window.semnav), canvas pixels and the REST API.
//   node viewer.test.mjs --server <semnav-server> --artifacts <dir> [--web-root <dir>]
// Prints "browser: N passed, M failed" last and exits non-zero on any failure.
import path from 'node:path';
import {
  artifacts, check, checkRobotDrawn, countPixels, getJson, isDark, isLight, nextFrames, samplePixels, Server, session,
  startOrExit, test, waitLive, waitSim, watchPage, WAIT_MS,
} from './harness.mjs';

// Bounds in sim time on what the simulation does: the mapper mapping the corridor's planes and
// wall lines (keyframes while the robot stands and follows), a labeling session after the user's
// 4 s gesture (it ends by itself: labeled, nothing pointed at, or not in time), a follow or go to
// task starting, a short go to ending (it aborts by itself after 15 s without getting closer).
const MAPPED_S = 60, LABELED_S = 30, TASK_S = 15, GO_TO_S = 120;
const HOLD_S = 1.5;  // s of sim time the forward button is held

// Checks the grid is drawn y-up: occupied cells (whose vertically mirrored cell is free) are dark
// on screen and the mirrored cells are light. Only cells on the canvas and >= 3 px wide are used.
async function checkMapPixels(page, map) {
  const view = await page.evaluate(() => {
    const r = document.getElementById('map').getBoundingClientRect();
    return { w: r.width, h: r.height, scale: window.semnav.scale, robot: window.semnav.lastState.robot.pose };
  });
  const { width: W, height: H, cells, resolution: res, origin } = map;
  check(view.scale * res >= 3, `cells are only ${(view.scale * res).toFixed(2)} px wide; zoom in first`);
  const candidates = [];
  for (let i = 0; i < W * H; i++) {
    const col = i % W, row = Math.floor(i / W);
    if (cells[i] !== 100 || cells[(H - 1 - row) * W + col] !== 0) continue;
    const x = origin.x + (col + 0.5) * res, y = origin.y + (row + 0.5) * res;
    const my = origin.y + (H - 1 - row + 0.5) * res;
    if (Math.hypot(x - view.robot.x, y - view.robot.y) < 1.0 || Math.hypot(x - view.robot.x, my - view.robot.y) < 1.0) continue;
    candidates.push({ occ: { x, y }, free: { x, y: my } });
  }
  const screen = await page.evaluate((ps) => ps.map((p) => ({
    occ: window.semnav.worldToScreen(p.occ.x, p.occ.y), free: window.semnav.worldToScreen(p.free.x, p.free.y),
  })), candidates);
  const inside = (p) => p.x >= 2 && p.y >= 2 && p.x < view.w - 2 && p.y < view.h - 2;
  const visible = screen.filter((s) => inside(s.occ) && inside(s.free));
  const stride = Math.max(1, Math.floor(visible.length / 80));
  const picks = visible.filter((_, i) => i % stride === 0).slice(0, 80);
  check(picks.length >= 10, `too few visible occupied cells with a free mirror cell (${picks.length})`);
  const occPx = await samplePixels(page, picks.map((s) => s.occ));
  const freePx = await samplePixels(page, picks.map((s) => s.free));
  const dark = occPx.filter(isDark).length, light = freePx.filter(isLight).length;
  // Scan dots, people and overlays may cover a few samples; the grid itself must dominate.
  check(dark >= 0.85 * picks.length, `only ${dark}/${picks.length} occupied cells are drawn dark`);
  check(light >= 0.85 * picks.length, `only ${light}/${picks.length} free cells are drawn light`);
  return { samples: picks.length, dark, light };
}

// ---- the tests ---------------------------------------------------------------------------------
const server = new Server('viewer-test');
const base = await startOrExit(server);

await session(server, 'desktop', { viewport: { width: 1280, height: 800 } }, async (page) => {
  const pageProblems = watchPage(page, 'desktop');

  await test('desktop: map and robot are drawn', async () => {
    await page.goto(base + '/', { waitUntil: 'load' });
    await waitLive(page);
    const apiMap = await getJson(base, '/api/v1/map');
    const pageMap = await page.evaluate(() => {
      const m = window.semnav.map;
      return { width: m.width, height: m.height, resolution: m.resolution, n: m.cells.length };
    });
    check(pageMap.width === apiMap.width && pageMap.height === apiMap.height && pageMap.n === apiMap.cells.length,
      `page map ${JSON.stringify(pageMap)} differs from the API's ${apiMap.width}x${apiMap.height}`);
    const pos = await checkRobotDrawn(page);
    // Zoom in (buttons zoom about the canvas centre) until a cell spans >= 3 px, then sample.
    const scale0 = await page.evaluate(() => window.semnav.scale);
    for (let i = 0; i < 8 && (await page.evaluate(() => window.semnav.scale)) * apiMap.resolution < 3.5; i++) {
      await page.click('#zoom-in');
    }
    const scale1 = await page.evaluate(() => window.semnav.scale);
    check(scale1 > scale0, `zoom-in did not zoom (${scale0} -> ${scale1} px/m)`);
    await nextFrames(page);
    const grid = await checkMapPixels(page, apiMap);
    const status = await page.textContent('#conn');
    check(/live/.test(status), `status bar says "${status}", expected live`);
    console.log(`     map ${apiMap.width}x${apiMap.height} @ ${apiMap.resolution} m; grid samples ${grid.dark}/${grid.samples} dark, ` +
      `${grid.light}/${grid.samples} light; robot at (${pos.x.toFixed(0)}, ${pos.y.toFixed(0)}) px`);
    check(pageProblems.length === 0, pageProblems.join('; '));
  });

  await test('desktop: dragging pans the map; the wheel zooms about the cursor', async () => {
    const box = await page.$eval('#map', (el) => { const b = el.getBoundingClientRect(); return { x: b.left, y: b.top, w: b.width, h: b.height }; });
    // Press well away from the robot and the simulated user (a press on the user drags them).
    const avoid = [await page.evaluate(() => window.semnav.robotScreenPos()), await page.evaluate(() => window.semnav.userScreenPos())]
      .filter((q) => q && Number.isFinite(q.x));
    const starts = [[0.25, 0.25], [0.75, 0.25], [0.25, 0.75], [0.75, 0.75]].map(([fx, fy]) => ({ x: fx * box.w, y: fy * box.h }));
    const far = (q) => Math.min(...avoid.map((a) => Math.hypot(a.x - q.x, a.y - q.y)), Infinity);
    const q = starts.reduce((a, b) => (far(b) > far(a) ? b : a));
    const toScreen = (x, y) => page.evaluate(([wx, wy]) => window.semnav.worldToScreen(wx, wy), [x, y]);
    const o0 = await toScreen(0, 0);
    await page.mouse.move(box.x + q.x, box.y + q.y);
    await page.mouse.down();
    await page.mouse.move(box.x + q.x + 60, box.y + q.y + 30, { steps: 6 });
    await page.mouse.up();
    const o1 = await toScreen(0, 0);
    check(Math.abs(o1.x - o0.x - 60) <= 2 && Math.abs(o1.y - o0.y - 30) <= 2,
      `a 60 x 30 px drag moved the map by ${(o1.x - o0.x).toFixed(1)} x ${(o1.y - o0.y).toFixed(1)} px`);
    // The world point under the cursor (the view is axis-aligned) stays under it while zooming.
    const p = { x: q.x + 60, y: q.y + 30 };
    const a = await toScreen(0, 0), bx = await toScreen(1, 0), by = await toScreen(0, 1);
    const w = { x: (p.x - a.x) / (bx.x - a.x), y: (p.y - a.y) / (by.y - a.y) };
    const s0 = await page.evaluate(() => window.semnav.scale);
    await page.mouse.wheel(0, -200);
    await page.waitForFunction((s) => window.semnav.scale > s * 1.2, s0, { timeout: WAIT_MS });
    const s1 = await page.evaluate(() => window.semnav.scale);
    const pw = await toScreen(w.x, w.y);
    console.log(`     drag panned ${(o1.x - o0.x).toFixed(1)} x ${(o1.y - o0.y).toFixed(1)} px; wheel zoomed ${(s1 / s0).toFixed(2)}x, ` +
      `the point under the cursor moved ${Math.hypot(pw.x - p.x, pw.y - p.y).toFixed(1)} px`);
    check(Math.hypot(pw.x - p.x, pw.y - p.y) <= 2, `the wheel zoom moved the point under the cursor by ${Math.hypot(pw.x - p.x, pw.y - p.y).toFixed(1)} px`);
    await page.click('#fit');
    await nextFrames(page);
    check(pageProblems.length === 0, pageProblems.join('; '));
  });

  await test('desktop: holding forward drives the robot forward', async () => {
    await waitLive(page);
    const before = await page.evaluate(() => window.semnav.lastState);
    const apiBefore = await getJson(base, '/api/v1/state');
    const btn = await page.locator('#btn-forward').boundingBox();
    check(btn, 'forward button not visible');
    await page.mouse.move(btn.x + btn.width / 2, btn.y + btn.height / 2);
    await page.mouse.down();
    // Held for HOLD_S of sim time (the page resends the command every 100 ms of wall time, as
    // long as the button is down). The state with the fastest forward command over the hold,
    // sampled in the page every 20 ms (the user stands 1.2 m in front: the gate stops the robot
    // short of them before the hold ends, so the last state's command is zero).
    const t0 = await page.evaluate(() => {
      window.__hold = { best: window.semnav.lastState };
      window.__hold.timer = setInterval(() => {
        const s = window.semnav.lastState, h = window.__hold;
        if (s && s.command && (!h.best || s.command.linear > h.best.command.linear)) h.best = s;
      }, 20);
      return window.semnav.lastState.sim_time;
    });
    await waitSim(page, (s, a) => s.sim_time - a.t0 >= a.hold, HOLD_S + 1, { t0, hold: HOLD_S });
    const during = await page.evaluate(() => { clearInterval(window.__hold.timer); return window.__hold.best; });
    await page.mouse.up();
    // Wait for the robot to come to rest after the zero command.
    check(await waitSim(page, (s, tick) => s.tick > tick && Math.abs(s.command.linear) < 1e-9 && Math.abs(s.robot.velocity.linear) < 0.02,
      5, during.tick), 'the robot did not come to rest within 5 s of sim time after the button was released');
    const after = await page.evaluate(() => window.semnav.lastState);
    const apiAfter = await getJson(base, '/api/v1/state');
    const p0 = before.robot.pose, p1 = after.robot.pose;
    const fwd = (p1.x - p0.x) * Math.cos(p0.theta) + (p1.y - p0.y) * Math.sin(p0.theta);
    const q0 = apiBefore.robot.pose, q1 = apiAfter.robot.pose;
    const apiFwd = (q1.x - q0.x) * Math.cos(q0.theta) + (q1.y - q0.y) * Math.sin(q0.theta);
    console.log(`     moved ${fwd.toFixed(3)} m forward (page state), ${apiFwd.toFixed(3)} m (GET /api/v1/state); ` +
      `peak command ${during.command.linear.toFixed(2)} m/s, sim time ${before.sim_time.toFixed(1)} -> ${after.sim_time.toFixed(1)} s`);
    check(during.command.linear > 0, `no forward command while held (command ${JSON.stringify(during.command)})`);
    check(during.teleop_active === true, 'teleop_active was false while the button was held');
    check(fwd > 0.1, `robot moved only ${fwd.toFixed(3)} m forward in the page's state`);
    check(apiFwd > 0.1, `robot moved only ${apiFwd.toFixed(3)} m forward according to the API`);
    check(Math.abs(p1.theta - p0.theta) < 0.2, `heading changed by ${(p1.theta - p0.theta).toFixed(3)} rad driving straight`);
    await page.click('#center');
    await nextFrames(page);
    await checkRobotDrawn(page);
    const centred = await page.evaluate(() => {
      const p = window.semnav.robotScreenPos();
      const r = document.getElementById('map').getBoundingClientRect();
      return { dx: p.x - r.width / 2, dy: p.y - r.height / 2 };
    });
    check(Math.hypot(centred.dx, centred.dy) < 40, `center-on-robot left the robot ${JSON.stringify(centred)} px off centre`);
    const zs0 = await page.evaluate(() => window.semnav.scale);
    await page.click('#zoom-out');
    const zs1 = await page.evaluate(() => window.semnav.scale);
    check(zs1 < zs0, `zoom-out did not zoom out (${zs0} -> ${zs1} px/m)`);
    await page.click('#fit');
    await nextFrames(page);
    await checkRobotDrawn(page);
    await nextFrames(page);
    await page.screenshot({ path: path.join(artifacts, 'viewer-desktop.png') });
    check(pageProblems.length === 0, pageProblems.join('; '));
  });

  await test('desktop: E-STOP is shown, blocks driving and releases', async () => {
    await page.click('#btn-estop');
    await page.waitForFunction(() => document.getElementById('estop-state').dataset.engaged === 'true' &&
      window.semnav.lastState.estop.engaged === true, null, { timeout: WAIT_MS });
    const label = await page.textContent('#estop-state');
    check(/E-STOP ENGAGED/.test(label), `e-stop label reads "${label}"`);
    check(await page.isVisible('#estop-banner'), 'e-stop banner not visible');
    const st = await getJson(base, '/api/v1/state');
    check(st.estop && st.estop.engaged === true, 'API does not report the e-stop engaged');
    await page.waitForSelector('#events li[data-event="estop_engaged"]', { timeout: WAIT_MS });
    // Driving while e-stopped is refused and the refusal is shown in words.
    await page.keyboard.down('ArrowUp');
    await page.waitForSelector('#error:not([hidden])', { timeout: WAIT_MS });
    await page.keyboard.up('ArrowUp');
    const msg = (await page.textContent('#error-text')).trim();
    check(msg.length > 10 && !/^\{/.test(msg), `error shown is not plain words: "${msg}"`);
    console.log(`     refusal shown: "${msg}"`);
    await page.screenshot({ path: path.join(artifacts, 'viewer-desktop-estop.png') });
    await page.click('#btn-release');
    await page.waitForFunction(() => document.getElementById('estop-state').dataset.engaged === 'false' &&
      window.semnav.lastState.estop.engaged === false, null, { timeout: WAIT_MS });
    check(!(await page.isVisible('#estop-banner')), 'e-stop banner still visible after release');
    check(pageProblems.length === 0, pageProblems.join('; '));
  });

  await test('desktop: Follow me follows the user with a planned path; Stop cancels', async () => {
    await page.click('#btn-follow');
    check(await waitSim(page, (s) => {
      const t = (s.tasks || [])[0];
      return t && t.type === 'follow' && t.state === 'executing' && t.feedback.target_person !== null &&
        (t.feedback.paths.planned_trajectory || []).length > 1;
    }, TASK_S), `the follow task did not execute with a planned path within ${TASK_S} s of sim time`);
    check(await waitSim(page, () => {
      const el = document.getElementById('task-status');
      return el.dataset.type === 'follow' && el.dataset.state === 'executing' && /^Following person T\d+/.test(el.textContent);
    }, TASK_S), `the task status did not say "Following person" within ${TASK_S} s of sim time`);
    const t = await page.evaluate(() => window.semnav.lastState.tasks[0]);
    const people = await page.evaluate(() => window.semnav.lastState.people);
    check(people.some((p) => p.track_id === t.feedback.target_person),
      `followed track ${t.feedback.target_person} is not among the tracked people`);
    const d = t.feedback.values.distance_m;
    check(d > 0.5 && d < 2.0, `following distance ${d} m is implausible for the user 1.2 m ahead`);
    const status = await page.textContent('#task-status');
    console.log(`     task status: "${status}"; ${t.feedback.paths.planned_trajectory.length} planned poses`);
    // Context-aware following (paper 6.2) is on by default: the phase line says so.
    check(t.feedback.values.context_aware === 1, `context_aware feedback is ${t.feedback.values.context_aware}`);
    check(typeof t.feedback.strings.phase === 'string', 'no phase in the follow feedback');
    const phaseEl = await page.$eval('#context-phase', (el) => ({ text: el.textContent, phase: el.dataset.phase }));
    check(phaseEl.phase === t.feedback.strings.phase || phaseEl.phase === 'following',
      `viewer phase ${phaseEl.phase} vs API ${t.feedback.strings.phase}`);
    check(/^context: /.test(phaseEl.text) && !/off/.test(phaseEl.text), `phase line reads "${phaseEl.text}"`);
    await page.screenshot({ path: path.join(artifacts, 'viewer-desktop-follow.png') });
    await page.click('#btn-stop-task');
    await page.waitForFunction(() => document.getElementById('task-status').dataset.state === 'canceled' &&
      /^Stopped following/.test(document.getElementById('task-status').textContent), null, { timeout: WAIT_MS });
    const api = await getJson(base, `/api/v1/tasks/${t.id}`);
    check(api.state === 'canceled', `API says the task is ${api.state} after Stop`);
    await page.waitForSelector('#events li[data-event="task_update"]', { timeout: WAIT_MS });
    check(pageProblems.length === 0, pageProblems.join('; '));
  });

  await test('desktop: the semantic map (plane hulls, wall lines) from the mapper is drawn', async () => {
    check(await waitSim(page, () => {
      const m = window.semnav.landmarks;
      return m && (m.landmarks || []).some((l) => l.kind === 'plane' && l.hull.length >= 3);
    }, MAPPED_S), `no plane landmark in the page within ${MAPPED_S} s of sim time`);
    const sem = await page.evaluate(() => window.semnav.landmarks);
    const api = await getJson(base, '/api/v1/landmarks');
    check(api.version >= sem.version, `page map version ${sem.version} is ahead of the API's ${api.version}`);
    const planes = sem.landmarks.filter((l) => l.kind === 'plane').length;
    const lines = sem.landmarks.filter((l) => l.kind === 'line').length;
    console.log(`     ${planes} plane and ${lines} line landmarks after ${sem.keyframes} keyframes (version ${sem.version})`);
    await page.click('#fit');
    await nextFrames(page);
    await page.screenshot({ path: path.join(artifacts, 'viewer-desktop-landmarks.png') });
    // Coloured by kind: wall planes' hull edges red, laser wall lines brown (dashed), each looked
    // for in a 7 px box at five points along every edge, zoomed in on the robot, with the laser
    // scan and the keyframes (red dots over the walls) hidden in the Layers panel. Hiding a layer
    // takes its colour away at the same points.
    await page.click('#center');
    for (let i = 0; i < 2; i++) await page.click('#zoom-in');
    await page.click('#layers');
    check(await page.isVisible('#layers-panel'), 'the Layers panel did not open');
    const layer = async (name, on) => {
      await page.setChecked(`#layers-panel input[data-layer="${name}"]`, on);
      await nextFrames(page);
    };
    await layer('scan', false);
    await layer('keyframes', false);
    const pts = await page.evaluate(() => {
      const rect = document.getElementById('map').getBoundingClientRect();
      const toS = (x, y) => window.semnav.worldToScreen(x, y);
      const out = { wall: [], line: [] };
      for (const l of window.semnav.landmarks.landmarks) {
        let cls = null;
        const segs = [];
        if (l.kind === 'plane' && Array.isArray(l.plane) && Math.abs(l.plane[2]) < 0.7 && l.hull.length >= 2) {
          cls = 'wall';
          l.hull.forEach((v, i) => segs.push([v, l.hull[(i + 1) % l.hull.length]]));
        } else if (l.kind === 'line' && l.line) {
          cls = 'line';
          segs.push([l.line.from, l.line.to]);
        }
        if (!cls) continue;
        for (const [a, b] of segs) {
          const A = toS(a[0], a[1]), B = toS(b[0], b[1]);
          if (Math.hypot(B.x - A.x, B.y - A.y) < 10) continue;  // a vertical edge of a wall seen from above
          for (const f of [0.2, 0.35, 0.5, 0.65, 0.8]) {
            const p = { x: A.x + f * (B.x - A.x), y: A.y + f * (B.y - A.y) };
            if (p.x >= 8 && p.y >= 8 && p.x <= rect.width - 8 && p.y <= rect.height - 8) out[cls].push(p);
          }
        }
      }
      return out;
    });
    const colour = {
      wall: '([r, g, b]) => r > 150 && r - g > 90 && Math.abs(g - b) < 25',
      line: '([r, g, b]) => r >= 85 && r <= 175 && g >= 50 && g <= 125 && b <= 100 && r - b >= 40 && r - g >= 25',
    };
    const hits = async (cls) => {
      let n = 0;
      for (const p of pts[cls]) if ((await countPixels(page, p.x, p.y, 3.5, 3.5, colour[cls])) > 0) n++;
      return n;
    };
    const shown = { wall: await hits('wall'), line: await hits('line') };
    await page.screenshot({ path: path.join(artifacts, 'viewer-desktop-landmark-kinds.png') });
    await layer('walls', false);
    await layer('lines', false);
    const hidden = { wall: await hits('wall'), line: await hits('line') };
    for (const name of ['walls', 'lines', 'scan', 'keyframes']) await layer(name, true);
    await page.click('#layers');
    check(await page.isHidden('#layers-panel'), 'the Layers panel did not close');
    console.log(`     kind colours: wall planes red at ${shown.wall}/${pts.wall.length} points (${hidden.wall} hidden), ` +
      `wall lines brown at ${shown.line}/${pts.line.length} (${hidden.line} hidden)`);
    for (const c of ['wall', 'line']) {
      check(pts[c].length >= 5, `only ${pts[c].length} sample points on ${c} landmarks on screen`);
      check(shown[c] >= 0.8 * pts[c].length, `${c} landmarks drawn in their colour at only ${shown[c]}/${pts[c].length} points`);
      check(hidden[c] <= 0.2 * pts[c].length, `${c} colour at ${hidden[c]}/${pts[c].length} points with the layer hidden`);
    }
    await page.click('#fit');  // as before, for the tests after
    check(pageProblems.length === 0, pageProblems.join('; '));
  });

  // Before Go to: the robot still faces the user, so its camera sees the pointing arm.
  await test('desktop: Label Planar Surface + pointing labels the wall the user points at', async () => {
    // The office's corridor north wall (y = 1.2) has door 210's opening at x 3.0-3.9, next to the
    // user: point at the wall 0.7 m past the opening's edge, on a mapped piece that spans it, so the
    // ray cannot pass through the doorway onto the floor seen behind it.
    const TX = 4.6;
    const wall = await waitSim(base, async () => (await getJson(base, '/api/v1/landmarks?kind=plane')).landmarks.findLast((l) => {
      if (Math.abs(l.plane[1]) < 0.95 || l.hull.length < 3 || l.label) return false;
      const xs = l.hull.map((v) => v[0]);
      const cy = l.hull.reduce((a, v) => a + v[1], 0) / l.hull.length;
      return cy > 0.9 && Math.min(...xs) < TX - 0.3 && Math.max(...xs) > TX + 0.3;
    }), MAPPED_S);
    check(wall, `no unlabeled north wall plane spanning x = 4.6 mapped within ${MAPPED_S} s of sim time`);
    const cx = TX;
    const cy = wall.hull.reduce((a, v) => a + v[1], 0) / wall.hull.length;
    await page.fill('#label-text', 'North Wall');
    await page.click('#btn-label-plane');
    await page.waitForFunction(() => /point at the surface now/.test(document.getElementById('label-status').textContent),
      null, { timeout: WAIT_MS });
    const r = await fetch(`${base}/api/v1/sim/user/point`, {
      method: 'POST', headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ target: [cx, cy, 1.0], duration: 4 }),
    });
    check(r.ok, `sim point answered ${r.status}`);
    const ended = await waitSim(page, () => /labeled|no_target|no mapped|in time/.test(document.getElementById('label-status').textContent),
      LABELED_S);
    const status = await page.textContent('#label-status');
    check(ended, `the labeling session did not end within ${LABELED_S} s of sim time after the gesture: "${status}"`);
    console.log(`     ${status}`);
    await nextFrames(page);
    await page.screenshot({ path: path.join(artifacts, 'viewer-desktop-labeling.png') });
    // The north wall may be mapped as several plane pieces (one landmark per wall piece); the label
    // must land on a north-wall piece whose hull spans the pointed-at spot along the wall.
    const m = /labeled \(landmark (\d+)\)/.exec(status);
    if (!m) console.log(`     session: ${await page.evaluate(() => JSON.stringify(window.semnav.lastState.labeling))}`);
    check(m, `label status: "${status}" (pointed at wall ${wall.id})`);
    const api = await getJson(base, `/api/v1/landmarks/${m[1]}`);
    const ys = api.hull.map((v) => v[1]), xs = api.hull.map((v) => v[0]);
    const hy = ys.reduce((a, v) => a + v, 0) / ys.length;
    check(api.kind === 'plane' && Math.abs(api.plane[1]) >= 0.95 && hy > 0.9,
      `labeled landmark ${api.id} is not a north-wall plane (normal ${api.plane}, hull y ${hy.toFixed(2)})`);
    check(cx >= Math.min(...xs) - 0.5 && cx <= Math.max(...xs) + 0.5,
      `labeled landmark ${api.id} spans x ${Math.min(...xs).toFixed(2)}..${Math.max(...xs).toFixed(2)}, pointed at x ${cx.toFixed(2)}`);
    check(api.label === 'North Wall', `the API says the wall is labeled "${api.label}"`);
    check(pageProblems.length === 0, pageProblems.join('; '));
  });

  await test('desktop: Go to a labeled region draws both paths and arrives; Costs shows the layer', async () => {
    // Label the two corridor walls "Hallway" through the API (the labeling flow is tested elsewhere).
    const walls = await waitSim(base, async () => {
      let north = null, south = null;
      for (const l of (await getJson(base, '/api/v1/landmarks?kind=line')).landmarks) {
        const [x0, y0] = l.line.from, [x1, y1] = l.line.to;
        if (Math.abs(y1 - y0) > 0.1 || Math.hypot(x1 - x0, y1 - y0) < 1.0) continue;
        if (y0 > 0.9 && y0 < 1.4 && !north) north = l;
        if (y0 < -0.9 && y0 > -1.4 && !south) south = l;
      }
      return north && south && { north, south };
    }, MAPPED_S);
    check(walls, `the corridor walls were not mapped as lines within ${MAPPED_S} s of sim time`);
    const { north, south } = walls;
    for (const l of [north, south]) {
      const r = await fetch(`${base}/api/v1/landmarks/${l.id}`, {
        method: 'PATCH', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify({ label: 'Hallway' }),
      });
      check(r.ok, `PATCH label answered ${r.status}`);
    }
    // Both labels arrive through landmark_labeled events; the list then names a region of two.
    await page.waitForFunction(() => [...document.querySelectorAll('#goto-labels option')].some((o) => o.value === 'Hallway') &&
      /Hallway \(2\)/.test(document.getElementById('goto-known').textContent), null, { timeout: WAIT_MS });
    await page.fill('#goto-label', 'Hallway');
    await page.click('#btn-goto');
    check(await waitSim(page, (s) => {
      const t = (s.tasks || [])[0];
      return t && t.type === 'go_to' && (t.feedback.paths.static_path || []).length > 1 &&
        (t.feedback.paths.dynamic_path || []).length > 1;
    }, TASK_S), `the go_to task has no static and dynamic paths within ${TASK_S} s of sim time`);
    await page.click('#costs');
    await page.waitForFunction(() => window.semnav.costs && window.semnav.costs.width > 0, null, { timeout: WAIT_MS });
    await nextFrames(page);
    await page.screenshot({ path: path.join(artifacts, 'viewer-desktop-goto.png') });
    // Both paths are drawn in their colours (static green under dynamic pink), sampled at points
    // along each: pixels of that colour within 4 px.
    const drawn = await page.evaluate(() => {
      const t = window.semnav.lastState.tasks[0];
      const canvas = document.getElementById('map');
      const k = canvas.width / canvas.getBoundingClientRect().width;
      const ctx = canvas.getContext('2d');
      const near = (poses, rgb) => {
        let n = 0;
        for (const f of [0.3, 0.45, 0.6, 0.75]) {
          const q = poses[Math.floor(f * (poses.length - 1))];
          const c = window.semnav.worldToScreen(q.x, q.y);
          const x0 = Math.round((c.x - 4) * k), y0 = Math.round((c.y - 4) * k), w = Math.round(8 * k);
          if (x0 < 0 || y0 < 0 || x0 + w > canvas.width || y0 + w > canvas.height) continue;
          const d = ctx.getImageData(x0, y0, w, w).data;
          for (let i = 0; i < d.length; i += 4)
            if (Math.abs(d[i] - rgb[0]) < 40 && Math.abs(d[i + 1] - rgb[1]) < 40 && Math.abs(d[i + 2] - rgb[2]) < 40) n++;
        }
        return n;
      };
      return { static: near(t.feedback.paths.static_path, [31, 157, 58]), dynamic: near(t.feedback.paths.dynamic_path, [224, 72, 155]) };
    });
    console.log(`     paths drawn: ${drawn.static} static-green, ${drawn.dynamic} dynamic-pink pixels at 4 points each`);
    check(drawn.static >= 4 && drawn.dynamic >= 4, `the go_to paths are not drawn: ${JSON.stringify(drawn)}`);
    // The cost layer alone (every other layer hidden in the Layers panel): free cells it marks
    // >= 60 (of 100) are tinted red and cells it marks 0 are not, read in the frame drawn from
    // that cost grid; then Costs again hides it and the same cells are light. Cells within
    // 0.8 m of the robot are not used.
    const others = ['scan', 'people', 'truth', 'paths', 'walls', 'tables', 'lines', 'signs', 'objects', 'keyframes', 'camera'];
    await page.click('#layers');
    for (const name of others) await page.setChecked(`#layers-panel input[data-layer="${name}"]`, false);
    await page.click('#layers');
    await nextFrames(page);
    const reddish = '([r, g, b]) => r - g > 30 && r - b > 30';
    const costCells = await page.evaluate((redSrc) => {
      const isRed = new Function('return ' + redSrc)();
      const c = window.semnav.costs, m = window.semnav.map, robot = window.semnav.lastState.robot.pose;
      const canvas = document.getElementById('map');
      const rect = canvas.getBoundingClientRect(), k = canvas.width / rect.width, ctx = canvas.getContext('2d');
      const hot = [], cold = [];
      for (let row = 0; row < c.height; row++) {
        for (let col = 0; col < c.width; col++) {
          const v = c.cells[row * c.width + col];
          const x = c.origin.x + (col + 0.5) * c.resolution, y = c.origin.y + (row + 0.5) * c.resolution;
          const mc = Math.floor((x - m.origin.x) / m.resolution), mr = Math.floor((y - m.origin.y) / m.resolution);
          if (mc < 0 || mr < 0 || mc >= m.width || mr >= m.height || m.cells[mr * m.width + mc] !== 0) continue;
          if (Math.hypot(robot.x - x, robot.y - y) < 0.8) continue;
          const s = window.semnav.worldToScreen(x, y);
          if (s.x < 4 || s.y < 4 || s.x > rect.width - 4 || s.y > rect.height - 4) continue;
          if (v >= 60) hot.push(s); else if (v === 0) cold.push(s);
        }
      }
      const pick = (a) => a.filter((_, i) => i % Math.max(1, Math.floor(a.length / 40)) === 0).slice(0, 40);
      const nRed = (ps) => ps.filter((p) => isRed(Array.from(ctx.getImageData(Math.round(p.x * k), Math.round(p.y * k), 1, 1).data))).length;
      const h = pick(hot), z = pick(cold);
      return { hot: h, cold: z, hotOn: nRed(h), coldOn: nRed(z) };
    }, reddish);
    // Switched off while a refresh is in flight (the page refreshes the costs once a second):
    // the late answer must not bring the layer back. The next costs request is held until
    // after the click.
    let release;
    const held = new Promise((r) => { release = r; });
    let heldOne = false;
    await page.route('**/api/v1/nav/costs', async (route) => {
      if (heldOne) return route.continue();
      heldOne = true;
      await held;
      return route.continue();
    });
    await page.waitForRequest((r) => r.url().endsWith('/api/v1/nav/costs'), { timeout: 5000 });
    await page.click('#costs');
    const late = page.waitForResponse((r) => r.url().endsWith('/api/v1/nav/costs'), { timeout: 5000 });
    release();
    await late;
    await page.unroute('**/api/v1/nav/costs');
    await page.waitForTimeout(100);  // the page's handler of the late answer has run
    await nextFrames(page);
    let hotOff = 0;
    for (const p of costCells.hot) if ((await countPixels(page, p.x, p.y, 0.5, 0.5, reddish)) > 0) hotOff++;
    await page.click('#layers');
    for (const name of others) await page.setChecked(`#layers-panel input[data-layer="${name}"]`, true);
    await page.click('#layers');
    const { hotOn, coldOn } = costCells;
    console.log(`     cost layer: ${hotOn}/${costCells.hot.length} high-cost cells red with the layer, ${hotOff} without; ` +
      `${coldOn}/${costCells.cold.length} zero-cost cells red`);
    check(costCells.hot.length >= 5, `only ${costCells.hot.length} free high-cost cells on screen`);
    check(hotOn >= 0.8 * costCells.hot.length, `the cost layer tints only ${hotOn}/${costCells.hot.length} high-cost cells`);
    check(hotOff <= 0.2 * costCells.hot.length, `${hotOff}/${costCells.hot.length} high-cost cells stay red with the layer off`);
    check(coldOn <= 0.2 * costCells.cold.length, `${coldOn}/${costCells.cold.length} zero-cost cells are red`);
    const status = await page.textContent('#task-status');
    // (The cost layer checks take a second or two: the short go to may have arrived by now.)
    check(/^(Planning a path to|Going to|Arrived at) “Hallway”/.test(status), `task status reads "${status}"`);
    const over = await waitSim(page, () => ['succeeded', 'aborted'].includes(document.getElementById('task-status').dataset.state),
      GO_TO_S);
    const final = await page.textContent('#task-status');
    check(over, `the go_to did not end within ${GO_TO_S} s of sim time: "${final}"`);
    console.log(`     ${final}`);
    check(final === 'Arrived at “Hallway”.', `go_to ended: "${final}"`);
    check(pageProblems.length === 0, pageProblems.join('; '));
  });


});
