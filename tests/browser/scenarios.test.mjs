#!/usr/bin/env node
// The viewer's scenario buttons (the paper's scenarios, run live in the simulated office from the
// page): each is clicked in real Chromium and must reach its end state, seen in the page (the
// scenario's status line, the task and labeling states, the labels in the map and in the Go to
// list) and in the API / simulator truth. One scenario set per run, on a fresh server with the
// simulation sped up (--realtime-factor):
//   --scenario table   Label the table (Fig. 3), then Go to "Table" (§6.1)
//   --scenario door    Door passing (Fig. 16, §6.2.2)
//   --scenario tour    Map the corridor (§3)
//   node scenarios.test.mjs --server <semnav-server> --scenario table [--artifacts <dir>]
import path from 'node:path';
import {
  artifacts, check, countPixels, flag, getJson, nextFrames, Server, session, startOrExit, startTrace, test, waitLive,
  waitSim, watchPage, WAIT_MS,
} from './harness.mjs';

const which = flag('--scenario', 'table');
// Sim seconds per wall second. The mapper keeps up (it drops frames it has no time for); the
// scenarios wait in sim time, so a slower machine only makes a run take longer in wall time.
const RTF = Number(flag('--realtime-factor', '2'));
// The scenarios and this test wait in sim time (a loaded machine runs the simulation slower than
// asked: the measured factor is printed). Each scenario's steps are bounded in sim time by the
// page (sim.js); this bounds a whole scenario.
const SCENARIO_SIM_S = 600;

const TABLE = { x: 14.5, y: 4.8, z: 0.75 };  // lab_table_1 in sim/worlds/office.json
const centroid = (hull) => ({ x: hull.reduce((a, v) => a + v[0], 0) / hull.length, y: hull.reduce((a, v) => a + v[1], 0) / hull.length });

const server = new Server(`scenarios-${which}`, ['--realtime-factor', String(RTF), '--sim-mapping-lag', '0.5']);
const base = await startOrExit(server);
const shot = (page, name) => page.screenshot({ path: path.join(artifacts, `scenario-${name}.png`) });
const lastState = (page) => page.evaluate(() => window.semnav.lastState);

// Clicks a scenario's button and waits until it ends; returns { state, text, steps, simS } (the
// step lines the page showed, in order).
// In the page: the followed track, when walking faster than 0.5 m/s, and how many canvas pixels
// show its body (track orange around its position), its velocity arrow (orange, 70 % of the way
// to where it will be in 1 s, past the body) and its "T<id>" label (dark orange, in the box the view
// placed it in: above the body unless another label is there).
function trackDrawing() {
  // The state the canvas shows (a newer one may have arrived since the last frame was drawn).
  const s = window.semnav.drawnState, t = ((s && s.tasks) || [])[0];
  if (!t || t.type !== 'follow' || t.state !== 'executing') return null;
  const p = (s.people || []).find((q) => q.track_id === t.feedback.target_person);
  if (!p || !(Math.hypot(p.vx, p.vy) > 0.5)) return null;
  const c = window.semnav.worldToScreen(p.x, p.y);
  const tip = window.semnav.worldToScreen(p.x + 0.7 * p.vx, p.y + 0.7 * p.vy);
  const r = Math.max(4, 0.25 * 0.8 * window.semnav.scale);
  const canvas = document.getElementById('map');
  const k = canvas.width / canvas.getBoundingClientRect().width;
  const ctx = canvas.getContext('2d');
  const count = (x, y, hw, hh, pred) => {
    const x0 = Math.round((x - hw) * k), y0 = Math.round((y - hh) * k);
    const w = Math.round(2 * hw * k), h = Math.round(2 * hh * k);
    if (x0 < 0 || y0 < 0 || x0 + w > canvas.width || y0 + h > canvas.height) return 0;
    const d = ctx.getImageData(x0, y0, w, h).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (pred(d[i], d[i + 1], d[i + 2])) n++;
    return n;
  };
  const orange = (r8, g, b) => r8 > 200 && g > 100 && g < 180 && b < 80;
  const tag = (window.semnav.drawnLabels || []).find((l) => l.text === `T${p.track_id}`);
  return {
    id: p.track_id,
    speed: Math.hypot(p.vx, p.vy),
    body: count(c.x, c.y, 0.6 * r, 0.6 * r, orange),
    arrow: count(tip.x, tip.y, 4, 4, orange),
    label: tag ? count(tag.box.x + tag.box.w / 2, tag.box.y + tag.box.h / 2, tag.box.w / 2, tag.box.h / 2,
      (r8, g, b) => Math.abs(r8 - 138) < 40 && Math.abs(g - 79) < 35 && b < 60) : 0,
  };
}

async function runScenario(page, name) {
  const button = `#scenarios button[data-scenario="${name}"]`;
  check(await page.isVisible(button), `no "${name}" scenario button`);
  check(await page.isEnabled(button), `the "${name}" button is disabled`);
  const t0 = (await lastState(page)).sim_time;
  if (!(await page.evaluate(() => Array.isArray(window.__trace)))) await startTrace(page);
  await page.click(button);
  const started = Date.now();
  // The status lines the page shows, collected in the page at every poll.
  await page.evaluate(() => { window.__scenarioSteps = []; });
  const ended = () => {
    const el = document.getElementById('scenario-status'), steps = window.__scenarioSteps;
    if (steps[steps.length - 1] !== el.textContent) steps.push(el.textContent);
    return el.dataset.state !== 'running' && steps.length > 1 ? { state: el.dataset.state, text: el.textContent, steps } : null;
  };
  const gaveUp = async (why) => {
    await shot(page, `${name}-timeout`);
    const st = await page.$eval('#scenario-status', (el) => el.textContent);
    await page.click('#btn-scenario-cancel').catch(() => {});
    return `the "${name}" scenario ${why}; last status: "${st}"`;
  };
  let r;
  try {
    r = await waitSim(page, ended, SCENARIO_SIM_S);
  } catch (e) {
    check(false, await gaveUp(`hung (${e.message})`));
  }
  if (!r) check(false, await gaveUp(`did not end within ${SCENARIO_SIM_S} s of sim time`));
  const simS = (await lastState(page)).sim_time - t0;
  const rtf = (await getJson(base, '/api/v1/health')).realtime_factor;
  console.log(`     ${name}: ${r.state} after ${simS.toFixed(1)} s sim, ${((Date.now() - started) / 1000).toFixed(1)} s wall ` +
    `(realtime factor ${RTF} asked, ${rtf.toFixed(2)} measured)`);
  for (const s of r.steps) console.log(`       | ${s}`);
  return { ...r, simS };
}

// Every scenario button is disabled while one runs and enabled again after it.
async function buttonsEnabled(page) {
  return page.$$eval('#scenarios button', (bs) => bs.every((b) => !b.disabled));
}

await session(server, `scenarios-${which}`, { viewport: { width: 1280, height: 800 } }, async (page) => {
  const problems = watchPage(page, which);
  await page.goto(base + '/', { waitUntil: 'load' });
  await waitLive(page);
  check(await page.isVisible('#sim-card'), 'the simulation card is not shown for the simulated robot');

  if (which === 'table') {
    let tableId = null;
    const labeled = await test('scenario "Label the table": follows the user to lab table 1 and labels its top "Table"', async () => {
      const r = await runScenario(page, 'label_table');
      if (r.state !== 'done') await shot(page, 'label_table-failed');
      check(r.state === 'done', `the scenario ended ${r.state}: "${r.text}"`);
      check(r.steps.some((s) => /walking to the lab table/.test(s)) && r.steps.some((s) => /point at it/.test(s)),
        `the page did not show the scenario's steps: ${JSON.stringify(r.steps)}`);
      check(await buttonsEnabled(page), 'the scenario buttons stay disabled after the scenario');
      const m = /labeled landmark (\d+) "Table"/.exec(r.text);
      check(m, `the status does not name the labeled landmark: "${r.text}"`);
      tableId = Number(m[1]);
      // The label is on the table top (API), in the page's semantic map, and in the Go to list.
      const lm = await getJson(base, `/api/v1/landmarks/${tableId}`);
      const c = centroid(lm.hull), h = -lm.plane[3] / lm.plane[2];
      console.log(`     landmark ${lm.id}: "${lm.label}", height ${h.toFixed(3)} m, centre (${c.x.toFixed(2)}, ${c.y.toFixed(2)})`);
      check(lm.label === 'Table', `the API says landmark ${tableId} is labeled "${lm.label}"`);
      check(lm.kind === 'plane' && Math.abs(lm.plane[2]) > 0.9 && Math.abs(h - TABLE.z) < 0.05 &&
        Math.hypot(c.x - TABLE.x, c.y - TABLE.y) < 1.0, `landmark ${tableId} is not the table top (plane ${lm.plane})`);
      const session = (await lastState(page)).labeling[0];
      check(session.state === 'labeled' && session.landmark_id === tableId && session.label === 'Table',
        `the newest labeling session is ${JSON.stringify({ state: session.state, landmark: session.landmark_id })}`);
      await page.waitForFunction((id) => window.semnav.landmarks.landmarks.some((l) => l.id === id && l.label === 'Table') &&
        [...document.querySelectorAll('#goto-labels option')].some((o) => o.value === 'Table'), tableId, { timeout: WAIT_MS });
      await page.click('#fit');
      await nextFrames(page);
      await shot(page, 'label_table-done');
      check(problems.length === 0, problems.join('; '));
    });

    await test('scenario "Go to \\"Table\\"": the robot drives to the labeled table and arrives', async () => {
      check(labeled, 'skipped: "Label the table" failed');
      // Away from the table first, so the go to has a way to drive: Follow me, walk the user to
      // the lab's east end, Stop. Not to the lab door: the robot may still stand in door 214 from
      // the labeling, and the open leaf would leave it no way out; not close to the table either,
      // where the robot would already stand about at its goal.
      await page.click('#btn-follow');
      check(await waitSim(page, () => document.getElementById('task-status').dataset.state === 'executing', 15),
        'the follow task is not executing 15 s of sim time after Follow me');
      await page.evaluate(() => fetch('/api/v1/sim/user/walk', {
        method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify({ to: [18.8, 2.0] }),
      }));
      const away = await waitSim(page, (s) => {
        const u = s.sim.people.find((p) => p.is_user);
        return Math.hypot(u.x - 18.8, u.y - 2.0) < 0.3 && Math.hypot(s.robot.pose.x - 14.5, s.robot.pose.y - 4.8) > 3.0;
      }, 30);
      check(away, 'the user did not lead the robot away from the table');
      await page.click('#btn-stop-task');
      check(await waitSim(page, () => document.getElementById('task-status').dataset.state === 'canceled', 10),
        'the follow task is not canceled 10 s of sim time after Stop');
      const before = (await lastState(page)).robot.pose;
      const r = await runScenario(page, 'go_to_table');
      if (r.state !== 'done') await shot(page, 'go_to_table-failed');
      check(r.state === 'done' && /arrived at "Table"/.test(r.text), `the scenario ended ${r.state}: "${r.text}"`);
      const s = await lastState(page);
      const task = s.tasks[0];
      check(task.type === 'go_to' && task.state === 'succeeded', `the newest task is ${task.type} ${task.state} (${task.reason})`);
      const api = await getJson(base, `/api/v1/tasks/${task.id}`);
      check(api.state === 'succeeded', `the API says the go to is ${api.state}`);
      const status = await page.textContent('#task-status');
      check(status === 'Arrived at “Table”.', `task status reads "${status}"`);
      const lm = await getJson(base, `/api/v1/landmarks/${tableId}`);
      const c = centroid(lm.hull), p = s.robot.pose;
      const d0 = Math.hypot(before.x - c.x, before.y - c.y), d1 = Math.hypot(p.x - c.x, p.y - c.y);
      // §6.1.1: the goal is a meter from the hull vertex nearest the robot, on the robot's side.
      const vertex = (q) => Math.min(...lm.hull.map((v) => Math.hypot(q.x - v[0], q.y - v[1])));
      const v0 = vertex(before), v1 = vertex(p);
      console.log(`     robot ${d0.toFixed(2)} m -> ${d1.toFixed(2)} m from the table's centre, ` +
        `${v0.toFixed(2)} m -> ${v1.toFixed(2)} m from its nearest hull vertex`);
      check(d0 - d1 > 1.0, `the robot drove only ${(d0 - d1).toFixed(2)} m closer to the table (${d0.toFixed(2)} m -> ${d1.toFixed(2)} m)`);
      check(Math.abs(v1 - 1.0) < 0.4, `the robot stopped ${v1.toFixed(2)} m from the table's nearest hull vertex, not about the paper's 1 m`);
      await shot(page, 'go_to_table-done');
      check(problems.length === 0, problems.join('; '));
    });
  } else if (which === 'door') {
    await test('scenario "Door passing": the user points through door 211 and walks in; the robot follows through', async () => {
      const r = await runScenario(page, 'door_passing');
      if (r.state !== 'done') await shot(page, 'door_passing-failed');
      if (r.state !== 'done') {
        const signs = (await getJson(base, '/api/v1/landmarks?kind=door_sign')).landmarks;
        console.log(`     door signs mapped: ${signs.map((l) => `${l.id} "${l.text}"`).join(', ') || 'none'}`);
      }
      check(r.state === 'done' && /the user and the robot are in the conference room/.test(r.text), `the scenario ended ${r.state}: "${r.text}"`);
      check(r.steps.some((s) => /holding the door open and pointing through it/.test(s)), `the page did not show the steps: ${JSON.stringify(r.steps)}`);
      const s = await lastState(page);
      const u = s.sim.people.find((p) => p.is_user);
      check(u.y < -1.5, `the user is at (${u.x.toFixed(2)}, ${u.y.toFixed(2)}), not in the conference room (y < -1.2)`);
      // The robot, still following, comes through the door after the user.
      await waitSim(page, (st) => {
        const t = (st.tasks || [])[0];
        return !t || t.state !== 'executing' || st.robot.pose.y < -1.5;
      }, 30);
      const e = await lastState(page);
      const task = e.tasks[0];
      console.log(`     robot at (${e.robot.pose.x.toFixed(2)}, ${e.robot.pose.y.toFixed(2)}); follow ${task.state}; ` +
        `phase events: ${await page.$$eval('#events li', (ls) => ls.map((l) => l.textContent).filter((t) => /door|phase/.test(t)).slice(0, 4).join(' | '))}`);
      // The door-passing cue needs door 211's sign in the semantic map (read by the camera).
      const signs = (await getJson(base, '/api/v1/landmarks?kind=door_sign')).landmarks;
      console.log(`     door signs mapped: ${signs.map((l) => `${l.id} "${l.text}" at (${l.point[0].toFixed(2)}, ${l.point[1].toFixed(2)})`).join(', ') || 'none'}`);
      check(task.type === 'follow' && task.state === 'executing', `the follow task is ${task.state} (${task.reason})`);
      check(e.robot.pose.y < -1.5, `the robot did not follow through the door (at ${e.robot.pose.x.toFixed(2)}, ${e.robot.pose.y.toFixed(2)})`);
      // The viewer draws the mapped sign: a plate with its text above a diamond at its floor point.
      const sign = signs.find((l) => /^211\b/.test(l.text || ''));
      check(sign, 'door 211 sign is not among the landmarks');
      await page.click('#fit');
      await nextFrames(page);
      const sp = await page.evaluate(([x, y]) => window.semnav.worldToScreen(x, y), [sign.point[0], sign.point[1]]);
      const plate = await countPixels(page, sp.x, sp.y - 6, 14, 14,
        '([r, g, b]) => Math.abs(r - 29) < 30 && Math.abs(g - 79) < 30 && Math.abs(b - 145) < 30');
      console.log(`     door sign drawn: ${plate} sign-blue pixels at its screen position`);
      check(plate >= 40, `door 211's sign is not drawn at its position (${plate} sign-blue pixels)`);
      await shot(page, 'door_passing-done');
      check(problems.length === 0, problems.join('; '));
    });
  } else if (which === 'tour') {
    await test('scenario "Map the corridor": the robot follows the user along the corridor and maps its walls', async () => {
      // Meanwhile: the followed person walking is drawn as a track with its velocity arrow and id.
      let drawn = null, probing = true;
      const probe = (async () => {
        while (probing && !drawn) {
          drawn = await page.evaluate(trackDrawing).catch(() => null);
          await page.waitForTimeout(150);
        }
      })();
      const r = await runScenario(page, 'tour');
      probing = false;
      await probe;
      if (r.state !== 'done') await shot(page, 'tour-failed');
      check(drawn, 'the followed person was never seen walking faster than 0.5 m/s');
      console.log(`     walking track T${drawn.id} at ${drawn.speed.toFixed(2)} m/s: ${drawn.body} body, ${drawn.arrow} arrow, ${drawn.label} id-label pixels`);
      check(drawn.body >= 20 && drawn.arrow >= 4 && drawn.label >= 3,
        `the walking track is not drawn with its arrow and id: ${JSON.stringify(drawn)}`);
      check(r.state === 'done' && /tour done/.test(r.text), `the scenario ended ${r.state}: "${r.text}"`);
      // Both corridor walls (y = +-1.2) mapped as wall lines over most of the toured x range.
      const lines = (await getJson(base, '/api/v1/landmarks?kind=line')).landmarks;
      const cover = (sideY) => {
        const iv = lines.filter((l) => Math.abs(l.line.from[1] - sideY) < 0.25 && Math.abs(l.line.to[1] - sideY) < 0.25)
          .map((l) => [Math.max(4, Math.min(l.line.from[0], l.line.to[0])), Math.min(19, Math.max(l.line.from[0], l.line.to[0]))])
          .filter(([a, b]) => b > a).sort((a, b) => a[0] - b[0]);
        let sum = 0, end = -Infinity;
        for (const [a, b] of iv) { if (b > end) { sum += b - Math.max(a, end); end = b; } }
        return sum;
      };
      const north = cover(1.2), south = cover(-1.2);
      console.log(`     corridor walls mapped over x 4..19: north ${north.toFixed(1)} m, south ${south.toFixed(1)} m; ${lines.length} wall lines`);
      check(north >= 9 && south >= 9, `the corridor walls are mapped over only ${north.toFixed(1)} m (north) and ${south.toFixed(1)} m (south) of 15 m`);
      // The user walked back past the robot: it turns around and catches up.
      const dEnd = await page.evaluate(() => {
        const s = window.semnav.lastState, u = s.sim.people.find((p) => p.is_user);
        return Math.hypot(u.x - s.robot.pose.x, u.y - s.robot.pose.y);
      });
      await waitSim(page, (st) => {
        const t = (st.tasks || [])[0], u = st.sim.people.find((p) => p.is_user);
        return !t || t.state !== 'executing' || Math.hypot(u.x - st.robot.pose.x, u.y - st.robot.pose.y) < 2.0;
      }, 15);
      const s = await lastState(page);
      const task = s.tasks[0];
      check(task.type === 'follow' && task.state === 'executing', `the follow task is ${task.state} (${task.reason})`);
      const u = s.sim.people.find((p) => p.is_user), p = s.robot.pose;
      const d = Math.hypot(u.x - p.x, u.y - p.y);
      console.log(`     robot ${dEnd.toFixed(2)} m behind the user when the tour ended, ${d.toFixed(2)} m after catching up`);
      check(d < 2.0, `the robot is ${d.toFixed(2)} m behind the user after the tour`);
      // The page draws what the API has.
      const pageLines = await page.evaluate(() => window.semnav.landmarks.landmarks.filter((l) => l.kind === 'line').length);
      check(pageLines >= lines.length - 2, `the page holds ${pageLines} wall lines, the API ${lines.length}`);
      await page.click('#fit');
      await nextFrames(page);
      await shot(page, 'tour-done');
      check(problems.length === 0, problems.join('; '));
    });
  } else {
    check(false, `unknown --scenario ${which}`);
  }
});
