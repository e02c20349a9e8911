#!/usr/bin/env node
// The camera mast in the viewer: while "Label Planar Surface" waits for the pointing gesture the
// server pans the camera toward the user (state camera.pan), and the field-of-view wedge on the
// map turns with it; when the session ends it turns back to straight ahead.
//   node camera.test.mjs --server <semnav-server> --artifacts <dir> [--web-root <dir>]
import path from 'node:path';
import {
  artifacts, check, countPixels, nextFrames, sendJson, Server, session, startOrExit, test, waitLive, waitSim, watchPage,
  WAIT_MS,
} from './harness.mjs';

const server = new Server('camera-test', ['--realtime-factor', '1']);
const base = await startOrExit(server);
const SIDE = { x: 2.5, y: -0.75 };  // beside the robot (start (2.0, 0.5) facing +x), to its right
// Simulated motion (the walk, the mast's turn) is waited for in sim time: the user walks 1.4 m at
// 1 m/s; the mast turns 1.2 rad.
const WALK_S = 10, PAN_S = 10;

// The wedge's tint: the light blue of COLORS.fov over the light free cells.
const isFovTint = ([r, g, b]) => b > 200 && b - r > 15 && g < b;

// How many tinted pixels in small boxes at `r` m from the optical centre along `dir` (rad, map).
async function tintAt(page, fov, dir, r) {
  const p = await page.evaluate(({ x, y }) => window.semnav.worldToScreen(x, y),
    { x: fov.x + r * Math.cos(dir), y: fov.y + r * Math.sin(dir) });
  return countPixels(page, p.x, p.y, 4, 4, isFovTint.toString());
}

await session(server, 'camera', { viewport: { width: 1280, height: 800 } }, async (page) => {
  const problems = watchPage(page, 'camera');

  await test('camera: Label Planar Surface turns the camera and its wedge toward the user; it turns back after', async () => {
    await page.goto(base + '/', { waitUntil: 'load' });
    await waitLive(page);
    const walk = await sendJson(base, 'POST', '/api/v1/sim/user/walk', { to: [SIDE.x, SIDE.y] });
    check(walk.ok, `sim walk answered ${walk.status}`);
    check(await waitSim(page, (s, { x, y }) => {
      const u = s.sim.people.find((p) => p.is_user);
      return Math.hypot(u.x - x, u.y - y) < 0.1 && Math.hypot(u.vx, u.vy) < 0.05;
    }, WALK_S, SIDE), `the user did not stop at (${SIDE.x}, ${SIDE.y}) within ${WALK_S} s of sim time`);
    await page.click('#center');
    for (let i = 0; i < 3; i++) await page.click('#zoom-in');
    await nextFrames(page);
    const fov0 = await page.evaluate(() => window.semnav.cameraFov());
    const s0 = await page.evaluate(() => window.semnav.lastState);
    check(s0.camera.pan === 0 && s0.camera.aim_track === null, `camera ${JSON.stringify(s0.camera)} before any session`);
    const u = s0.sim.people.find((p) => p.is_user);
    const toUser = Math.atan2(u.y - fov0.y, u.x - fov0.x);
    check(toUser - s0.robot.pose.theta < -0.8, 'the user is not beside the robot');
    // Straight ahead is inside the wedge, the user's side (at 1 m, before the user) is not.
    const ahead0 = await tintAt(page, fov0, fov0.dir, 1.5), side0 = await tintAt(page, fov0, toUser, 0.9);
    await page.screenshot({ path: path.join(artifacts, 'camera-ahead.png') });

    await page.fill('#label-text', 'Somewhere');
    await page.click('#btn-label-plane');
    await page.waitForFunction(() => /point at the surface now/.test(document.getElementById('label-status').textContent),
      null, { timeout: WAIT_MS });
    const turned = await waitSim(page, (s, want) => s.camera.aim_track !== null && Math.abs(s.robot.pose.theta + s.camera.pan - want) < 0.1,
      PAN_S, toUser);
    check(turned, `the camera did not turn toward the user within ${PAN_S} s of sim time: ` +
      `${JSON.stringify(await page.evaluate(() => window.semnav.lastState.camera))}`);
    await nextFrames(page);
    const s1 = await page.evaluate(() => window.semnav.lastState);
    const fov1 = await page.evaluate(() => window.semnav.cameraFov());
    const ahead1 = await tintAt(page, fov1, s1.robot.pose.theta, 1.5), side1 = await tintAt(page, fov1, toUser, 0.9);
    const aimed = s1.people.find((p) => p.track_id === s1.camera.aim_track);
    console.log(`     pan ${s0.camera.pan.toFixed(2)} -> ${s1.camera.pan.toFixed(2)} rad (user at ${(toUser - s1.robot.pose.theta).toFixed(2)} rad); ` +
      `wedge tint ahead ${ahead0} -> ${ahead1} px, toward the user ${side0} -> ${side1} px; aimed at track ${s1.camera.aim_track}`);
    await page.screenshot({ path: path.join(artifacts, 'camera-toward-user.png') });
    check(aimed && Math.hypot(aimed.x - u.x, aimed.y - u.y) < 0.4, `the camera aims at track ${s1.camera.aim_track}, not at the user`);
    check(Math.abs(fov1.dir - toUser) < 0.1, `the page's wedge points at ${fov1.dir.toFixed(2)} rad, the user is at ${toUser.toFixed(2)}`);
    check(ahead0 >= 20 && side0 <= 5, `before: the wedge tints ${ahead0} px ahead and ${side0} px toward the user`);
    check(side1 >= 20 && ahead1 <= 5, `while labeling: the wedge tints ${side1} px toward the user and ${ahead1} px ahead`);

    const session = s1.labeling.find((l) => l.state === 'waiting');
    const cancel = await sendJson(base, 'POST', `/api/v1/labeling/${session.id}/cancel`);
    check(cancel.ok, `cancel answered ${cancel.status}`);
    check(await waitSim(page, (s) => s.camera.pan === 0 && s.camera.aim_track === null, PAN_S),
      `the camera did not turn back within ${PAN_S} s of sim time after the session`);
    await nextFrames(page);
    const fov2 = await page.evaluate(() => window.semnav.cameraFov());
    const ahead2 = await tintAt(page, fov2, fov2.dir, 1.5);
    check(ahead2 >= 20, `after the session the wedge tints only ${ahead2} px straight ahead`);
    check(problems.length === 0, problems.join('; '));
  });
});
