// Simulation controls: walk the simulated user along a collision-free route (A* on the occupancy
// grid, since POST /api/v1/sim/user/walk walks a straight line), make them point, and run the
// paper's scenarios live as scripted sequences of ordinary API calls.
import { api } from './api.js';
import { landmarkClass, planeHeight, MapView } from './map_view.js';

export const WALK_OPTIONS = {
  clearance: 0.3,       // m, kept from occupied and unknown cells (person radius + margin)
  reached: 0.3,         // m, a waypoint counts as reached this close
  stall_s: 20,          // s of sim time without reaching the next waypoint: give up
  point_duration: 4,    // s, how long the user holds a pointing gesture
  wall_point_z: 1.0,    // m, height pointed at on a wall
};

// ---- routing on the occupancy grid --------------------------------------------------------------

// Cells within `clearance` of an occupied or unknown cell are blocked (chamfer distance transform).
function blockedCells(map, clearance) {
  const { width: W, height: H, cells } = map;
  const INF = 1e9;
  const d = new Float32Array(W * H);
  for (let i = 0; i < W * H; i++) d[i] = cells[i] < 0 || cells[i] >= 50 ? 0 : INF;
  const a = 1, b = Math.SQRT2;
  for (let y = 0; y < H; y++) {
    for (let x = 0; x < W; x++) {
      const i = y * W + x;
      if (x > 0) d[i] = Math.min(d[i], d[i - 1] + a);
      if (y > 0) {
        d[i] = Math.min(d[i], d[i - W] + a);
        if (x > 0) d[i] = Math.min(d[i], d[i - W - 1] + b);
        if (x < W - 1) d[i] = Math.min(d[i], d[i - W + 1] + b);
      }
    }
  }
  for (let y = H - 1; y >= 0; y--) {
    for (let x = W - 1; x >= 0; x--) {
      const i = y * W + x;
      if (x < W - 1) d[i] = Math.min(d[i], d[i + 1] + a);
      if (y < H - 1) {
        d[i] = Math.min(d[i], d[i + W] + a);
        if (x < W - 1) d[i] = Math.min(d[i], d[i + W + 1] + b);
        if (x > 0) d[i] = Math.min(d[i], d[i + W - 1] + b);
      }
    }
  }
  const r = clearance / map.resolution;
  const blocked = new Uint8Array(W * H);
  for (let i = 0; i < W * H; i++) blocked[i] = d[i] < r ? 1 : 0;
  return blocked;
}

class Heap {
  constructor() { this.k = []; this.v = []; }
  get size() { return this.k.length; }
  push(key, val) {
    const k = this.k, v = this.v;
    let i = k.length;
    k.push(key); v.push(val);
    while (i > 0) {
      const p = (i - 1) >> 1;
      if (k[p] <= key) break;
      k[i] = k[p]; v[i] = v[p]; i = p;
    }
    k[i] = key; v[i] = val;
  }
  pop() {
    const k = this.k, v = this.v;
    const top = v[0];
    const lk = k.pop(), lv = v.pop();
    if (k.length) {
      let i = 0;
      for (;;) {
        const l = 2 * i + 1, r = l + 1;
        let m = i, mk = lk;
        if (l < k.length && k[l] < mk) { m = l; mk = k[l]; }
        if (r < k.length && k[r] < mk) { m = r; mk = k[r]; }
        if (m === i) break;
        k[i] = k[m]; v[i] = v[m]; i = m;
      }
      k[i] = lk; v[i] = lv;
    }
    return top;
  }
}

export class Router {
  constructor(map, options = WALK_OPTIONS) {
    this.map = map;
    this.blocked = blockedCells(map, options.clearance);
  }

  cellOf(x, y) {
    const m = this.map;
    const c = Math.floor((x - m.origin.x) / m.resolution), r = Math.floor((y - m.origin.y) / m.resolution);
    return c >= 0 && r >= 0 && c < m.width && r < m.height ? r * m.width + c : -1;
  }

  centerOf(i) {
    const m = this.map;
    return { x: m.origin.x + ((i % m.width) + 0.5) * m.resolution, y: m.origin.y + (Math.floor(i / m.width) + 0.5) * m.resolution };
  }

  // The free cell nearest to i (breadth first, up to ~1 m away), or -1.
  nearestFree(i) {
    if (i < 0) return -1;
    if (!this.blocked[i]) return i;
    const W = this.map.width, limit = Math.ceil(1.0 / this.map.resolution);
    const seen = new Set([i]);
    let frontier = [i];
    for (let ring = 0; ring < limit && frontier.length; ring++) {
      const next = [];
      for (const c of frontier) {
        for (const n of [c - 1, c + 1, c - W, c + W]) {
          if (n < 0 || n >= this.blocked.length || seen.has(n)) continue;
          if (!this.blocked[n]) return n;
          seen.add(n);
          next.push(n);
        }
      }
      frontier = next;
    }
    return -1;
  }

  clearLine(a, b) {
    const step = this.map.resolution / 2;
    const n = Math.max(1, Math.ceil(Math.hypot(b.x - a.x, b.y - a.y) / step));
    for (let k = 0; k <= n; k++) {
      const i = this.cellOf(a.x + ((b.x - a.x) * k) / n, a.y + ((b.y - a.y) * k) / n);
      if (i < 0 || this.blocked[i]) return false;
    }
    return true;
  }

  // Waypoints (m) from `from` to `to` (the last one is `to` itself when it is free), or null
  // when no route exists.
  route(from, to) {
    const W = this.map.width;
    const s = this.nearestFree(this.cellOf(from.x, from.y));
    const g = this.nearestFree(this.cellOf(to.x, to.y));
    if (s < 0 || g < 0) return null;
    const gx = g % W, gy = Math.floor(g / W);
    const h = (i) => Math.hypot((i % W) - gx, Math.floor(i / W) - gy);
    const cost = new Float64Array(this.blocked.length).fill(Infinity);
    const parent = new Int32Array(this.blocked.length).fill(-1);
    const closed = new Uint8Array(this.blocked.length);
    const open = new Heap();
    cost[s] = 0;
    open.push(h(s), s);
    const steps = [[1, 0, 1], [-1, 0, 1], [0, 1, 1], [0, -1, 1], [1, 1, Math.SQRT2], [1, -1, Math.SQRT2], [-1, 1, Math.SQRT2], [-1, -1, Math.SQRT2]];
    let found = false;
    while (open.size) {
      const i = open.pop();
      if (closed[i]) continue;  // a stale duplicate
      closed[i] = 1;
      if (i === g) { found = true; break; }
      const x = i % W, y = Math.floor(i / W);
      for (const [dx, dy, c] of steps) {
        const nx = x + dx, ny = y + dy;
        if (nx < 0 || ny < 0 || nx >= W || ny >= this.map.height) continue;
        const n = ny * W + nx;
        if (this.blocked[n] || closed[n]) continue;
        if (dx && dy && (this.blocked[y * W + nx] || this.blocked[ny * W + x])) continue;
        const nc = cost[i] + c;
        if (nc < cost[n]) { cost[n] = nc; parent[n] = i; open.push(nc + h(n), n); }
      }
    }
    if (!found) return null;
    const cells = [];
    for (let i = g; i >= 0; i = parent[i]) cells.push(i);
    cells.reverse();
    const pts = cells.map((i) => this.centerOf(i));
    pts[0] = { x: from.x, y: from.y };
    if (g === this.cellOf(to.x, to.y)) pts[pts.length - 1] = { x: to.x, y: to.y };
    // String pulling: keep a waypoint only where the straight line would leave the free space.
    const out = [];
    let anchor = pts[0];
    for (let k = 1; k < pts.length; k++) {
      if (k === pts.length - 1 || !this.clearLine(anchor, pts[k + 1])) {
        out.push(pts[k]);
        anchor = pts[k];
      }
    }
    return out;
  }
}

// ---- pointing targets -------------------------------------------------------------------------

function nearestOnPolygon(x, y, poly) {
  let best = { d: Infinity, x, y };
  for (let i = 0, j = poly.length - 1; i < poly.length; j = i++) {
    const [ax, ay] = poly[j], [bx, by] = poly[i];
    const dx = bx - ax, dy = by - ay, len2 = dx * dx + dy * dy;
    const t = len2 > 0 ? Math.max(0, Math.min(1, ((x - ax) * dx + (y - ay) * dy) / len2)) : 0;
    const px = ax + t * dx, py = ay + t * dy, d = Math.hypot(x - px, y - py);
    if (d < best.d) best = { d, x: px, y: py };
  }
  return best;
}

// The 3-D point [x, y, z] the user should point at for a click at (x, y) on `landmark` (or on
// the floor when there is none): on a table's top, on a wall at arm height, at a sign's plate.
export function pointTargetFor(x, y, landmark, options = WALK_OPTIONS) {
  if (!landmark) return [x, y, 0.0];
  const cls = landmarkClass(landmark);
  if (cls === 'surface' || cls === 'floor') return [x, y, planeHeight(landmark) ?? 0.0];
  if ((cls === 'door_sign' || cls === 'point') && Array.isArray(landmark.point)) return [...landmark.point];
  if (cls === 'wall' && Array.isArray(landmark.hull)) {
    const p = nearestOnPolygon(x, y, landmark.hull);
    return [p.x, p.y, options.wall_point_z];
  }
  if (cls === 'line' && landmark.line) {
    const { from, to } = landmark.line;
    const p = nearestOnPolygon(x, y, [from, to]);
    return [p.x, p.y, options.wall_point_z];
  }
  const c = MapView.landmarkCenter(landmark);
  return c ? [c.x, c.y, options.wall_point_z] : [x, y, 0.0];
}

// ---- the walking user -------------------------------------------------------------------------

// Drives the simulated user along a route, one straight walk command per waypoint.
export class UserWalker {
  constructor({ getState, getMap, onRoute, onError, options = WALK_OPTIONS }) {
    this.getState = getState;
    this.getMap = getMap;
    this.onRoute = onRoute;   // (route | null) for drawing
    this.onError = onError;
    this.options = options;
    this.router = null;
    this.routerMap = null;
    this.route = null;
    this.waiters = [];
    this.sentAt = null;
  }

  user() {
    const s = this.getState();
    return s && s.sim ? (s.sim.people || []).find((p) => p.is_user) || null : null;
  }

  _router() {
    const map = this.getMap();
    if (!map) return null;
    if (this.routerMap !== map) { this.router = new Router(map, this.options); this.routerMap = map; }
    return this.router;
  }

  // Starts walking to (x, y); resolves true on arrival, false when stopped, rerouted or stalled.
  async walkTo(x, y) {
    const u = this.user();
    const router = this._router();
    if (!u || !router) throw new Error('the simulated user is not known yet');
    const route = router.route({ x: u.x, y: u.y }, { x, y });
    if (!route || route.length === 0) throw new Error(`no walkable route to (${x.toFixed(1)}, ${y.toFixed(1)})`);
    this.stop();
    this.route = route;
    this.onRoute(route);
    const done = new Promise((resolve) => this.waiters.push(resolve));
    await this._send();
    return done;
  }

  async _send() {
    const w = this.route && this.route[0];
    if (!w) return;
    const s = this.getState();
    this.sentAt = s ? s.sim_time : null;
    try {
      await api.simUserWalk([w.x, w.y]);
    } catch (e) {
      this.onError(e);
      this._finish(false);
    }
  }

  _finish(ok) {
    this.route = null;
    this.onRoute(null);
    const w = this.waiters;
    this.waiters = [];
    for (const r of w) r(ok);
  }

  stop() {
    if (this.route) this._finish(false);
  }

  // Called with every state message: advances to the next waypoint.
  onState(state) {
    if (!this.route) return;
    const u = this.user();
    if (!u) return;
    const w = this.route[0];
    if (Math.hypot(u.x - w.x, u.y - w.y) <= this.options.reached) {
      this.route.shift();
      this.onRoute(this.route);
      if (this.route.length === 0) { this._finish(true); return; }
      this._send();
    } else if (this.sentAt != null && state.sim_time - this.sentAt > this.options.stall_s) {
      this.onError(new Error('the user could not reach the next waypoint'));
      this._finish(false);
    }
  }
}

// ---- scenarios ----------------------------------------------------------------------------------

// Waits (in sim time, via the stream) until pred(state) holds; rejects on timeout or cancel.
// `startGoTo(label)` starts a go_to task the way the page's Go to does (so the page names the place
// in the task's status) and resolves the task record.
export function makeScenarioContext({ getState, getLandmarks, subscribe, walker, log, isCanceled, startGoTo }) {
  const waitFor = (what, pred, timeoutSimS) => new Promise((resolve, reject) => {
    let start = null;
    const off = subscribe((s) => {
      if (isCanceled()) { off(); reject(new Error('canceled')); return; }
      if (start === null) start = s.sim_time;
      let v;
      try { v = pred(s); } catch (e) { off(); reject(e); return; }
      if (v) { off(); resolve(v); } else if (s.sim_time - start > timeoutSimS) {
        off(); reject(new Error(`timed out waiting for ${what}`));
      }
    });
  });
  const check = () => { if (isCanceled()) throw new Error('canceled'); };
  return {
    step: (text) => { check(); log(text); },
    walk: async (x, y) => {
      check();
      const ok = await walker.walkTo(x, y);
      check();
      if (!ok) throw new Error(`the user did not reach (${x}, ${y})`);
    },
    waitFor,
    sleep: (simS) => waitFor(`${simS} s`, (() => { let t0 = null; return (s) => { if (t0 === null) t0 = s.sim_time; return s.sim_time - t0 >= simS; }; })(), simS + 5),
    state: getState,
    landmarks: getLandmarks,
    goTo: async (label) => { check(); return startGoTo ? startGoTo(label) : api.startTask({ type: 'go_to', label }); },
  };
}

const activeTask = (s) => (s.tasks || []).find((t) => t.state === 'accepted' || t.state === 'executing') || null;
const taskById = (s, id) => (s.tasks || []).find((t) => t.id === id) || null;
const labeledAs = (sem, label) => ((sem && sem.landmarks) || []).filter((l) => l.label === label);
const DOOR_HOLD_S = 20;  // s the user holds the door in "Door passing" (Fig. 16 allows 20 s to pass)
const doorSignNamed = (sem, room) => ((sem && sem.landmarks) || []).find((l) => l.kind === 'door_sign' && typeof l.text === 'string' && l.text.split(' ')[0] === room) || null;

// Starts following the user (unless a follow task is running already) and waits for it to lock on.
async function follow(ctx, personId = null) {
  const s = ctx.state();
  const t = s && activeTask(s);
  if (!(t && t.type === 'follow')) await api.startTask(personId == null ? { type: 'follow' } : { type: 'follow', person_id: personId });
  await ctx.waitFor('the robot to follow the user', (st) => {
    const a = activeTask(st);
    return a && a.type === 'follow' && a.state === 'executing' && a.feedback && a.feedback.target_person != null;
  }, 15);
}

// The track of the simulated user (the tracked person nearest their true position), or null.
function userTrack(s) {
  const u = s && s.sim && (s.sim.people || []).find((p) => p.is_user);
  let best = null, bestD = 1.0;
  for (const p of (s && s.people) || []) {
    if (!u || p.x == null || p.y == null) continue;
    const d = Math.hypot(p.x - u.x, p.y - u.y);
    if (d < bestD) { bestD = d; best = p.track_id; }
  }
  return best;
}

// Throws unless the follow task still runs (a scenario must not report "done" for a robot that
// stopped following on the way).
function stillFollowing(ctx) {
  const s = ctx.state();
  const t = s && (s.tasks || [])[0];
  if (!(t && t.type === 'follow' && (t.state === 'executing' || t.state === 'accepted'))) {
    throw new Error(`the robot stopped following${t && t.reason ? ` (${t.reason})` : ''}`);
  }
}

// Walks the user to (x, y) while the robot follows; fails if it stopped following.
async function lead(ctx, x, y) {
  await ctx.walk(x, y);
  stillFollowing(ctx);
}

// A mapped table top within `radius` of (x, y) whose hull spans at least `minExtent` m (so the
// user can point well inside it), polled from the semantic map.
async function mappedSurfaceNear(ctx, x, y, radius, minExtent, timeoutSimS) {
  let found = null;
  await ctx.waitFor('the table to be mapped', () => {
    const sem = ctx.landmarks();
    for (const l of (sem && sem.landmarks) || []) {
      if (landmarkClass(l) !== 'surface' || !Array.isArray(l.hull)) continue;
      const c = MapView.landmarkCenter(l);
      const xs = l.hull.map((v) => v[0]), ys = l.hull.map((v) => v[1]);
      const extent = Math.max(Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys));
      if (c && Math.hypot(c.x - x, c.y - y) < radius && extent >= minExtent) found = l;
    }
    return found;
  }, timeoutSimS);
  return found;
}

// The robot stands still with the user inside its camera's field of view, far enough for the
// camera to see them from head to hand (at 1.3 m height and 45 deg vertical view the head leaves
// the image closer than ~1.6 m) and within the skeleton tracker's range.
export const USER_VIEW = { min_range: 1.6, max_range: 4.0, margin: 0.15, still_linear: 0.05, still_angular: 0.1 };
export function userInView(s, o = USER_VIEW) {
  const cam = s.camera, p = s.robot && s.robot.pose;
  const u = s.sim && (s.sim.people || []).find((q) => q.is_user);
  if (!cam || !p || !u) return false;
  const ox = p.x + Math.cos(p.theta) * cam.x - Math.sin(p.theta) * cam.y, oy = p.y + Math.sin(p.theta) * cam.x + Math.cos(p.theta) * cam.y;
  const d = Math.hypot(u.x - ox, u.y - oy);
  let off = Math.atan2(u.y - oy, u.x - ox) - (p.theta + cam.yaw);
  off = Math.atan2(Math.sin(off), Math.cos(off));
  return d > o.min_range && d < o.max_range && Math.abs(off) < cam.hfov / 2 - o.margin &&
    Math.abs(s.robot.velocity.linear) < o.still_linear && Math.abs(s.robot.velocity.angular) < o.still_angular;
}

// Points at a landmark and waits for the labeling session to end; returns the session. Like a
// user whose phone still says "waiting for you to point", the user points again when the robot
// has not taken the gesture a few seconds after the arm came down (up to POINT_TRIES gestures):
// the skeleton tracker misses some people's gestures (semnav-eval pointing-population counts them).
const POINT_TRIES = 3;
async function labelByPointing(ctx, label, target) {
  const r = await api.startLabeling(label, 'plane');
  const id = r && r.id;
  await ctx.waitFor('the labeling request', (s) => (s.labeling || []).some((l) => l.id === id && l.state === 'waiting'), 10);
  const session = (s) => (s.labeling || []).find((q) => q.id === id);
  for (let k = 1; ; ++k) {
    await api.simUserPoint(target, WALK_OPTIONS.point_duration);
    let taken;
    try {
      taken = await ctx.waitFor('the gesture to be taken', (s) => {
        const l = session(s);
        return l && l.state !== 'waiting' ? l : null;
      }, WALK_OPTIONS.point_duration + 4);
    } catch (e) {
      if (k === POINT_TRIES || e.message === 'canceled') throw e;
      ctx.step(`no gesture taken yet: pointing again (${k + 1} of ${POINT_TRIES})`);
      continue;
    }
    const busy = ['locating', 'committing'];
    if (!busy.includes(taken.state)) return taken;
    return ctx.waitFor('the pointing gesture to be resolved', (s) => {
      const l = session(s);
      return l && !busy.includes(l.state) ? l : null;
    }, 20);
  }
}

// The paper's scenarios, each a script of API calls with the live page showing what happens.
export const SCENARIOS = {
  // Fig. 3 / §4.3 with §7.1 (following for labeling): the robot follows the user to the lab
  // table, the user enters "Table" and points at it, the label appears on the map.
  label_table: {
    title: 'Label the table (Fig. 3)',
    run: async (ctx) => {
      ctx.step('following the user');
      await follow(ctx);
      ctx.step('walking to the lab table');
      await lead(ctx, 13.8, 2.6);  // through door 214, clear of its open leaf (which hides the user)
      await lead(ctx, 13.7, 4.0);  // at the table's south-west corner: the user hides only its end
      ctx.step('waiting for the table to be mapped');
      const table = await mappedSurfaceNear(ctx, 14.5, 4.8, 1.0, 1.0, 40);
      const c = MapView.landmarkCenter(table);
      ctx.step('stepping up to the table');
      await lead(ctx, c.x, 4.0);  // in front of its middle: the arm points steeply down at it
      // Like the user in Fig. 3, wait for the robot (following) to come to rest facing you, so its
      // camera sees the whole pointing arm and the head (the ray is head -> hand).
      ctx.step('waiting for the robot to face the user');
      await ctx.waitFor('the robot to face the user', userInView, 15).catch(() => {});
      ctx.step('Label Planar Surface "Table" and point at it');
      const session = await labelByPointing(ctx, 'Table', [c.x, c.y, planeHeight(table)]);
      if (session.state !== 'labeled') throw new Error(`labeling ended ${session.state}: ${session.reason}`);
      return `labeled landmark ${session.landmark_id} "Table"`;
    },
  },
  // §6.1 navigation by name (Fig. 13): Go to "Table" from wherever the robot is.
  go_to_table: {
    title: 'Go to "Table" (§6.1)',
    run: async (ctx) => {
      if (!labeledAs(ctx.landmarks(), 'Table').length) throw new Error('nothing is labeled "Table" yet: run "Label the table" first');
      ctx.step('Go to "Table"');
      const t = await ctx.goTo('Table');
      const end = await ctx.waitFor('the robot to arrive', (s) => {
        const r = taskById(s, t.id);
        return r && ['succeeded', 'aborted', 'canceled'].includes(r.state) ? r : null;
      }, 120);
      if (end.state !== 'succeeded') throw new Error(`go to ended ${end.state}: ${end.reason}`);
      return 'arrived at "Table"';
    },
  },
  // §7.2 door passing (Fig. 16): the user walks to the conference room's spring door, stops at it
  // and points through it, then walks in; the robot follows.
  door_passing: {
    title: 'Door passing (Fig. 16)',
    run: async (ctx) => {
      ctx.step('following the user');
      await follow(ctx);
      // The cue needs the door in the semantic map beforehand (§6.2.2: door signs "detected and
      // added to the semantic map beforehand"). Following along the corridor the camera meets
      // the plate beside door 211 only at a grazing angle, and a user who walks up to it stands
      // between it and the robot following them; so the user steps past it and sends the robot
      // to look at the plate (a go_to pose facing it), then has it follow again.
      if (!doorSignNamed(ctx.landmarks(), '211')) {
        ctx.step("showing the robot door 211's sign");
        await lead(ctx, 11.4, 0.6);
        const look = await api.startTask({ type: 'go_to', pose: { x: 10.25, y: 0.55, theta: -Math.PI / 2 } });
        await ctx.waitFor("door 211's sign to be mapped", (s) => {
          if (doorSignNamed(ctx.landmarks(), '211')) return true;
          const r = taskById(s, look.id);
          if (r && ['aborted', 'canceled'].includes(r.state)) throw new Error(`going to face the sign ended ${r.state}: ${r.reason}`);
          return false;
        }, 40);
        ctx.step('following the user again');
        await follow(ctx, userTrack(ctx.state()));
      }
      ctx.step('walking to door 211');
      // Beside the opening on the latch side, within reach of the door and clear of the robot's
      // way in (it stands north-west of the user after being shown the sign).
      await lead(ctx, 10.5, -0.5);
      // The walk counts as done 0.3 m out; the door is held from where the user stops (within
      // 1.5 m of the opening's centre, 1.26 m from here).
      await ctx.waitFor('the user to stop at door 211', (s) => {
        const u = (s.sim.people || []).find((q) => q.is_user);
        return u && Math.hypot(u.x - 10.5, u.y + 0.5) < 0.1;
      }, 5);
      // Fig. 16: the user opens the spring door, points through it and holds it; the robot
      // passes (the §6.2.2 behaviour), then the user follows it in.
      // The user points into the room through the doorway (well inside the cue's 60 deg of the
      // door's normal, whichever ray the robot reads), and again, holding on, when the robot did
      // not take the gesture (as when labeling).
      ctx.step('holding the door open and pointing through it');
      for (let k = 1; ; k++) {
        await api.simUserHoldDoor('door_211', DOOR_HOLD_S, [9.6, -2.6, 0.0], WALK_OPTIONS.point_duration);
        try {
          await ctx.waitFor('the robot to take the door gesture', (s) => {
            stillFollowing(ctx);
            const st = (activeTask(s) || {}).feedback;
            return st && st.strings && st.strings.behavior === 'door_passing';
          }, WALK_OPTIONS.point_duration + 4);
          break;
        } catch (e) {
          if (k === POINT_TRIES || e.message === 'canceled') throw e;
          ctx.step(`the robot did not take the gesture: pointing again (${k + 1} of ${POINT_TRIES})`);
        }
      }
      // Through the door and at its goal beyond it (Execution: it waits there, out of the
      // doorway, until the user has passed).
      await ctx.waitFor('the robot to pass the held door', (s) => {
        stillFollowing(ctx);
        const st = (activeTask(s) || {}).feedback;
        const phase = st && st.strings && st.strings.behavior === 'door_passing' ? st.strings.phase : null;
        return s.robot.pose.y < -1.5 && phase === 'execution';
      }, DOOR_HOLD_S);
      ctx.step('walking into the conference room');
      await ctx.walk(9.45, -0.5);
      await ctx.walk(9.45, -2.0);
      await ctx.walk(8.0, -3.2);
      // The end of Fig. 16: the robot has come through the door after the user.
      ctx.step('waiting for the robot to come through the door');
      await ctx.waitFor('the robot to come through the door', (s) => {
        stillFollowing(ctx);
        return s.robot.pose.y < -1.5;
      }, 30);
      return 'the user and the robot are in the conference room';
    },
  },
  // §3 mapping by following: the user tours the corridor and back while the robot maps it.
  tour: {
    title: 'Map the corridor (§3)',
    run: async (ctx) => {
      ctx.step('following the user');
      await follow(ctx);
      ctx.step('touring the corridor');
      await lead(ctx, 12.0, 0.0);
      await lead(ctx, 19.0, 0.0);
      await lead(ctx, 4.0, 0.0);
      return 'tour done';
    },
  },
};
