#!/usr/bin/env node
// "Label Object" (paper 4.3) in the page: the office with the robot in front of lab_table_1 and
// the user standing behind it (the paper's Fig. 9 set-up); type "Can", click Label Object, the
// simulated user points at can_1; an ambiguous gesture (the cans stand 3.4 cm apart) is answered
// in the confirm dialog with the can meant. The object landmark lands on can_1 and is drawn.
// Then the dialog on purpose: gestures between the cans until two are ambiguous; the first is
// answered with Cancel (nothing stored), the second with can_2.
//   node objects.test.mjs --server <semnav-server> --artifacts <dir> [--web-root <dir>]
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import {
  artifacts, check, countPixels, getJson, nextFrames, samplePixels, Server, session, startOrExit, test, tmp, waitLive,
  waitSim, watchPage, WAIT_MS,
} from './harness.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const world = JSON.parse(fs.readFileSync(path.join(here, '../../sim/worlds/office.json'), 'utf8'));
world.robot.start = [14.35, 3.55, Math.PI / 2];
const user = world.people.find((p) => p.user);
user.start = [14.35, 5.6, -Math.PI / 2];
world.people = [user];
delete world.groups;  // of the people left out
const worldPath = path.join(tmp, 'table_scene.json');
fs.writeFileSync(worldPath, JSON.stringify(world));

const server = new Server('objects-test', ['--realtime-factor', '1', '--world', worldPath]);
// A labeling session's outcome after the user's 4 s gesture, in sim time: the session ends by
// itself (it gives up 30 s after asking for the gesture).
const LABELED_S = 40;
const base = await startOrExit(server);

await session(server, 'objects', { viewport: { width: 1280, height: 800 } }, async (page) => {
  const problems = watchPage(page, 'objects');
  await test('desktop: Label Object + pointing creates an object landmark on the can, drawn with its label', async () => {
    const can = world.objects.find((o) => o.name === 'can_1');
    const target = [can.center[0], can.center[1], 0.75 + 0.061];
    await page.goto(base + '/', { waitUntil: 'load' });
    await waitLive(page);
    check(await page.isEnabled('#btn-label-object'), 'Label Object is disabled');
    await page.fill('#label-text', 'Can');
    await page.click('#btn-label-object');
    await page.waitForFunction(() => /point at the object now/.test(document.getElementById('label-status').textContent),
      null, { timeout: WAIT_MS });
    const r = await fetch(`${base}/api/v1/sim/user/point`, {
      method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify({ target, duration: 4 }),
    });
    check(r.ok, `sim point answered ${r.status}`);
    const done = /labeled|which one|no object|in time|could not/;
    const ended = await waitSim(page, (s, re) => new RegExp(re).test(document.getElementById('label-status').textContent),
      LABELED_S, done.source);
    let status = await page.textContent('#label-status');
    check(ended, `the labeling session did not end within ${LABELED_S} s of sim time after the gesture: "${status}"`);
    if (/which one/.test(status)) {
      const s = await page.evaluate(() => window.semnav.lastState.labeling[0]);
      const dist = (c) => Math.hypot(c.position[0] - target[0], c.position[1] - target[1]);
      const pick = s.candidates.reduce((a, c) => (dist(c) < dist(a) ? c : a));
      console.log(`     ambiguous: ${s.candidates.length} candidates, clicking candidate ${pick.candidate_id}`);
      await page.click(`#label-candidates button[data-candidate="${pick.candidate_id}"]`);
      await page.waitForFunction(() => /labeled|could not/.test(document.getElementById('label-status').textContent),
        null, { timeout: WAIT_MS });
      status = await page.textContent('#label-status');
    }
    console.log(`     ${status}`);
    const m = /labeled \(object landmark (\d+)\)/.exec(status);
    check(m, `label status: "${status}"`);
    const obj = await getJson(base, `/api/v1/landmarks/${m[1]}`);
    check(obj.kind === 'object' && obj.label === 'Can', `landmark ${m[1]} is ${obj.kind} "${obj.label}"`);
    const off = Math.hypot(obj.point[0] - can.center[0], obj.point[1] - can.center[1]);
    check(off < 0.033, `object landmark ${off.toFixed(3)} m from can_1's axis`);
    await page.waitForFunction((id) => ((window.semnav.landmarks || {}).landmarks || []).some((l) => l.id === id),
      Number(m[1]), { timeout: WAIT_MS });
    await page.click('#center');
    for (let i = 0; i < 5; i++) await page.click('#zoom-in');
    await nextFrames(page);
    const c = await page.evaluate(([x, y]) => window.semnav.worldToScreen(x, y), obj.point);
    const px = await samplePixels(page, [c, { x: c.x + 1.5, y: c.y }, { x: c.x - 1.5, y: c.y }, { x: c.x, y: c.y + 1.5 }]);
    const orange = px.filter(([rr, g, b]) => rr > 150 && g > 40 && g < 140 && b < 80).length;
    await page.screenshot({ path: path.join(artifacts, 'viewer-desktop-object.png') });
    check(orange >= 1, `object colour not found at its screen position: ${JSON.stringify(px)}`);
    // The table top is a surface, filled orange (tables layer; the camera's wedge hidden); with the
    // tables layer hidden, its fill goes.
    const table = (await getJson(base, '/api/v1/landmarks?kind=plane')).landmarks.find((l) =>
      Math.abs(l.plane[2]) > 0.7 && Math.abs(-l.plane[3] / l.plane[2] - 0.75) < 0.05 &&
      l.hull.some((v) => Math.abs(v[0] - 14.5) < 0.8 && Math.abs(v[1] - 4.8) < 0.4));
    check(table, 'lab_table_1 is not mapped as a surface at 0.75 m');
    // Four points well inside the mapped hull (0.1 m from its edges), spread over it, and clear of
    // what is drawn over the table: the object landmarks with their labels (the cans) and people.
    // Measured: a fixed pattern around the hull's vertex mean landed on the "Can" label when the
    // mapped hull came out lopsided (4 of 12 runs).
    const inHull = (x, y) => {
      let c = false;
      const h = table.hull;
      for (let i = 0, j = h.length - 1; i < h.length; j = i++) {
        if ((h[i][1] > y) !== (h[j][1] > y) &&
            x < ((h[j][0] - h[i][0]) * (y - h[i][1])) / (h[j][1] - h[i][1]) + h[i][0]) c = !c;
      }
      return c;
    };
    const deep = (x, y) => [[0, 0], [0.1, 0], [-0.1, 0], [0, 0.1], [0, -0.1]].every(([dx, dy]) => inHull(x + dx, y + dy));
    const xs = table.hull.map((v) => v[0]), ys = table.hull.map((v) => v[1]);
    const grid = [];
    for (let x = Math.min(...xs); x <= Math.max(...xs); x += 0.05)
      for (let y = Math.min(...ys); y <= Math.max(...ys); y += 0.05) if (deep(x, y)) grid.push([x, y]);
    const drawnOver = [
      ...(await getJson(base, '/api/v1/landmarks?kind=object')).landmarks.map((l) => l.point),
      ...(await page.evaluate(() => (window.semnav.lastState.people || []).map((q) => [q.x, q.y]))),
    ];
    const clearOf = await page.evaluate(([pts, over]) => pts.map(([x, y]) => {
      const q = window.semnav.worldToScreen(x, y);
      const r = document.getElementById('map').getBoundingClientRect();
      if (q.x < 20 || q.y < 20 || q.x > r.width - 20 || q.y > r.height - 20) return false;  // on screen
      return over.every(([ox, oy]) => {
        const o = window.semnav.worldToScreen(ox, oy);
        return Math.hypot(o.x - q.x, o.y - q.y) > 80;  // px: a label, a person's disc
      });
    }), [grid, drawnOver]);
    const free = grid.filter((_, i) => clearOf[i]);
    check(free.length >= 4, `only ${free.length} points inside the table's hull clear of the objects and people drawn on it`);
    const inside = [free[0]];  // spread: each next point the farthest from those taken
    while (inside.length < 4) {
      const far = (p) => Math.min(...inside.map((q) => Math.hypot(p[0] - q[0], p[1] - q[1])));
      inside.push(free.reduce((a, p) => (far(p) > far(a) ? p : a)));
    }
    const fill = '([r, g, b]) => r - b > 25 && g - b > 10 && r > g';
    const seen = [];
    const fillAt = async () => {
      let n = 0;
      for (const [x, y] of inside) {
        const q = await page.evaluate(([wx, wy]) => window.semnav.worldToScreen(wx, wy), [x, y]);
        if ((await countPixels(page, q.x, q.y, 1, 1, fill)) > 0) n++;
        seen.push(JSON.stringify((await samplePixels(page, [q]))[0]));
      }
      return n;
    };
    await page.click('#layers');
    await page.setChecked('#layers-panel input[data-layer="camera"]', false);  // its wedge tints the table blue
    await nextFrames(page);
    const shown = await fillAt();
    await page.setChecked('#layers-panel input[data-layer="tables"]', false);
    await nextFrames(page);
    const hidden = await fillAt();
    await page.setChecked('#layers-panel input[data-layer="tables"]', true);
    await page.setChecked('#layers-panel input[data-layer="camera"]', true);
    await page.click('#layers');
    console.log(`     table top ${table.id}: orange at ${shown}/4 points inside, ${hidden}/4 with the tables layer hidden`);
    check(shown === 4 && hidden === 0, `table fill at ${shown}/4 points, ${hidden}/4 hidden: points ${JSON.stringify(inside)}, pixels ${seen.join(' ')}, hull ${JSON.stringify(table.hull)}`);
    check(problems.length === 0, problems.join('; '));
  });

  // The confirm dialog on purpose: the user points between the two cans, 3.4 cm apart, where a
  // gesture is often ambiguous (semnav-eval pointing: the other can within D_thresh in 30-60% of
  // the gestures at 2-4 cm, and here neither is meant; measured here: 16 of 31 gestures in 8
  // runs). Attempts that end otherwise are logged and repeated, up to 24 (at a rate of 1/3, two
  // ambiguous ones fail to come with p < 1e-3). The first ambiguous request is answered with
  // Cancel, the second with the right-hand can (can_2).
  await test('desktop: an ambiguous gesture opens the dialog with the candidates drawn; Cancel and a candidate answer it', async () => {
    const cans = ['can_1', 'can_2'].map((n) => world.objects.find((o) => o.name === n));
    const between = [(cans[0].center[0] + cans[1].center[0]) / 2, (cans[0].center[1] + cans[1].center[1]) / 2, 0.75 + 0.061];
    await page.click('#center');  // zoomed in by the first test
    const objectsBefore = (await getJson(base, '/api/v1/landmarks?kind=object')).landmarks.length;
    let canceled = false, confirmed = null, attempts = 0;
    const outcomes = [];
    for (; attempts < 24 && !confirmed; attempts++) {
      await page.fill('#label-text', 'Right can');
      await page.click('#btn-label-object');
      await page.waitForFunction(() => /point at the object now/.test(document.getElementById('label-status').textContent),
        null, { timeout: WAIT_MS });
      const id = await page.evaluate(() => window.semnav.lastState.labeling[0].id);
      const r = await fetch(`${base}/api/v1/sim/user/point`, {
        method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify({ target: between, duration: 4 }),
      });
      check(r.ok, `sim point answered ${r.status}`);
      check(await waitSim(page, (st, sid) => {
        const s = (st.labeling || [])[0];
        return s && s.id === sid && !['waiting', 'locating', 'committing'].includes(s.state);
      }, LABELED_S, id), `labeling session ${id} did not end within ${LABELED_S} s of sim time after the gesture`);
      const s = await page.evaluate(() => window.semnav.lastState.labeling[0]);
      outcomes.push(s.state);
      if (s.state !== 'ambiguous') continue;  // labeled one can outright, or no object: try again
      // The dialog: shown, one button per candidate (the page's words), both cans' boxes drawn.
      await page.waitForSelector('#label-confirm:not([hidden])', { timeout: WAIT_MS });
      const buttons = await page.$$eval('#label-candidates button', (bs) => bs.map((b) => ({ id: b.dataset.candidate, text: b.textContent })));
      check(buttons.length === s.candidates.length && buttons.length >= 2,
        `${buttons.length} candidate buttons for ${s.candidates.length} candidates`);
      check(buttons.every((b) => /^object at \(.+\) \(D \d+\.\d\d\)$/.test(b.text)), `button words: ${JSON.stringify(buttons)}`);
      check(/which one did you mean\?/.test(await page.textContent('#label-status')), 'the status does not ask which one');
      await nextFrames(page);
      // Each box is drawn 2 px outside its cluster's box: look along its top edge.
      const edges = await page.evaluate((cands) => cands.filter((c) => c.box).map((c) => [
        window.semnav.worldToScreen(c.box.min[0], c.box.max[1]), window.semnav.worldToScreen(c.box.max[0], c.box.max[1]),
      ]), s.candidates);
      const pinkish = '([r, g, b]) => r > g + 40 && b > g + 20 && r > b';  // pink, solid or half over the table
      const pink = [];
      for (const [a, b] of edges) {
        pink.push(await countPixels(page, (a.x + b.x) / 2, Math.min(a.y, b.y) - 2, Math.abs(b.x - a.x) / 2 + 4, 3, pinkish));
      }
      console.log(`     attempt ${attempts + 1}: ambiguous, ${buttons.map((b) => b.text).join(' / ')}; candidate box pixels ${pink}`);
      await page.screenshot({ path: path.join(artifacts, `viewer-desktop-ambiguous-${canceled ? 'confirm' : 'cancel'}.png`) });
      check(pink.length >= 2 && pink.every((n) => n >= 3), `candidate boxes not drawn in pink: ${pink}`);
      if (!canceled) {
        await page.click('#btn-label-cancel');
        await page.waitForFunction((sid) => {
          const st = (window.semnav.lastState.labeling || [])[0];
          return st && st.id === sid && st.state === 'canceled';
        }, id, { timeout: WAIT_MS });
        check(await page.isHidden('#label-confirm'), 'the dialog stays open after Cancel');
        check(/"Right can": canceled/.test(await page.textContent('#label-status')), `status after Cancel: ${await page.textContent('#label-status')}`);
        const api = await getJson(base, `/api/v1/labeling/${id}`);
        check(api.state === 'canceled' && api.landmark_id == null, `the API says the canceled session is ${api.state}, landmark ${api.landmark_id}`);
        canceled = true;
        continue;
      }
      const dist = (c) => Math.hypot(c.position[0] - cans[1].center[0], c.position[1] - cans[1].center[1]);
      const pick = s.candidates.reduce((a, c) => (dist(c) < dist(a) ? c : a));
      await page.click(`#label-candidates button[data-candidate="${pick.candidate_id}"]`);
      await page.waitForFunction(() => /labeled|could not/.test(document.getElementById('label-status').textContent),
        null, { timeout: WAIT_MS });
      const status = await page.textContent('#label-status');
      const m = /labeled \(object landmark (\d+)\)/.exec(status);
      check(m, `status after choosing candidate ${pick.candidate_id}: "${status}"`);
      check(await page.isHidden('#label-confirm'), 'the dialog stays open after the choice');
      confirmed = await getJson(base, `/api/v1/landmarks/${m[1]}`);
    }
    console.log(`     ${attempts} attempts: ${outcomes.join(', ')}`);
    check(canceled && confirmed, `no two ambiguous gestures in ${attempts} attempts between the cans (${outcomes.join(', ')})`);
    check(confirmed.kind === 'object' && confirmed.label === 'Right can', `landmark ${confirmed.id} is ${confirmed.kind} "${confirmed.label}"`);
    const off = Math.hypot(confirmed.point[0] - cans[1].center[0], confirmed.point[1] - cans[1].center[1]);
    check(off < 0.033, `the confirmed object landmark is ${off.toFixed(3)} m from can_2's axis`);
    // Cancel stored nothing: the only new object landmarks are this one and any labeled outright.
    const after = (await getJson(base, '/api/v1/landmarks?kind=object')).landmarks.filter((l) => l.label === 'Right can');
    const outright = outcomes.filter((o) => o === 'labeled').length;
    check(after.length <= 1 + outright, `${after.length} "Right can" objects after ${outright} outright labels and one confirm`);
    check(objectsBefore >= 1, 'the first test left no object landmark');
    check(problems.length === 0, problems.join('; '));
  });
});
