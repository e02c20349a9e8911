#!/usr/bin/env node
// The paper's Fig. 3 flow in the page against the simulated office, driven only through the page:
// Follow me, drag the user to the lab table (the page routes the walk through door 214), Label
// Planar Surface "Table", make the user point at the table top, see the label on the map; then
// the user leads the robot back to the doorway, Go to "Table", and the robot arrives.
// Screenshots of every step go to the artifacts directory (fig3-*.png). At the successful end the
// whole map, fitted, goes to fig3-viewer.png there and to docs/images/viewer.png of the source
// tree (the web root's parent), the README's picture of the viewer.
//   node fig3.test.mjs --server <semnav-server> --artifacts <dir> [--web-root <dir>]
import fs from 'node:fs';
import path from 'node:path';
import {
  artifacts, check, clientPoint, countPixels, getJson, nextFrames, robotSummary, Server, session, startOrExit, startTrace,
  test, waitLive, waitSim, watchPage, webRoot, WAIT_MS,
} from './harness.mjs';

const TABLE = { x: 14.5, y: 4.8, z: 0.75, w: 1.6, d: 0.8 };  // lab_table_1 in sim/worlds/office.json
// The user walks through door 214 clear of its open leaf (which would hide them from the robot in
// the corridor), then stops at the table's south-west corner, where they hide only its west end
// from the camera of the robot following behind them.
const IN_LAB = { x: 13.8, y: 2.6 };
const AT_TABLE = { x: 13.7, y: 4.0 };
const MIN_EXTENT = 1.0;                  // m, mapped table hull span before pointing at its centre
const DOORWAY = { x: 13.45, y: 0.0 };    // corridor in front of door 214, where Go to starts
const POINT_S = 4;       // s, how long the simulated user holds a gesture (sim.js WALK_OPTIONS.point_duration)
const POINT_TRIES = 3;   // gestures the user makes before giving up
// Bounds in sim time on what the simulation does (waitSim): a walk takes its route's length at
// the user's 1 m/s, twice over, plus the page's 20 s give-up at a waypoint (sim.js WALK_OPTIONS.stall_s);
// the robot following the user through a door; the camera mapping the table top (the page's
// scenario allows 40 s); a task starting; a labeling session ending (it times out by itself 30 s
// after it asked for the gesture); the go to driving to the table (it aborts by itself after 15 s
// without getting closer).
const WALK_SLACK_S = 20 + 10, FOLLOW_S = 60, MAPPED_S = 60, TASK_S = 15, LABELED_S = 40, GO_TO_S = 120;

const server = new Server('fig3-test');
const base = await startOrExit(server);

const shot = (page, name) => page.screenshot({ path: path.join(artifacts, `fig3-${name}.png`) });
const simTime = (page) => page.evaluate(() => window.semnav.lastState.sim_time);
const userTruth = (page) => page.evaluate(() => window.semnav.lastState.sim.people.find((p) => p.is_user));

// Drags the simulated user on the map to a world point (mouse, like a person would) and waits
// until the page has walked them there; returns the user positions seen on the way.
async function dragUserTo(page, to) {
  const from = await page.evaluate(() => window.semnav.userScreenPos());
  check(from, 'the simulated user is not drawn');
  const dest = await clientPoint(page, to.x, to.y);
  await page.mouse.move(from.clientX, from.clientY);
  await page.mouse.down();
  for (let k = 1; k <= 8; k++) {
    await page.mouse.move(from.clientX + ((dest.x - from.clientX) * k) / 8, from.clientY + ((dest.y - from.clientY) * k) / 8);
  }
  await page.mouse.up();
  await page.waitForFunction(() => window.semnav.walkRoute && window.semnav.walkRoute.length > 0, null, { timeout: WAIT_MS });
  const route = await page.evaluate(() => window.semnav.walkRoute.map((p) => ({ x: p.x, y: p.y })));
  // The user's positions on the way, collected in the page at every poll until the walk ends.
  let length = 0, prev = await userTruth(page);
  for (const p of route) { length += Math.hypot(p.x - prev.x, p.y - prev.y); prev = p; }
  const bound = 2 * length + WALK_SLACK_S;
  await page.evaluate(() => { window.__walkSeen = []; });
  const seen = await waitSim(page, (s) => {
    const u = s.sim.people.find((p) => p.is_user);
    window.__walkSeen.push({ x: u.x, y: u.y });
    return window.semnav.walkRoute === null && window.__walkSeen;
  }, bound);
  const u = await userTruth(page);
  check(seen, `the user did not arrive at (${to.x}, ${to.y}) within ${bound.toFixed(0)} s of sim time for a ${length.toFixed(1)} m walk ` +
    `(at ${u.x.toFixed(2)}, ${u.y.toFixed(2)})`);
  check(Math.hypot(u.x - to.x, u.y - to.y) < 0.5, `the user stopped at (${u.x.toFixed(2)}, ${u.y.toFixed(2)}), not at (${to.x}, ${to.y})`);
  return { route, seen };
}

// Every position must be on a free cell of the occupancy grid (the user never walks through walls).
function offMapPositions(map, pts) {
  const bad = [];
  for (const p of pts) {
    const c = Math.floor((p.x - map.origin.x) / map.resolution), r = Math.floor((p.y - map.origin.y) / map.resolution);
    const v = map.cells[r * map.width + c];
    if (!(v >= 0 && v < 50)) bad.push(`(${p.x.toFixed(2)}, ${p.y.toFixed(2)})`);
  }
  return bad;
}

const centroid = (hull) => ({ x: hull.reduce((a, v) => a + v[0], 0) / hull.length, y: hull.reduce((a, v) => a + v[1], 0) / hull.length });
const isSurface = (l) => l.kind === 'plane' && Math.abs(l.plane[2]) > 0.7 && Math.abs(l.plane[3]) > 0.1;

await session(server, 'fig3', { viewport: { width: 1280, height: 800 } }, async (page) => {
  const problems = watchPage(page, 'fig3');
  const map = await getJson(base, '/api/v1/map');
  let table = null;

  const following = await test('fig3 1: Follow me locks on the user', async () => {
    await page.goto(base + '/', { waitUntil: 'load' });
    await waitLive(page);
    check(await page.isVisible('#sim-card'), 'the simulation card is not shown for the simulated robot');
    const cam = await page.evaluate(() => window.semnav.lastState.camera);
    check(cam && cam.hfov > 0.5 && cam.range_max > cam.range_min, `no camera field of view in the state: ${JSON.stringify(cam)}`);
    await shot(page, '0-start');
    await startTrace(page);
    await page.click('#btn-follow');
    check(await waitSim(page, () => {
      const el = document.getElementById('task-status');
      return el.dataset.type === 'follow' && el.dataset.state === 'executing' && /^Following person T\d+/.test(el.textContent);
    }, TASK_S), `the page does not say "Following person" ${TASK_S} s of sim time after Follow me`);
    await shot(page, '1-following');
    check(problems.length === 0, problems.join('; '));
  });

  const walked = following && await test('fig3 2: dragging the user walks them to the table through the door; the robot follows', async () => {
    const t0 = await simTime(page);
    const first = await dragUserTo(page, IN_LAB);
    const second = await dragUserTo(page, AT_TABLE);
    const route = [...first.route, ...second.route], seen = [...first.seen, ...second.seen];
    const t1 = await simTime(page);
    check(route.length >= 2, `the walk was not routed around the walls: ${JSON.stringify(route)}`);
    const bad = offMapPositions(map, seen);
    check(bad.length === 0, `the user walked through occupied cells at ${bad.slice(0, 5).join(', ')}`);
    // The user waits at the table for the robot, as a user leading it would: the robot, lagging
    // behind a fast walker (or waiting at the doorway), must come through the lab door in time.
    await waitSim(page, (st) => {
      const t = (st.tasks || [])[0];
      return !t || t.state !== 'executing' || st.robot.pose.y > 0.5;
    }, FOLLOW_S);
    const s = await page.evaluate(() => window.semnav.lastState);
    const task = s.tasks[0];
    check(task.type === 'follow' && task.state === 'executing', `the follow task is ${task.state} (${task.reason})`);
    const d = Math.hypot(s.robot.pose.x - AT_TABLE.x, s.robot.pose.y - AT_TABLE.y);
    console.log(`     walked ${route.length} legs in ${(t1 - t0).toFixed(1)} s sim; robot ${d.toFixed(2)} m from the user; ${seen.length} positions, all on free cells`);
    check(s.robot.pose.y > 0.5, `the robot did not follow the user to the lab door (at ${s.robot.pose.x.toFixed(2)}, ${s.robot.pose.y.toFixed(2)})`);
    // The camera must have mapped (most of) the table top.
    const mapped = await waitSim(page, (st, { x, y, minExtent }) => {
      const sem = window.semnav.landmarks;
      return sem && sem.landmarks.some((l) => {
        if (!(l.kind === 'plane' && Math.abs(l.plane[2]) > 0.7 && Math.abs(l.plane[3]) > 0.1 && l.hull.length >= 3)) return false;
        const c = window.semnav.landmarkCenter(l), xs = l.hull.map((v) => v[0]);
        return Math.hypot(c.x - x, c.y - y) < 1.0 && Math.max(...xs) - Math.min(...xs) >= minExtent;
      });
    }, MAPPED_S, { ...TABLE, minExtent: MIN_EXTENT });
    if (!mapped) {
      await shot(page, '2-failed');
      const st = await page.evaluate(() => window.semnav.lastState);
      const lms = await page.evaluate(() => (window.semnav.landmarks || { landmarks: [] }).landmarks
        .filter((l) => l.kind === 'plane' && Math.abs(l.plane[2]) > 0.7)
        .map((l) => ({ id: l.id, plane: l.plane, c: window.semnav.landmarkCenter(l), n: l.hull.length,
          xs: [Math.min(...l.hull.map((v) => v[0])), Math.max(...l.hull.map((v) => v[0]))] })));
      console.log(`     robot ${JSON.stringify(st.robot)} camera ${JSON.stringify(st.camera)}\n     user ` +
        `${JSON.stringify(st.sim.people.find((p) => p.is_user))}\n     task ${JSON.stringify(st.tasks[0])}\n` +
        `     horizontal planes ${JSON.stringify(lms)}\n     mapping ${JSON.stringify(st.mapping || st.slam || null)}`);
      check(false, `the table top was not mapped ${MIN_EXTENT} m wide within ${MAPPED_S} s of sim time`);
    }
    const sem = await page.evaluate(() => window.semnav.landmarks);
    table = sem.landmarks.filter(isSurface).find((l) => Math.hypot(centroid(l.hull).x - TABLE.x, centroid(l.hull).y - TABLE.y) < 1.0 &&
      Math.max(...l.hull.map((v) => v[0])) - Math.min(...l.hull.map((v) => v[0])) >= MIN_EXTENT);
    const h = -table.plane[3] / table.plane[2];
    const ext = (k) => Math.max(...table.hull.map((v) => v[k])) - Math.min(...table.hull.map((v) => v[k]));
    console.log(`     table mapped as landmark ${table.id}: height ${h.toFixed(3)} m, centre (${centroid(table.hull).x.toFixed(2)}, ` +
      `${centroid(table.hull).y.toFixed(2)}), ${ext(0).toFixed(2)} x ${ext(1).toFixed(2)} m, after ${((await simTime(page)) - t0).toFixed(1)} s sim`);
    check(Math.abs(h - TABLE.z) < 0.05, `table top mapped at ${h.toFixed(3)} m, the world's is ${TABLE.z} m`);
    await shot(page, '2-at-table');
    check(problems.length === 0, problems.join('; '));
  });

  const labeled = walked && await test('fig3 3: Label Planar Surface "Table" + pointing at it labels the table; the label is drawn', async () => {
    // Step up to the table in front of its mapped middle, so the arm points steeply down at it (a
    // shallow ray's aiming error moves its hit along the top and off it, onto the floor).
    const c = centroid(table.hull);
    await dragUserTo(page, { x: c.x, y: TABLE.y - TABLE.d / 2 - 0.4 });
    // Like a person would, wait until the robot (following) has come to rest facing the user, so
    // its camera can see the pointing arm: the user inside the field of view, in skeleton range.
    const facing = await waitSim(page, (s) => {
      const cam = s.camera, p = s.robot.pose;
      const u = s.sim.people.find((q) => q.is_user);
      const ox = p.x + Math.cos(p.theta) * cam.x - Math.sin(p.theta) * cam.y, oy = p.y + Math.sin(p.theta) * cam.x + Math.cos(p.theta) * cam.y;
      const d = Math.hypot(u.x - ox, u.y - oy);
      let off = Math.atan2(u.y - oy, u.x - ox) - (p.theta + cam.yaw);
      off = Math.atan2(Math.sin(off), Math.cos(off));
      return d > 0.8 && d < 4.0 && Math.abs(off) < cam.hfov / 2 - 0.15 && Math.abs(s.robot.velocity.linear) < 0.05 &&
        Math.abs(s.robot.velocity.angular) < 0.1;
    }, TASK_S + 5);
    if (!facing) {
      // The labeling stop faces the centre of the group (user and table), which can leave the
      // user near the edge of the view (CI: 21 deg off the axis); the camera mast turns toward
      // the user once the labeling request waits, so a user labels anyway, as the page's
      // scenario does.
      console.log('     the robot is not squarely facing the user: labeling anyway (the camera turns toward them)');
    }
    await page.fill('#label-text', 'Table');
    await page.click('#btn-label-plane');
    await page.waitForFunction(() => /point at the surface now/.test(document.getElementById('label-status').textContent),
      null, { timeout: WAIT_MS });
    // Point: arm the Point tool, then click the table top on the map. Like a user whose phone
    // still says "point at the surface now", point again when the robot has not taken the
    // gesture a while after the arm came down (the page's own scenario does the same, sim.js
    // labelByPointing): the pointing detector misses some gestures.
    const at = await clientPoint(page, c.x, c.y);
    const taken = () => /labeled|no_target|no mapped|in time|which one/.test(document.getElementById('label-status').textContent);
    try {
      for (let k = 1; ; ++k) {
        await page.click('#btn-point');
        check(await page.isVisible('#map-hint'), 'no hint to click where to point');
        await page.mouse.click(at.x, at.y);
        const done = await waitSim(page, taken, POINT_S + 4);
        if (done || k === POINT_TRIES) break;
        console.log(`     no gesture taken ${POINT_S + 4} s after pointing: pointing again (${k + 1} of ${POINT_TRIES})`);
      }
      check(await waitSim(page, taken, LABELED_S), `the labeling session did not end within ${LABELED_S} s of sim time after the last gesture`);
    } catch (e) {
      await shot(page, '3-failed');
      const s = await page.evaluate(() => window.semnav.lastState);
      console.log(`     robot ${JSON.stringify(s.robot.pose)} user ${JSON.stringify(s.sim.people.find((p) => p.is_user))} ` +
        `labeling ${JSON.stringify(s.labeling[0])} events ${await page.textContent('#events')}`);
      throw e;
    }
    let status = await page.textContent('#label-status');
    if (/which one/.test(status)) {
      // An ambiguous gesture: the dialog lists the candidates; choose the table.
      const ids = await page.$$eval('#label-candidates button', (bs) => bs.map((b) => Number(b.dataset.landmark)));
      console.log(`     ambiguous between ${ids.join(', ')}`);
      check(ids.includes(table.id), `the table (${table.id}) is not among the candidates ${ids.join(', ')}`);
      await page.click(`#label-candidates button[data-landmark="${table.id}"]`);
      await page.waitForFunction(() => /labeled \(/.test(document.getElementById('label-status').textContent), null, { timeout: WAIT_MS });
      status = await page.textContent('#label-status');
    }
    console.log(`     ${status}`);
    const m = /labeled \(landmark (\d+)\)/.exec(status);
    if (!m) {
      await shot(page, '3-failed');
      const s = await page.evaluate(() => window.semnav.lastState);
      console.log(`     robot ${JSON.stringify(s.robot.pose)} user ${JSON.stringify(s.sim.people.find((p) => p.is_user))}`);
    }
    check(m, `label status: "${status}"`);
    const lm = await getJson(base, `/api/v1/landmarks/${m[1]}`);
    const lc = centroid(lm.hull);
    const onTable = isSurface(lm) && Math.hypot(lc.x - TABLE.x, lc.y - TABLE.y) < 1.0;
    if (!onTable) {
      const all = await getJson(base, '/api/v1/landmarks');
      const surfaces = all.landmarks.filter(isSurface).map((l) => {
        const c = centroid(l.hull);
        return `${l.id} at (${c.x.toFixed(2)}, ${c.y.toFixed(2)})`;
      });
      const s = await page.evaluate(() => window.semnav.lastState);
      console.log(`     surfaces: ${surfaces.join(', ')}; user ${JSON.stringify(s.sim.people.find((p) => p.is_user))}; ` +
        `labeling ${JSON.stringify(s.labeling[0])}`);
    }
    check(onTable,
      `the label went to landmark ${lm.id} (${lm.kind}, plane ${lm.plane}, hull centre ` +
      `(${lc.x.toFixed(2)}, ${lc.y.toFixed(2)})), not to the table`);
    check(lm.label === 'Table', `the API says the table is labeled "${lm.label}"`);
    table = lm;
    // The page shows it: the semantic map it holds and the tag drawn at the table on the canvas.
    await page.waitForFunction((id) => window.semnav.landmarks.landmarks.some((l) => l.id === id && l.label === 'Table'),
      table.id, { timeout: WAIT_MS });
    await page.waitForFunction(() => [...document.querySelectorAll('#goto-labels option')].some((o) => o.value === 'Table'),
      null, { timeout: WAIT_MS });
    await shot(page, '3-labeled');
    check(problems.length === 0, problems.join('; '));
  });

  labeled && await test('fig3 4: Go to "Table" from the doorway; the robot arrives at the table', async () => {
    // The user leads the robot back out to the corridor, then stops the following.
    await dragUserTo(page, DOORWAY);
    // The robot follows them out (round the table if the labeling stop parked it across it).
    const followed = await waitSim(page, (s) => {
      const u = s.sim.people.find((p) => p.is_user);
      return Math.hypot(u.x - s.robot.pose.x, u.y - s.robot.pose.y) < 2.5;
    }, FOLLOW_S);
    check(followed, `the robot did not follow the user back to the doorway: ${await robotSummary(page)}`);
    // The tag drawn at the table on the canvas, checked now that the user and the robot no
    // longer stand over it (their icons and the user's name are drawn on top: CI counted 10
    // label-coloured pixels with the user at the table's edge).
    await page.click('#fit');
    await nextFrames(page);
    // Where the page draws the tag now: the table's current hull (re-observed since it was
    // labeled, its centre moves; CI counted 11 pixels around the centre of the hull at labeling).
    const tagAt = () => page.evaluate((id) => {
      const l = window.semnav.landmarks.landmarks.find((q) => q.id === id);
      const c = l && window.semnav.landmarkCenter(l);
      return c ? window.semnav.worldToScreen(c.x, c.y) : null;
    }, table.id);
    const sc0 = await tagAt();
    check(sc0, `landmark ${table.id} is no longer in the page's semantic map`);
    // Zoomed in about the tag (wheel), so that the robot and the user nearby are drawn clear of it.
    const rect = await page.$eval('#map', (el) => { const b = el.getBoundingClientRect(); return { x: b.left, y: b.top }; });
    await page.mouse.move(rect.x + sc0.x, rect.y + sc0.y);
    await page.mouse.wheel(0, -600);
    await nextFrames(page);
    const sc = await tagAt();
    // Tag text and border colour #a04a00 (dark orange); the hull stroke and fill are lighter.
    const ink = await countPixels(page, sc.x, sc.y, 34, 12, '([r, g, b]) => r > 120 && r < 200 && g > 40 && g < 110 && b < 50');
    console.log(`     ${ink} label-ink pixels at the table on the canvas`);
    check(ink >= 15, `the label "Table" is not drawn at the table (only ${ink} label-coloured pixels)`);
    await page.click('#btn-stop-task');
    await page.waitForFunction(() => document.getElementById('task-status').dataset.state === 'canceled', null, { timeout: WAIT_MS });
    const start = await page.evaluate(() => window.semnav.lastState.robot.pose);
    await page.fill('#goto-label', 'Table');
    await page.click('#btn-goto');
    check(await waitSim(page, () => /^Going to “Table”: [\d.]+ m to go/.test(document.getElementById('task-status').textContent), TASK_S),
      `the task status does not say how far "Table" is ${TASK_S} s of sim time after Go to: "${await page.textContent('#task-status')}"`);
    const progress = await page.textContent('#task-status');
    console.log(`     ${progress}`);
    // Progress in plain words and as a bar: the ETA, and the bar filling as the robot drives.
    check(await waitSim(page, () => /, arriving in about (a moment|\d+ (s|min))/.test(document.getElementById('task-status').textContent), TASK_S),
      `the task status gives no ETA ${TASK_S} s of sim time after Go to: "${await page.textContent('#task-status')}"`);
    const bar = () => page.evaluate(() => {
      const m = document.getElementById('task-meter');
      return m.hidden ? null : parseFloat(m.firstElementChild.style.width);
    });
    const bar0 = await bar();
    check(bar0 !== null && bar0 >= 0 && bar0 < 100, `the progress bar shows ${bar0}`);
    check(await waitSim(page, (s, b0) => {
      const m = document.getElementById('task-meter');
      return ['succeeded', 'aborted', 'canceled'].includes(document.getElementById('task-status').dataset.state) ||
        (!m.hidden && parseFloat(m.firstElementChild.style.width) >= b0 + 20);
    }, GO_TO_S, bar0), `the progress bar did not fill by 20 points from ${bar0}% within ${GO_TO_S} s of sim time`);
    console.log(`     progress bar ${bar0}% -> ${await bar()}%`);
    await shot(page, '4-going');
    const over = await waitSim(page, () => ['succeeded', 'aborted', 'canceled'].includes(document.getElementById('task-status').dataset.state),
      GO_TO_S);
    const final = await page.textContent('#task-status');
    check(over, `the go to did not end within ${GO_TO_S} s of sim time: "${final}"`);
    const s = await page.evaluate(() => window.semnav.lastState);
    const p = s.robot.pose;
    const xs = table.hull.map((v) => v[0]), ys = table.hull.map((v) => v[1]);
    const dx = Math.max(Math.min(...xs) - p.x, 0, p.x - Math.max(...xs)), dy = Math.max(Math.min(...ys) - p.y, 0, p.y - Math.max(...ys));
    const edge = Math.hypot(dx, dy);
    console.log(`     ${final} robot from (${start.x.toFixed(2)}, ${start.y.toFixed(2)}) to (${p.x.toFixed(2)}, ${p.y.toFixed(2)}), ` +
      `${edge.toFixed(2)} m from the table's edge; contacts ${s.sim.contacts}`);
    for (const c of await page.evaluate(() => window.__contacts || [])) console.log(`     contact: ${c}`);
    check(final === 'Arrived at “Table”.', `go to ended: "${final}"`);
    check(edge < 1.5, `the robot stopped ${edge.toFixed(2)} m from the table`);
    check(Math.hypot(p.x - start.x, p.y - start.y) > 1.0, 'the robot hardly moved: Go to started at the table');
    await shot(page, '5-arrived');
    check(problems.length === 0, problems.join('; '));
    // The README's screenshot: the whole office, the robot at the labeled table.
    await page.click('#fit');
    await nextFrames(page);
    const png = await page.screenshot();
    fs.writeFileSync(path.join(artifacts, 'fig3-viewer.png'), png);
    const docs = path.join(path.dirname(webRoot), 'docs');
    if (fs.existsSync(docs)) {
      fs.mkdirSync(path.join(docs, 'images'), { recursive: true });
      fs.writeFileSync(path.join(docs, 'images', 'viewer.png'), png);
      console.log(`     ${path.join(docs, 'images', 'viewer.png')}: ${(png.length / 1024).toFixed(0)} kB`);
    }
  });
});
