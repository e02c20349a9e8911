#!/usr/bin/env node
// The phone app as a phone user holds it (412x900, touch): the E-STOP is on screen, on top and
// working whatever panel is open and however far the page is scrolled, and the bar it sits in
// covers no control at the end of the page; people's names on the map do not overlap when people
// stand close (Bob and Carol, 1.2 m apart in the office world; the user's name and their track's
// id); the map tools cover none of the map.
//   node phone_layout.test.mjs --server <semnav-server> --artifacts <dir> [--web-root <dir>]
import path from 'node:path';
import {
  artifacts, check, clientPoint, getJson, nextFrames, sendJson, Server, session, sleep, startOrExit, test, waitLive, waitSim,
  watchPage,
} from './harness.mjs';

const server = new Server('phone-layout', ['--realtime-factor', '1']);
const base = await startOrExit(server);

// Waits on the page and the server answering, never on a duration: these only catch a hang.
// (Simulated progress is waited for in sim time, waitSim.)
const HANG_MS = 120000;

// Polls GET /api/v1/state until pred(state) holds.
async function waitApiState(pred, what) {
  const deadline = Date.now() + HANG_MS;
  for (;;) {
    const s = await getJson(base, '/api/v1/state');
    if (pred(s)) return s;
    check(Date.now() < deadline, `hung waiting for ${what}; the state's e-stop: ${JSON.stringify(s.estop)}`);
    await sleep(50);
  }
}

// The E-STOP and Release as they are on screen now, what is at the E-STOP's centre and every
// control or text outside the bar that the bar's box covers.
function estopOnScreen() {
  const box = (el) => { const r = el.getBoundingClientRect(); return { left: r.left, top: r.top, right: r.right, bottom: r.bottom }; };
  const estop = document.getElementById('btn-estop'), release = document.getElementById('btn-release');
  const bar = estop.parentElement;
  const e = box(estop);
  const hit = document.elementFromPoint((e.left + e.right) / 2, (e.top + e.bottom) / 2);
  const name = (el) => (el ? `${el.tagName.toLowerCase()}${el.id ? '#' + el.id : ''}${el.className ? '.' + String(el.className).split(' ')[0] : ''}` : 'nothing');
  const b = box(bar);
  const covered = [];
  // Controls and text: anything interactive, and every element holding text of its own.
  const ownText = (el) => [...el.childNodes].some((n) => n.nodeType === Node.TEXT_NODE && n.textContent.trim());
  for (const el of document.querySelectorAll('body *')) {
    if (bar.contains(el) || el.offsetParent === null) continue;
    if (!el.matches('button, input, select, textarea, a[href], [tabindex]') && !ownText(el)) continue;
    const r = el.getBoundingClientRect();
    if (r.width === 0 || r.height === 0) continue;
    const ox = Math.min(r.right, b.right) - Math.max(r.left, b.left), oy = Math.min(r.bottom, b.bottom) - Math.max(r.top, b.top);
    if (ox > 0.5 && oy > 0.5) covered.push(`${name(el)} (${ox.toFixed(0)}x${oy.toFixed(0)} px)`);
  }
  const vv = window.visualViewport;
  return {
    estop: e, release: box(release), bar: b, covered,
    topmost: hit === estop || estop.contains(hit), hit: name(hit),
    vw: Math.min(window.innerWidth, vv ? vv.width : Infinity), vh: Math.min(window.innerHeight, vv ? vv.height : Infinity),
    scrollY: window.scrollY, maxScroll: document.documentElement.scrollHeight - window.innerHeight,
  };
}

// Scrolls the page to `where` (top, middle or bottom) and returns estopOnScreen() measured in the
// same frame it is there (the page grows as events come in: it scrolls again until it is).
// Polled from here, a frame at a time, with page.evaluate of estopOnScreen's source: the viewer's
// Content-Security-Policy (no 'unsafe-eval') forbids new Function inside a waitForFunction poll.
async function scrollTo(page, where) {
  const deadline = Date.now() + HANG_MS;
  const expr = `(async () => {
    const target = () => {
      const max = document.documentElement.scrollHeight - window.innerHeight;
      return ${JSON.stringify(where)} === 'top' ? 0 : ${JSON.stringify(where)} === 'middle' ? Math.round(max / 2) : max;
    };
    if (Math.abs(window.scrollY - target()) > 1) {
      window.scrollTo(0, target());
      await new Promise((r) => requestAnimationFrame(r));
    }
    if (Math.abs(window.scrollY - target()) > 1) return null;
    return (${estopOnScreen.toString()})();
  })()`;
  for (;;) {
    const r = await page.evaluate(expr);
    if (r) return r;
    check(Date.now() < deadline, `the page did not stay scrolled to the ${where} within ${HANG_MS} ms`);
  }
}

const inside = (r, vw, vh) => r.left >= -0.5 && r.top >= -0.5 && r.right <= vw + 0.5 && r.bottom <= vh + 0.5;
const fmtBox = (r) => `[${r.left.toFixed(0)}, ${r.top.toFixed(0)}, ${r.right.toFixed(0)}, ${r.bottom.toFixed(0)}]`;
const centre = (r) => ({ x: (r.left + r.right) / 2, y: (r.top + r.bottom) / 2 });

// Boxes {x, y, w, h}: overlap area.
const overlapArea = (a, b) => Math.max(0, Math.min(a.x + a.w, b.x + b.w) - Math.max(a.x, b.x)) *
  Math.max(0, Math.min(a.y + a.h, b.y + b.h) - Math.max(a.y, b.y));

await session(server, 'phone-layout', { viewport: { width: 412, height: 900 }, deviceScaleFactor: 2, isMobile: true, hasTouch: true }, async (page) => {
  // Go to a place nobody labeled answers 404 (the error panel).
  const problems = watchPage(page, 'phone-layout', /status of (404|409)/);
  await page.goto(base + '/', { waitUntil: 'load' });
  await waitLive(page);

  await test('phone 412x900: the E-STOP is on screen, on top and engages, whatever is open and however far the page is scrolled', async () => {
    // A corridor wall line (mapped within the first keyframes) to open and to go to.
    const line = await waitSim(base, async () => (await getJson(base, '/api/v1/landmarks?kind=line')).landmarks
      .find((l) => Math.abs(l.line.to[1] - l.line.from[1]) < 0.1 && Math.hypot(l.line.to[0] - l.line.from[0], l.line.to[1] - l.line.from[1]) > 1.0), 60);
    check(line, 'no corridor wall line was mapped within 60 s of sim time');
    const named = await sendJson(base, 'PATCH', `/api/v1/landmarks/${line.id}`, { label: 'Shape Corridor' });
    check(named.ok, `PATCH landmark ${line.id} answered ${named.status}`);
    await page.waitForFunction((id) => window.semnav.landmarks && window.semnav.landmarks.landmarks.some((l) => l.id === id && l.label === 'Shape Corridor'),
      line.id, { timeout: HANG_MS });

    // Each panel of the app, opened as a user would; the later ones stay open too.
    const panels = [
      ['nothing open', async () => {}],
      ['the map layers', async () => {
        await page.evaluate(() => window.scrollTo(0, 0));
        await page.tap('#layers');
        check(await page.isVisible('#layers-panel'), 'the layers panel did not open');
      }],
      ['labeling (waiting for the gesture)', async () => {
        await page.fill('#label-text', 'Shape Wall');
        await page.tap('#btn-label-plane');
        await page.waitForFunction(() => (window.semnav.lastState.labeling || []).some((l) => l.label === 'Shape Wall' && l.state === 'waiting'),
          null, { timeout: HANG_MS });
      }],
      ['a place chosen on the map (its details, Go here)', async () => {
        await page.evaluate(() => window.scrollTo(0, 0));
        await page.tap('#layers');  // closes the layers panel, which covers the map
        await page.tap('#fit');
        await nextFrames(page);
        const mid = { x: (line.line.from[0] + line.line.to[0]) / 2, y: (line.line.from[1] + line.line.to[1]) / 2 };
        const at = await clientPoint(page, mid.x, mid.y);
        await page.touchscreen.tap(at.x, at.y);
        await page.waitForSelector('#lm-details:not([hidden])', { timeout: HANG_MS });
      }],
      ['going to a place (Go to "Shape Corridor")', async () => {
        await page.fill('#goto-label', 'Shape Corridor');
        await page.tap('#btn-goto');
        await page.waitForFunction(() => document.getElementById('task-status').dataset.type === 'go_to', null, { timeout: HANG_MS });
      }],
      ['an error shown', async () => {
        await page.fill('#goto-label', 'Nowhere Special');
        await page.tap('#btn-goto');
        await page.waitForSelector('#error:not([hidden])', { timeout: HANG_MS });
      }],
    ];
    let taps = 0;
    for (const [name, open] of panels) {
      await open();
      for (const where of ['top', 'middle', 'bottom']) {
        const o = await scrollTo(page, where);
        const at = `${name}, scrolled to the ${where} (${o.scrollY.toFixed(0)} of ${o.maxScroll.toFixed(0)} px)`;
        check(o.maxScroll > 200, `${at}: the page does not scroll (${o.maxScroll} px): nothing tested`);
        check(inside(o.estop, o.vw, o.vh), `${at}: the E-STOP ${fmtBox(o.estop)} is not inside the ${o.vw}x${o.vh} viewport`);
        check(o.topmost, `${at}: the E-STOP's centre shows ${o.hit}, not the E-STOP`);
        check(inside(o.release, o.vw, o.vh), `${at}: Release ${fmtBox(o.release)} is not inside the viewport`);
        // At the end of the page the last controls and text sit above the bar.
        if (where === 'bottom') check(o.covered.length === 0, `${at}: the e-stop bar ${fmtBox(o.bar)} covers ${o.covered.join(', ')}`);
        // A tap right where it is (no scrolling first) engages it; Release releases it.
        const c = centre(o.estop);
        await page.touchscreen.tap(c.x, c.y);
        await waitApiState((s) => s.estop && s.estop.engaged === true, `the e-stop to engage (${at})`);
        // Engaged (its banner shown, an event listed: the page may grow), both stay on screen.
        await nextFrames(page);
        const after = await page.evaluate(estopOnScreen);
        check(inside(after.estop, after.vw, after.vh) && after.topmost, `${at}: with the e-stop engaged the E-STOP ${fmtBox(after.estop)} is off screen or covered (${after.hit})`);
        check(inside(after.release, after.vw, after.vh), `${at}: Release is off screen with the e-stop engaged`);
        const rc = centre(after.release);
        await page.touchscreen.tap(rc.x, rc.y);
        await waitApiState((s) => s.estop && s.estop.engaged === false, `the e-stop to release (${at})`);
        taps++;
      }
      await page.screenshot({ path: path.join(artifacts, `phone-layout-${name.replace(/\W+/g, '_').replace(/_+$/, '')}.png`) });
    }
    console.log(`     E-STOP engaged and released by ${taps} taps (${panels.length} panels x top, middle, bottom)`);
    // Leave nothing running for the next tests.
    const st = await getJson(base, '/api/v1/state');
    for (const l of st.labeling || []) {
      if (l.state === 'waiting' || l.state === 'locating') await sendJson(base, 'POST', `/api/v1/labeling/${l.id}/cancel`);
    }
    for (const t of st.tasks || []) {
      if (t.state === 'accepted' || t.state === 'executing') await sendJson(base, 'POST', `/api/v1/tasks/${t.id}/cancel`);
    }
    await page.tap('#error-close').catch(() => {});
    check(problems.length === 0, problems.join('; '));
  });

  await test('phone: people\'s names on the map do not overlap when they stand close (Bob and Carol; the user and their track)', async () => {
    await page.evaluate(() => window.scrollTo(0, 0));
    if (await page.isVisible('#layers-panel')) await page.tap('#layers');
    await page.tap('#fit');
    // Bob and Carol stand 1.2 m apart in the conference room; the robot starts 1.2 m from the
    // user Alice and tracks her.
    const h = await page.waitForFunction(() => {
      const s = window.semnav.drawnState, labels = window.semnav.drawnLabels;
      if (!s || !s.sim || !Array.isArray(labels)) return null;
      const by = (t) => labels.find((l) => l.text === t);
      const user = s.sim.people.find((p) => p.is_user);
      const track = user && (s.people || []).find((p) => Math.hypot(p.x - user.x, p.y - user.y) < 0.6);
      const tl = track && labels.find((l) => l.kind !== 'person' && l.kind !== 'user' && l.text === `T${track.track_id}`);
      return by('Bob') && by('Carol') && by(`${user.name} (user)`) && tl ? { user: `${user.name} (user)`, track: tl.text } : null;
    }, null, { timeout: HANG_MS, polling: 100 });
    const who = await h.jsonValue();
    const colours = {  // the label colours of the view (sim truth purple, the user green, tracks dark orange)
      Bob: [90, 55, 150], Carol: [90, 55, 150], [who.user]: [19, 163, 107], [who.track]: [138, 79, 0],
    };
    const show = (l) => `"${l.text}" [${l.box.x.toFixed(0)}, ${l.box.y.toFixed(0)}, ${l.box.w.toFixed(0)}x${l.box.h.toFixed(0)}]${l.displaced ? ' displaced' : ''}`;
    // Several frames in a row (the people's tracks move a little each), each read at once: the
    // labels as placed and, inside the boxes of these four, how many pixels show their colour.
    const FRAMES = 8;
    let lastFrame = await page.evaluate(() => window.semnav.frames);
    for (let f = 0; f < FRAMES; f++) {
      await page.waitForFunction((n) => window.semnav.frames > n, lastFrame, { timeout: HANG_MS });
      const snap = await page.evaluate((colours) => {
        const labels = window.semnav.drawnLabels;
        const c = document.getElementById('map');
        const k = c.width / c.getBoundingClientRect().width;
        const ctx = c.getContext('2d');
        const pixels = {};
        for (const [text, [r0, g0, b0]] of Object.entries(colours)) {
          const l = labels.find((q) => q.text === text);
          if (!l) { pixels[text] = -1; continue; }
          const x0 = Math.max(0, Math.round(l.box.x * k)), y0 = Math.max(0, Math.round(l.box.y * k));
          const w = Math.min(c.width - x0, Math.round(l.box.w * k)), h = Math.min(c.height - y0, Math.round(l.box.h * k));
          let n = 0;
          if (w > 0 && h > 0) {
            const d = ctx.getImageData(x0, y0, w, h).data;
            for (let i = 0; i < d.length; i += 4) if (Math.abs(d[i] - r0) < 45 && Math.abs(d[i + 1] - g0) < 45 && Math.abs(d[i + 2] - b0) < 45) n++;
          }
          pixels[text] = n;
        }
        return { labels, pixels, frame: window.semnav.frames, scale: window.semnav.scale };
      }, colours);
      lastFrame = snap.frame;
      const labels = snap.labels;
      const by = (t) => labels.find((l) => l.text === t);
      const at = `frame ${f + 1} of ${FRAMES}`;
      for (const t of Object.keys(colours)) check(by(t), `${at}: no "${t}" label drawn`);
      if (f === 0) {
        console.log(`     ${labels.length} labels at ${snap.scale.toFixed(1)} px/m: ${Object.keys(colours).map((t) => show(by(t))).join(', ')}`);
        // The case at hand: at their usual spots (centred above each) these names would collide.
        for (const [a, b] of [['Bob', 'Carol'], [who.user, who.track]]) {
          check(overlapArea(by(a).home, by(b).home) > 0, `"${a}" and "${b}" would not collide at their usual spots: nothing tested`);
        }
      }
      // No two labels drawn overlap; a label moved off its usual spot points at its anchor.
      const clashes = [];
      for (let i = 0; i < labels.length; i++) {
        for (let j = i + 1; j < labels.length; j++) {
          const a = labels[i].box, b = labels[j].box;
          const ox = Math.min(a.x + a.w, b.x + b.w) - Math.max(a.x, b.x), oy = Math.min(a.y + a.h, b.y + b.h) - Math.max(a.y, b.y);
          if (ox > 0.5 && oy > 0.5) clashes.push(`${show(labels[i])} and ${show(labels[j])} (${ox.toFixed(0)}x${oy.toFixed(0)} px)`);
        }
      }
      check(clashes.length === 0, `${at}: labels overlap: ${clashes.join('; ')}`);
      for (const l of labels) {
        if (!l.displaced) continue;
        const gapX = Math.max(l.box.x - l.anchor.x, 0, l.anchor.x - (l.box.x + l.box.w));
        const gapY = Math.max(l.box.y - l.anchor.y, 0, l.anchor.y - (l.box.y + l.box.h));
        check(l.leader || Math.hypot(gapX, gapY) < 12, `${at}: ${show(l)} is ${Math.hypot(gapX, gapY).toFixed(0)} px from its anchor without a leader line`);
      }
      // The names are drawn where the boxes say: their colours inside each box.
      for (const t of Object.keys(colours)) {
        check(snap.pixels[t] >= 3, `${at}: "${t}" is not drawn in its box ${show(by(t))} (${snap.pixels[t]} pixels of its colour)`);
      }
    }
    await page.screenshot({ path: path.join(artifacts, 'phone-layout-labels.png') });
    check(problems.length === 0, problems.join('; '));
  });

  await test('phone: the map tools and the legend cover none of the fitted map; Center keeps the robot clear of the tools', async () => {
    await page.evaluate(() => window.scrollTo(0, 0));
    await page.tap('#fit');
    await nextFrames(page);
    // Computed from the map and worldToScreen (not the view's own bounds hook).
    const geo = () => page.evaluate(() => {
      const m = window.semnav.map, c = document.getElementById('map').getBoundingClientRect();
      const a = window.semnav.worldToScreen(m.origin.x, m.origin.y + m.height * m.resolution);
      const b = window.semnav.worldToScreen(m.origin.x + m.width * m.resolution, m.origin.y);
      const map = { left: c.left + a.x, top: c.top + a.y, right: c.left + b.x, bottom: c.top + b.y };
      const union = (els) => els.map((e) => e.getBoundingClientRect()).filter((r) => r.width > 0)
        .reduce((u, r) => ({ left: Math.min(u.left, r.left), top: Math.min(u.top, r.top), right: Math.max(u.right, r.right), bottom: Math.max(u.bottom, r.bottom) }),
          { left: Infinity, top: Infinity, right: -Infinity, bottom: -Infinity });
      const tools = union([...document.querySelectorAll('.map-tools button')]);
      const legend = union([document.querySelector('.legend')]);
      const robot = window.semnav.robotScreenPos();
      return { map, tools, legend, canvas: { left: c.left, top: c.top, right: c.right, bottom: c.bottom },
        robot: robot && { left: robot.clientX - robot.radius, top: robot.clientY - robot.radius, right: robot.clientX + robot.radius, bottom: robot.clientY + robot.radius } };
    });
    const meets = (a, b) => Math.min(a.right, b.right) - Math.max(a.left, b.left) > 0.5 && Math.min(a.bottom, b.bottom) - Math.max(a.top, b.top) > 0.5;
    const g = await geo();
    console.log(`     canvas ${fmtBox(g.canvas)}, tools ${fmtBox(g.tools)}, legend ${fmtBox(g.legend)}, fitted map ${fmtBox(g.map)}`);
    check(meets(g.map, g.canvas), `the fitted map ${fmtBox(g.map)} is not on the canvas ${fmtBox(g.canvas)}`);
    check(!meets(g.tools, g.map), `the map tools ${fmtBox(g.tools)} cover the fitted map ${fmtBox(g.map)}`);
    check(!meets(g.legend, g.map), `the legend ${fmtBox(g.legend)} covers the fitted map ${fmtBox(g.map)}`);
    check(g.robot && !meets(g.tools, g.robot), `the map tools cover the robot ${g.robot && fmtBox(g.robot)}`);
    await page.tap('#center');
    await nextFrames(page);
    const c = await geo();
    check(c.robot && meets(c.robot, c.canvas) && !meets(c.tools, c.robot) && !meets(c.legend, c.robot),
      `centred, the robot ${c.robot && fmtBox(c.robot)} is off the canvas or under the tools ${fmtBox(c.tools)} or the legend`);
    await page.tap('#fit');
    await page.screenshot({ path: path.join(artifacts, 'phone-layout-map.png') });
    check(problems.length === 0, problems.join('; '));
  });
});
