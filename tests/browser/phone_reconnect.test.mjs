#!/usr/bin/env node
// The page at phone size (390x844 and the narrowest supported, 360x740): nothing overflows, touch
// targets are big enough, a tap on a landmark opens its details and renames it; then the server is
// restarted on the same port and database: the page reconnects by itself and shows the map and
// the labels again.
//   node phone_reconnect.test.mjs --server <semnav-server> --artifacts <dir> [--web-root <dir>]
import path from 'node:path';
import {
  artifacts, check, checkRobotDrawn, clientPoint, controlProblems, getJson, layoutProblems, nextFrames, sendJson, Server, session,
  startOrExit, test, waitLive, waitSim, watchPage, WAIT_MS,
} from './harness.mjs';

const server = new Server('phone-test', ['--realtime-factor', '1']);
const base = await startOrExit(server);

// While the server is down the page's fetches and its WebSocket fail: expected console errors.
const OFFLINE = /status of 409|ERR_CONNECTION_REFUSED|WebSocket connection to .* failed|Failed to load resource/;

// The app's controls (paper Fig. 3's phone app: e-stop, Follow me / Stop, Label, Go to) and the
// viewer's map tools.
const APP_CONTROLS = ['#btn-estop', '#btn-release', '#btn-forward', '#btn-back', '#btn-left', '#btn-right',
  '#btn-follow', '#btn-stop-task', '#label-text', '#btn-label-plane', '#btn-label-object', '#goto-label', '#btn-goto',
  '#center', '#fit', '#zoom-in', '#zoom-out', '#btn-point'];

async function checkLayout(page, label) {
  const layout = await layoutProblems(page);
  console.log(`     ${label}: viewport ${layout.innerWidth}px, document ${layout.scrollWidth}px wide`);
  check(layout.scrollWidth <= layout.vw, `${label}: page scrolls horizontally: ${layout.scrollWidth} > ${layout.vw}`);
  check(layout.over.length === 0, `${label}: elements overflow the viewport: ${layout.over.slice(0, 5).join(', ')}`);
  check(layout.small.length === 0, `${label}: touch targets under 40 px: ${layout.small.join(', ')}`);
}

await session(server, 'phone', { viewport: { width: 390, height: 844 }, deviceScaleFactor: 3, isMobile: true, hasTouch: true }, async (page) => {
  const problems = watchPage(page, 'phone', OFFLINE);
  let renamed = null;

  await test('phone 390x844 and 360x740: loads, draws, nothing overflows, controls reachable', async () => {
    await page.goto(base + '/', { waitUntil: 'load' });
    await waitLive(page);
    await checkRobotDrawn(page);
    await checkLayout(page, '390 px');
    for (const id of ['#btn-forward', '#btn-back', '#btn-left', '#btn-right', '#btn-estop', '#btn-release', '#center',
      '#btn-follow', '#btn-label-plane', '#btn-goto', '#btn-point']) {
      check(await page.isVisible(id), `${id} not visible on the phone`);
    }
    await page.screenshot({ path: path.join(artifacts, 'phone-390.png'), fullPage: true });
    await page.setViewportSize({ width: 360, height: 740 });
    await nextFrames(page);
    await checkRobotDrawn(page);
    await checkLayout(page, '360 px');
    // Every app control at the narrowest width: visible, no two overlapping, and a tap on it
    // reaches it (nothing covers it).
    const controls = await controlProblems(page, APP_CONTROLS);
    const b = controls.boxes;
    console.log(`     360 px: ${Object.keys(b).length} controls usable; e-stop ${b['#btn-estop'] ? `${b['#btn-estop'].w.toFixed(0)}x${b['#btn-estop'].h.toFixed(0)}` : '-'} px`);
    check(controls.problems.length === 0, `360 px: ${controls.problems.join('; ')}`);
    // The e-stop is the biggest target of the app.
    const estop = b['#btn-estop'];
    check(estop && estop.w >= 120 && estop.h >= 44, `360 px: the e-stop is only ${estop && estop.w.toFixed(0)}x${estop && estop.h.toFixed(0)} px`);
    await page.screenshot({ path: path.join(artifacts, 'phone-360.png'), fullPage: true });
    // Tapping the controls works at 360 px: e-stop engages and releases; Follow me starts a task
    // and Stop ends it; Label Planar Surface asks for the gesture (then canceled); Go to a label
    // nobody has refuses in words.
    await page.tap('#btn-estop');
    await page.waitForFunction(() => window.semnav.lastState.estop.engaged === true, null, { timeout: WAIT_MS });
    await page.tap('#btn-release');
    await page.waitForFunction(() => window.semnav.lastState.estop.engaged === false, null, { timeout: WAIT_MS });
    await page.tap('#btn-follow');
    await page.waitForFunction(() => document.getElementById('task-status').dataset.type === 'follow', null, { timeout: WAIT_MS });
    await page.tap('#btn-stop-task');
    await page.waitForFunction(() => document.getElementById('task-status').dataset.state === 'canceled', null, { timeout: WAIT_MS });
    await page.fill('#label-text', 'Phone Wall');
    await page.tap('#btn-label-plane');
    await page.waitForFunction(() => (window.semnav.lastState.labeling || []).some((l) => l.label === 'Phone Wall' && l.state === 'waiting'),
      null, { timeout: WAIT_MS });
    const waiting = (await page.evaluate(() => window.semnav.lastState.labeling)).find((l) => l.label === 'Phone Wall');
    const cancel = await sendJson(base, 'POST', `/api/v1/labeling/${waiting.id}/cancel`);
    check(cancel.ok, `cancel labeling answered ${cancel.status}`);
    await page.fill('#goto-label', 'Nowhere Special');
    await page.tap('#btn-goto');
    await page.waitForSelector('#error:not([hidden])', { timeout: WAIT_MS });
    const refusal = (await page.textContent('#error-text')).trim();
    console.log(`     360 px: Go to an unknown label: "${refusal}"`);
    check(/Nowhere Special/i.test(refusal) || /no .*label/i.test(refusal), `the Go to refusal is not in words: "${refusal}"`);
    await page.click('#error-close');
    await page.setViewportSize({ width: 390, height: 844 });
    check(problems.length === 0, problems.join('; '));
  });

  await test('phone: a two-finger pinch zooms the map about the fingers', async () => {
    const box = await page.$eval('#map', (el) => { const b = el.getBoundingClientRect(); return { x: b.left, y: b.top, w: b.width, h: b.height }; });
    await page.evaluate(() => document.getElementById('map').scrollIntoView({ block: 'center' }));
    const b = await page.$eval('#map', (el) => { const r = el.getBoundingClientRect(); return { x: r.left, y: r.top, w: r.width, h: r.height }; });
    const c = { x: b.x + b.w / 2, y: b.y + b.h / 2 };
    const s0 = await page.evaluate(() => window.semnav.scale);
    const cdp = await page.context().newCDPSession(page);
    const touch = (type, half) => cdp.send('Input.dispatchTouchEvent', {
      type,
      touchPoints: type === 'touchEnd' ? [] : [{ x: c.x - half, y: c.y, id: 1 }, { x: c.x + half, y: c.y, id: 2 }],
    });
    await touch('touchStart', 30);
    for (let h = 40; h <= 90; h += 10) await touch('touchMove', h);
    await touch('touchEnd', 0);
    const s1 = await page.evaluate(() => window.semnav.scale);
    console.log(`     pinch 60 -> 180 px: scale ${s0.toFixed(1)} -> ${s1.toFixed(1)} px/m (${(s1 / s0).toFixed(2)}x; map ${box.w.toFixed(0)} x ${box.h.toFixed(0)} px)`);
    check(s1 / s0 > 2.5 && s1 / s0 < 3.5, `a 3x pinch zoomed ${(s1 / s0).toFixed(2)}x`);
    await page.tap('#fit');
    check(problems.length === 0, problems.join('; '));
  });

  await test('phone: tapping a landmark shows its details; Rename (PATCH), Clear label and Go here work', async () => {
    // A corridor wall line, mapped within the first keyframes (bounded in sim time).
    const line = await waitSim(base, async () => (await getJson(base, '/api/v1/landmarks?kind=line')).landmarks
      .find((l) => Math.abs(l.line.to[1] - l.line.from[1]) < 0.1 && Math.hypot(l.line.to[0] - l.line.from[0], l.line.to[1] - l.line.from[1]) > 1.0), 60);
    check(line, 'no corridor wall line was mapped within 60 s of sim time');
    await page.waitForFunction((id) => window.semnav.landmarks && window.semnav.landmarks.landmarks.some((l) => l.id === id),
      line.id, { timeout: WAIT_MS });
    await page.click('#fit');
    await nextFrames(page);
    const mid = { x: (line.line.from[0] + line.line.to[0]) / 2, y: (line.line.from[1] + line.line.to[1]) / 2 };
    const at = await clientPoint(page, mid.x, mid.y);
    await page.touchscreen.tap(at.x, at.y);
    await page.waitForSelector('#lm-details:not([hidden])', { timeout: WAIT_MS });
    const id = await page.evaluate(() => window.semnav.selected);
    check(Number.isInteger(id), `no landmark selected after the tap (${id})`);
    const facts = await page.textContent('#lm-facts');
    console.log(`     tapped (${mid.x.toFixed(2)}, ${mid.y.toFixed(2)}): landmark ${id}: ${facts}`);
    check(/kind/.test(facts) && /seen/.test(facts), `details do not describe the landmark: "${facts}"`);
    await page.fill('#lm-label', 'Corridor');
    await page.tap('#lm-save');
    await page.waitForFunction((lid) => window.semnav.landmarks.landmarks.some((l) => l.id === lid && l.label === 'Corridor') &&
      [...document.querySelectorAll('#goto-labels option')].some((o) => o.value === 'Corridor'), id, { timeout: WAIT_MS });
    const lm = await getJson(base, `/api/v1/landmarks/${id}`);
    check(lm.label === 'Corridor', `the API says landmark ${id} is labeled "${lm.label}"`);
    check(/“Corridor”/.test(await page.textContent('#lm-title')), 'the details title does not show the new name');
    // Clear label removes it (DELETE), then it is named again for the restart test.
    await page.tap('#lm-clear');
    await page.waitForFunction((lid) => window.semnav.landmarks.landmarks.some((l) => l.id === lid && !l.label) &&
      ![...document.querySelectorAll('#goto-labels option')].some((o) => o.value === 'Corridor'), id, { timeout: WAIT_MS });
    check(!(await getJson(base, `/api/v1/landmarks/${id}`)).label, 'Clear label left the label in the API');
    await page.fill('#lm-label', 'Corridor');
    await page.tap('#lm-save');
    await page.waitForFunction((lid) => window.semnav.landmarks.landmarks.some((l) => l.id === lid && l.label === 'Corridor'), id, { timeout: WAIT_MS });
    // Go here sends the robot to this landmark (go_to by landmark_id); Stop cancels it.
    await page.tap('#lm-goto');
    await page.waitForFunction(() => document.getElementById('task-status').dataset.type === 'go_to' &&
      /(Planning a path to|Going to) “Corridor”/.test(document.getElementById('task-status').textContent), null, { timeout: WAIT_MS });
    const goHere = (await getJson(base, '/api/v1/tasks')).tasks.find((t) => t.type === 'go_to');
    check(goHere, 'Go here started no go_to task');
    await page.tap('#btn-stop-task');
    await page.waitForFunction(() => document.getElementById('task-status').dataset.state === 'canceled', null, { timeout: WAIT_MS });
    renamed = lm;
    await page.screenshot({ path: path.join(artifacts, 'phone-details.png'), fullPage: true });
    // A scenario runs from its button and reports in words; Go to "Table" needs the label first.
    await page.tap('#scenarios button[data-scenario="go_to_table"]');
    await page.waitForFunction(() => document.getElementById('scenario-status').dataset.state === 'failed', null, { timeout: WAIT_MS });
    const sc = await page.textContent('#scenario-status');
    console.log(`     scenario: "${sc}"`);
    check(/nothing is labeled “?"?Table/.test(sc), `the scenario did not explain why it stopped: "${sc}"`);
    check(problems.length === 0, problems.join('; '));
  });

  await test('phone: server restart on the same database: reconnects, map and labels shown again', async () => {
    check(renamed, 'no landmark was renamed in the previous test');
    const mapBefore = await page.evaluate(() => ({ w: window.semnav.map.width, h: window.semnav.map.height }));
    const reconnects0 = await page.evaluate(() => window.semnav.reconnects);
    // Tag what the page holds now: only a fresh fetch from the restarted server replaces it.
    await page.evaluate(() => { window.semnav.map.beforeRestart = true; window.semnav.landmarks.beforeRestart = true; });
    await server.stop();
    await page.waitForFunction(() => document.getElementById('conn').dataset.state === 'down' &&
      !document.getElementById('offline-banner').hidden, null, { timeout: WAIT_MS });
    const offlineText = await page.textContent('#conn');
    console.log(`     while down: "${offlineText}" / "${await page.textContent('#offline-banner')}"`);
    await page.screenshot({ path: path.join(artifacts, 'phone-offline.png') });
    await server.start();
    const restored = /restored (\d+) landmarks/.exec(server.log);
    console.log(`     server restarted: ${restored ? restored[0] : 'no restore line'}`);
    await page.waitForFunction((n) => window.semnav.reconnects > n && window.semnav.connected &&
      document.getElementById('conn').dataset.state === 'live', reconnects0, { timeout: 2 * WAIT_MS });
    check(await page.isHidden('#offline-banner'), 'the offline banner stays after the reconnect');
    // The map and the stored label come back from the restarted server (fetched again).
    await page.waitForFunction((id) => window.semnav.map && !window.semnav.map.beforeRestart &&
      window.semnav.landmarks && !window.semnav.landmarks.beforeRestart &&
      window.semnav.landmarks.landmarks.some((l) => l.id === id && l.label === 'Corridor') &&
      [...document.querySelectorAll('#goto-labels option')].some((o) => o.value === 'Corridor'), renamed.id, { timeout: WAIT_MS });
    const mapAfter = await page.evaluate(() => ({ w: window.semnav.map.width, h: window.semnav.map.height }));
    check(mapAfter.w === mapBefore.w && mapAfter.h === mapBefore.h, `map ${JSON.stringify(mapAfter)} after, ${JSON.stringify(mapBefore)} before`);
    const api = await getJson(server.base, `/api/v1/landmarks/${renamed.id}`);
    check(api.label === 'Corridor', `after the restart the API says "${api.label}"`);
    await waitLive(page);
    await checkRobotDrawn(page);
    // The page works again: Follow me is accepted by the new server.
    await page.tap('#btn-follow');
    await page.waitForFunction(() => document.getElementById('task-status').dataset.type === 'follow', null, { timeout: WAIT_MS });
    const r = await sendJson(server.base, 'GET', '/api/v1/tasks');
    check(r.ok && r.body.tasks.some((t) => t.type === 'follow'), 'the restarted server has no follow task');
    await page.screenshot({ path: path.join(artifacts, 'phone-reconnected.png'), fullPage: true });
    check(problems.length === 0, problems.join('; '));
  });
});
