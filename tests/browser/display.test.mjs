// Browser test of the controller display served by the real server binary.
//
// Covers: a real stream drawn on the map, the orders and the vertical profile; a request
// with wind, routes, a climbing and a locked aircraft drawn before it is resolved; a
// best-effort advisory (`separated: false`) in the warning colour, fed to the page as a
// recorded event stream; a head-on resolved by a level change (issue 13: the order list,
// the profile strip's markers and requested level) and by turns, from real streams, and
// the closest approach of a recorded level change; and, once the examples of issue 11 are
// served, their real streams.
//
//   cargo build --release && (cd tests/browser && npm ci && npm test)
//
// Env: LUMBERJACK_BIN (default ../../target/release/lumberjack relative to this
// file), LUMBERJACK_ARGS (default "serve --listen 127.0.0.1:0"),
// CHROMIUM (default /usr/bin/chromium).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import fs from 'node:fs/promises';
import path from 'node:path';
import { chromium } from 'playwright-core';

const here = path.dirname(fileURLToPath(import.meta.url));
const repoRoot = path.resolve(here, '..', '..');
const bin = process.env.LUMBERJACK_BIN
  ? path.resolve(process.env.LUMBERJACK_BIN)
  : path.resolve(here, '..', '..', 'target', 'release', 'lumberjack');
const args = (process.env.LUMBERJACK_ARGS || 'serve --listen 127.0.0.1:0').split(/\s+/).filter(Boolean);
const chromiumPath = process.env.CHROMIUM || '/usr/bin/chromium';
const screenshotPath = path.join(repoRoot, 'artifacts', 'display.png');

const LISTENING = /listening on http:\/\/(127\.0\.0\.1:\d+)/;
const ANSI = /\x1b\[[0-9;]*[A-Za-z]/g;

let server;
let serverLog = '';
let baseUrl;
let browser;

function startServer() {
  return new Promise((resolve, reject) => {
    const child = spawn(bin, args, {
      cwd: repoRoot,
      stdio: ['ignore', 'pipe', 'pipe'],
      env: { ...process.env, NO_COLOR: '1' },
    });
    server = child;
    let done = false;
    const timer = setTimeout(() => {
      if (done) return;
      done = true;
      reject(new Error(`server did not print "listening on http://127.0.0.1:PORT" within 30 s; output:\n${serverLog}`));
    }, 30_000);
    const onData = (chunk) => {
      serverLog += chunk.toString();
      if (serverLog.length > 200_000) serverLog = serverLog.slice(-100_000);
      const m = serverLog.replace(ANSI, '').match(LISTENING);
      if (m && !done) {
        done = true;
        clearTimeout(timer);
        resolve(`http://${m[1]}`);
      }
    };
    child.stdout.on('data', onData);
    child.stderr.on('data', onData);
    child.on('error', (e) => {
      if (done) return;
      done = true;
      clearTimeout(timer);
      reject(new Error(`cannot start ${bin}: ${e.message}`));
    });
    child.on('exit', (code, signal) => {
      if (done) return;
      done = true;
      clearTimeout(timer);
      reject(new Error(`server exited early (code ${code}, signal ${signal}); output:\n${serverLog}`));
    });
  });
}

async function stopServer() {
  const child = server;
  server = undefined;
  if (!child || child.exitCode !== null || child.signalCode !== null) return;
  const exited = new Promise((r) => child.once('exit', r));
  child.kill('SIGTERM');
  const timeout = new Promise((r) => setTimeout(() => r('timeout'), 5_000));
  if ((await Promise.race([exited, timeout])) === 'timeout') {
    child.kill('SIGKILL');
    await exited;
  }
}

async function newPage() {
  const context = await browser.newContext({ viewport: { width: 1600, height: 1000 } });
  const page = await context.newPage();
  const pageErrors = [];
  page.on('pageerror', (e) => pageErrors.push(e));
  return { context, page, pageErrors };
}

before(async () => {
  baseUrl = await startServer();
  browser = await chromium.launch({
    executablePath: chromiumPath,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
});

after(async () => {
  try {
    if (browser) await browser.close();
  } finally {
    await stopServer();
  }
});

test('resolves the crossing example and draws the advisory', { timeout: 60_000 }, async () => {
  const { context, page, pageErrors } = await newPage();
  try {
    await page.goto(`${baseUrl}/`);
    await page.waitForSelector('#example option[value="crossing"]', { state: 'attached', timeout: 10_000 });
    await page.selectOption('#example', 'crossing');
    await page.waitForFunction(() => {
      try {
        const req = JSON.parse(document.querySelector('#request').value);
        return Array.isArray(req.aircraft) && req.aircraft.length > 0;
      } catch {
        return false;
      }
    }, null, { timeout: 10_000 });

    const req = JSON.parse(await page.inputValue('#request'));
    req.deadline_s = 3;
    // Horizontal orders only: which plan is best after 3 s depends on how far the ladder got
    // on a busy machine (a descent in one run, turns in another), and this test checks the
    // drawing of a level profile; level changes are drawn in the vertical test below.
    req.vertical_orders = false;
    await page.fill('#request', JSON.stringify(req, null, 2));

    // Before resolving: start/exit markers and nominal paths are drawn.
    await page.waitForSelector('#map .nominal', { state: 'attached' });

    await page.click('#resolve');
    await page.waitForSelector('#map path.trajectory', { state: 'attached', timeout: 10_000 });
    await page.waitForSelector('#orders li', { timeout: 10_000 });
    await page.waitForSelector('#status[data-state="done"]', { timeout: 15_000 });

    const status = (await page.textContent('#status')).trim();
    assert.match(status, /^Done: [a-z_]+ — \d+ advisor(y|ies)$/);

    const callsigns = await page.$$eval('#map path.trajectory', (els) => els.map((e) => e.getAttribute('data-callsign')));
    assert.deepEqual([...new Set(callsigns)].sort(), req.aircraft.map((a) => a.callsign).sort());
    for (const d of await page.$$eval('#map path.trajectory', (els) => els.map((e) => e.getAttribute('d')))) {
      assert.match(d, /^M[-\d.]+,[-\d.]+( L[-\d.]+,[-\d.]+)+$/);
    }
    const orders = await page.$$eval('#orders li', (els) => els.map((e) => e.textContent.trim()));
    assert.ok(orders.length >= 1);
    for (const o of orders) assert.match(o, /^T\+\d{2,}:\d{2} \S/);
    assert.ok(await page.$$eval('#fuel-chart .fuel-point', (els) => els.length) >= 1, 'fuel chart has points');
    assert.notEqual((await page.textContent('#discretisation')).trim(), '—', 'discretisation shown');
    assert.ok(await page.$$eval('#map .protected', (els) => els.length) === 2, 'protected circles of the closest pair');
    assert.equal(await page.isVisible('#error'), false, `unexpected error: ${await page.textContent('#error')}`);

    // The vertical profile: one line per aircraft, level at the requested altitude.
    const profiles = await page.$$eval('#profile path.profile-line', (els) => els.map((e) => [e.getAttribute('data-callsign'), e.getAttribute('data-vertical')]));
    assert.deepEqual(profiles.map(([cs]) => cs).sort(), req.aircraft.map((a) => a.callsign).sort());
    for (const [cs, v] of profiles) assert.equal(v, 'level', `${cs} is level in the crossing example`);
    // Still air, nobody locked, separated.
    assert.equal(await page.$$eval('#map .wind', (els) => els.length), 0);
    assert.equal(await page.$$eval('#map .locked', (els) => els.length), 0);
    assert.equal((await page.textContent('#separated')).trim(), 'yes');
    assert.equal(await page.isVisible('#losses'), false);

    await fs.mkdir(path.dirname(screenshotPath), { recursive: true });
    await page.screenshot({ path: screenshotPath, fullPage: true });
    assert.deepEqual(pageErrors.map(String), []);
  } finally {
    await context.close();
  }
});

test('shows the problem details of an invalid conflict', { timeout: 30_000 }, async () => {
  const { context, page, pageErrors } = await newPage();
  try {
    await page.goto(`${baseUrl}/`);
    const bad = {
      aircraft: [{
        callsign: 'BAD1', type: 'A320',
        position: { x_nm: -20, y_nm: 0 }, altitude_ft: 35000, speed_kt: -5,
        exit: { x_nm: 20, y_nm: 0 },
      }],
    };
    await page.fill('#request', JSON.stringify(bad, null, 2));
    await page.click('#resolve');
    await page.waitForSelector('#error', { state: 'visible', timeout: 10_000 });
    await page.waitForFunction(() => document.querySelector('#error').textContent.includes('/aircraft/0/speed_kt'),
      null, { timeout: 10_000 });
    assert.match(await page.textContent('#error'), /422/);
    assert.equal(await page.getAttribute('#status', 'data-state'), 'error');
    assert.deepEqual(pageErrors.map(String), []);
  } finally {
    await context.close();
  }
});

const EXAMPLES_DIR = path.join(repoRoot, 'examples');
const LOCKED_RGB = 'rgb(141, 153, 166)';
const BEST_EFFORT_RGB = 'rgb(255, 159, 28)';

async function fillRequest(page, req) {
  await page.fill('#request', JSON.stringify(req, null, 2));
  // The page parses the edited request after a short pause and redraws the map.
  await page.waitForFunction((n) => document.querySelectorAll('#map .start').length === n, req.aircraft.length, { timeout: 10_000 });
}

// The SVG path's points as [x, y] pixel pairs.
const pathPoints = (d) => [...d.matchAll(/[ML]([-\d.]+),([-\d.]+)/g)].map((m) => [+m[1], +m[2]]);

test('draws the wind, routes, a locked and a climbing aircraft from the request', { timeout: 30_000 }, async () => {
  const { context, page, pageErrors } = await newPage();
  try {
    await page.goto(`${baseUrl}/`);
    const req = JSON.parse(await fs.readFile(path.join(EXAMPLES_DIR, 'wind-climb-locked.json'), 'utf8'));
    await fillRequest(page, req);

    // One arrow per wind layer, the highest first, pointing where the air goes.
    const winds = await page.$$eval('#map .wind .wind-arrow', (els) => els.map((e) => ({
      from: +e.getAttribute('data-from'), kt: +e.getAttribute('data-speed'), text: e.querySelector('text').textContent,
      rotate: e.querySelector('g').getAttribute('transform'),
    })));
    assert.deepEqual(winds.map((w) => [w.from, w.kt]), [[290, 85], [270, 45]]);
    assert.equal(winds[0].text, 'FL340+ 290°/85 kt');
    assert.match(winds[0].rotate, /rotate\(110\)$/);

    // Route points with their names, the named exit, the path flown through them.
    assert.deepEqual(await page.$$eval('#map .route-point', (els) => els.map((e) => `${e.getAttribute('data-callsign')}:${e.querySelector('.fix-name').textContent}`)).then((l) => l.sort()),
      ['AFR123:TOP', 'BAW456:RESIA']);
    assert.ok((await page.$$eval('#map .fix-name', (els) => els.map((e) => e.textContent))).includes('BIRGI'));
    const afrPath = await page.getAttribute('#map path.nominal[data-callsign="AFR123"]', 'd');
    assert.equal(pathPoints(afrPath).length, 3, 'start, TOP, BIRGI');
    // The reported track, not toward the route point.
    assert.equal(await page.$$eval('#map .track-vector[data-callsign="AFR123"]', (els) => els.length), 1);

    // The locked aircraft is grey, and says so.
    const fill = await page.$eval('#map .start.locked[data-callsign="DLH9Y"]', (e) => getComputedStyle(e).fill);
    assert.equal(fill, LOCKED_RGB);
    assert.match(await page.textContent('#map text.callsign.locked'), /^DLH9Y FL350 LOCKED$/);
    assert.equal(await page.$$eval('#map .start.locked', (els) => els.length), 1);

    // The profile strip: the climber goes up from FL320 to FL370, the others are level.
    assert.match(await page.textContent('#map text.callsign[data-callsign="EZY12K"]'), /^EZY12K FL320↑FL370$/);
    const climb = await page.$eval('#profile path.profile-line[data-callsign="EZY12K"]', (e) => [e.getAttribute('data-vertical'), e.getAttribute('d')]);
    assert.equal(climb[0], 'climb');
    const pts = pathPoints(climb[1]);
    assert.ok(pts[0][1] > pts[pts.length - 1][1] + 20, `climbs on screen: ${climb[1]}`);
    const levels = await page.$$eval('#profile path.profile-line', (els) => els.filter((e) => e.getAttribute('data-vertical') === 'level').map((e) => e.getAttribute('data-callsign')));
    assert.deepEqual(levels.sort(), ['AFR123', 'BAW456', 'DLH9Y']);
    assert.equal(await page.$eval('#profile path.profile-line.locked', (e) => e.getAttribute('data-callsign')), 'DLH9Y');
    assert.deepEqual(pageErrors.map(String), []);
  } finally {
    await context.close();
  }
});

// A best-effort advisory as the service streams it (issue 11's wire: breakpoints with
// alt_ft, a direct order to a named route point, `separated: false` with the losses).
function bestEffortStream() {
  const bp = (t_s, x_nm, y_nm, speed_kt, heading_deg, alt_ft, vertical_rate_fpm = 0) =>
    ({ t_s, x_nm, y_nm, speed_kt, heading_deg, alt_ft, vertical_rate_fpm, ground_speed_kt: speed_kt, track_deg: heading_deg });
  const ac = (callsign, trajectory, orders = []) => ({
    callsign, fuel_kg: 900, extra_fuel_kg: 12.5, orders, trajectory,
    performance_model: { source: 'type', model: 'A320' },
  });
  const advisory = {
    seq: 1, elapsed_ms: 40, solver: 'exact', proven_optimal: false,
    discretisation: { segments: 4, max_orders: 2, granularity: 2 },
    total_fuel_kg: 3600, extra_fuel_kg: 12.5, min_separation_nm: 3.2,
    separated: false,
    losses: [{ pair: ['AFR123', 'DLH9Y'], from_s: 120, to_s: 180, min_separation_nm: 3.2 }],
    aircraft: [
      ac('AFR123', [bp(0, -45, -5, 450, 75, 35000), bp(60, -38, -3, 450, 60, 35000), bp(240, -10, 0, 450, 80, 35000), bp(600, 50, 5, 450, 85, 35000)],
        [{ t_s: 60, kind: 'heading', text: 'AFR123 TURN LEFT HEADING 060' },
          { t_s: 240, kind: 'direct', waypoint: 'TOP', text: 'AFR123 PROCEED DIRECT TOP' }]),
      ac('BAW456', [bp(0, 2, -45, 440, 357, 35000), bp(700, 0, 45, 440, 0, 35000)]),
      ac('EZY12K', [bp(0, 35, -35, 430, 315, 32000, 1200), bp(250, 15, -15, 430, 315, 37000), bp(800, -45, 40, 430, 315, 37000)]),
      ac('DLH9Y', [bp(0, 45, 12, 420, 270, 35000), bp(800, -50, 12, 420, 270, 35000)]),
    ],
  };
  const done = { reason: 'deadline', advisories: 1, elapsed_ms: 200 };
  return `event: advisory\nid: 1\ndata: ${JSON.stringify(advisory)}\n\nevent: done\ndata: ${JSON.stringify(done)}\n\n`;
}

test('shows a best-effort advisory in the warning colour with its losses (recorded stream)', { timeout: 30_000 }, async () => {
  const { context, page, pageErrors } = await newPage();
  try {
    // The core's best-effort solving is issue 11's: this advisory is a recorded one, fed
    // to the page in place of the server's answer, so that the display is checked alone.
    await page.route('**/v1/conflicts', (route) => route.fulfill({
      status: 200, headers: { 'Content-Type': 'text/event-stream' }, body: bestEffortStream(),
    }));
    await page.goto(`${baseUrl}/`);
    await fillRequest(page, JSON.parse(await fs.readFile(path.join(EXAMPLES_DIR, 'wind-climb-locked.json'), 'utf8')));
    await page.click('#resolve');
    await page.waitForSelector('#status[data-state="done"]', { timeout: 10_000 });

    assert.match((await page.textContent('#status')).trim(), /^Done: deadline — 1 advisory \(best effort: NOT separated\)$/);
    assert.equal(await page.$eval('#status', (e) => getComputedStyle(e).color), BEST_EFFORT_RGB);
    assert.match(await page.textContent('#separated'), /^NO — best effort/);
    assert.equal(await page.$eval('#separated', (e) => getComputedStyle(e).color), BEST_EFFORT_RGB);
    assert.equal(await page.isVisible('#losses'), true);
    assert.deepEqual(await page.$$eval('#losses li', (els) => els.map((e) => e.textContent.trim())),
      ['AFR123/DLH9Y T+02:00–T+03:00 min 3.20 NM']);
    assert.equal(await page.$$eval('#map .best-effort-banner', (els) => els.length), 1);
    assert.equal(await page.$$eval('#map path.trajectory.best-effort', (els) => els.length), 4);
    assert.equal(await page.$$eval('#profile .loss-band', (els) => els.length), 1);

    // The direct order names its route point, which the map marks.
    assert.equal(await page.textContent('#orders li[data-kind="direct"][data-waypoint="TOP"] .order-text'), 'AFR123 PROCEED DIRECT TOP');
    assert.equal(await page.$$eval('#map .route-point.direct-target[data-name="TOP"]', (els) => els.length), 1);
    // The locked aircraft: grey trajectory, no orders, says so.
    assert.match(await page.textContent('#orders .ac-orders.locked[data-callsign="DLH9Y"]'), /Locked \(not manoeuvrable\)/);
    assert.equal(await page.$eval('#map path.trajectory.locked', (e) => e.getAttribute('stroke')), '#8d99a6');
    // The profile follows the breakpoints' alt_ft: EZY12K levels at FL370 at 250 s.
    assert.equal(await page.getAttribute('#profile path.profile-line[data-callsign="EZY12K"]', 'data-vertical'), 'climb');
    await page.fill('#time', '125');
    await page.dispatchEvent('#time', 'input');
    assert.match(await page.textContent('#map .aircraft-now[data-callsign="EZY12K"] .now-label'), /FL345$/);
    await fs.mkdir(path.dirname(screenshotPath), { recursive: true });
    await page.screenshot({ path: path.join(path.dirname(screenshotPath), 'display-best-effort.png'), fullPage: true });
    assert.deepEqual(pageErrors.map(String), []);
  } finally {
    await context.close();
  }
});

// ------------------------------------------------------------- issue 13: level changes

const flOf = (ft) => `FL${String(Math.round(ft / 100)).padStart(3, '0')}`;

// The smallest distance, px, from (x, y) to the polyline through pts.
function distToPolyline(pts, x, y) {
  let best = Infinity;
  for (let k = 1; k < pts.length; k++) {
    const [ax, ay] = pts[k - 1];
    const [bx, by] = pts[k];
    const len2 = (bx - ax) ** 2 + (by - ay) ** 2;
    const f = len2 > 0 ? Math.min(1, Math.max(0, ((x - ax) * (bx - ax) + (y - ay) * (by - ay)) / len2)) : 0;
    best = Math.min(best, Math.hypot(ax + f * (bx - ax) - x, ay + f * (by - ay) - y));
  }
  return best;
}

const translateOf = (t) => t.match(/translate\(([-\d.]+),([-\d.]+)\)/).slice(1).map(Number);

// The head-on example: two aircraft at FL370 nose to nose. With `vertical_orders` (the
// default) and the default weights (fuel alone) its optimum is one aircraft's level change and the climb or
// descent back (tests/it/vertical.rs); which aircraft and level vary between runs, so the
// tests read them from the page. With `vertical_orders: false`, it is resolved by turns.
async function resolveHeadOn(page, vertical) {
  const req = JSON.parse(await fs.readFile(path.join(EXAMPLES_DIR, 'head-on.json'), 'utf8'));
  // The optimum, not the deadline, ends the solve: about a second on an idle machine.
  req.deadline_s = 20;
  req.vertical_orders = vertical;
  await page.goto(`${baseUrl}/`);
  await fillRequest(page, req);
  await page.click('#resolve');
  await page.waitForSelector('#status[data-state="done"]', { timeout: 60_000 });
  assert.equal(await page.isVisible('#error'), false, `unexpected error: ${await page.textContent('#error')}`);
  return req;
}

// The climb/descend entries of the order list.
const levelEntries = (page) => page.$$eval('#orders li[data-kind="climb"], #orders li[data-kind="descend"]', (els) => els.map((e) => ({
  cs: e.closest('.ac-orders').dataset.callsign,
  kind: e.dataset.kind,
  levelFt: +e.dataset.levelFt,
  time: e.querySelector('time').textContent,
  text: e.querySelector('.order-text').textContent,
  detail: e.querySelector('.order-level') ? e.querySelector('.order-level').textContent : null,
})));

const profileLines = (page) => page.$$eval('#profile path.profile-line', (els) => els.map((e) => ({
  cs: e.dataset.callsign, vertical: e.dataset.vertical, orders: +e.dataset.levelOrders, d: e.getAttribute('d'),
})));

const levelMarks = (page) => page.$$eval('#profile .level-order', (els) => els.map((e) => ({
  cs: e.dataset.callsign,
  kind: e.dataset.kind,
  levelFt: +e.dataset.levelFt,
  label: e.querySelector('.level-label').textContent,
  at: e.querySelector('.level-mark').getAttribute('transform'),
  targetY: +e.querySelector('.level-target').getAttribute('y1'),
})));

test('lists and draws the level change of a head-on resolved vertically (real stream)', { timeout: 90_000 }, async () => {
  const { context, page, pageErrors } = await newPage();
  try {
    const req = await resolveHeadOn(page, true);
    const status = (await page.textContent('#status')).trim();

    // The order list: the level orders, phrased, with their level and rate.
    const entries = await levelEntries(page);
    assert.ok(entries.length >= 1, `the best advisory holds a climb or descend order (${status})`);
    for (const o of entries) {
      const fl = flOf(o.levelFt);
      assert.match(o.text, new RegExp(`^${o.cs} ${o.kind === 'climb' ? 'CLIMB' : 'DESCEND'} TO ${fl}, AT \\d+00 FEET PER MINUTE OR GREATER$`));
      assert.match(o.time, /^T\+\d{2,}:\d{2}$/);
      assert.match(o.detail, new RegExp(`^${o.kind === 'climb' ? '↑' : '↓'} ${fl} at \\d+ ft/min$`));
    }

    // The profile strip: one marker per level order, labelled with its level, on the
    // aircraft's advised profile; the level above the marker for a climb, below for a
    // descent; the line marked as leaving its level, the requested one level beside it.
    const marks = await levelMarks(page);
    const byKey = (u, w) => String(u).localeCompare(String(w));
    assert.deepEqual(marks.map((m) => [m.cs, m.kind, m.levelFt, m.label]).sort(byKey),
      entries.map((o) => [o.cs, o.kind, o.levelFt, flOf(o.levelFt)]).sort(byKey));
    const lines = await profileLines(page);
    assert.deepEqual(lines.map((l) => l.cs).sort(), req.aircraft.map((a) => a.callsign).sort());
    const moved = [...new Set(entries.map((o) => o.cs))];
    for (const cs of moved) {
      const own = entries.filter((o) => o.cs === cs);
      const line = lines.find((l) => l.cs === cs);
      assert.equal(line.vertical, own[0].kind === 'climb' ? 'climb' : 'descent', `${cs} leaves its level`);
      assert.equal(line.orders, own.length);
      const pts = pathPoints(line.d);
      assert.ok(pts.some(([, y]) => Math.abs(y - pts[0][1]) > 10), `the profile leaves its level on screen: ${line.d}`);
      for (const m of marks.filter((x) => x.cs === cs)) {
        const [x, y] = translateOf(m.at);
        assert.ok(distToPolyline(pts, x, y) < 1.5, `${m.label} marker at ${x},${y} on ${line.d}`);
        assert.ok(m.kind === 'climb' ? m.targetY < y - 5 : m.targetY > y + 5, `${m.label} drawn ${m.kind === 'climb' ? 'above' : 'below'} the marker`);
      }
      const requested = pathPoints(await page.getAttribute(`#profile path.profile-requested[data-callsign="${cs}"]`, 'd'));
      assert.ok(requested.every(([, y]) => Math.abs(y - pts[0][1]) < 0.5), `${cs}'s requested profile level at its start level`);
    }
    assert.equal(await page.$$eval('#profile path.profile-requested', (els) => els.length), moved.length);
    for (const l of lines.filter((x) => !moved.includes(x.cs))) {
      assert.deepEqual([l.vertical, l.orders], ['level', 0], `${l.cs} keeps its level`);
    }

    // The closest approach in 3-D from the advised profiles: the service's figure (none
    // when no pair is ever vertically closer than the minimum).
    const minSep = (await page.$$eval('#summary dt', (els) => els.find((e) => e.textContent === 'Min separation').nextElementSibling.textContent)).match(/^([\d.]+) NM/);
    await page.waitForSelector('#closest-pair', { timeout: 10_000 });
    const closest = (await page.textContent('#closest-pair')).trim();
    if (minSep) {
      // The display's pair is the closest on the planned profiles; the service's minimum
      // counts the band of levels a level change may occupy as flown, which holds the
      // planned profile, so it is never larger (with the fuel tables both aircraft of the
      // head-on change level, and the bands meet where the planned profiles do not).
      const closestNm = +closest.match(/ ([\d.]+) NM at /)[1];
      assert.ok(closestNm >= +minSep[1] - 0.011, `closest pair "${closest}" against min separation ${minSep[1]} NM`);
    } else {
      assert.match(await page.textContent('#map .cpa-label'), /\(vertically separated\)$/);
    }
    assert.equal((await page.textContent('#separated')).trim(), 'yes');

    await fs.mkdir(path.dirname(screenshotPath), { recursive: true });
    await page.screenshot({ path: path.join(path.dirname(screenshotPath), 'display-level-change.png'), fullPage: true });
    assert.deepEqual(pageErrors.map(String), []);
  } finally {
    await context.close();
  }
});

test('shows no level change for a head-on resolved horizontally (real stream)', { timeout: 90_000 }, async () => {
  const { context, page, pageErrors } = await newPage();
  try {
    const req = await resolveHeadOn(page, false);
    assert.ok(await page.$$eval('#orders li[data-kind="turn"]', (els) => els.length) >= 1, 'resolved by turns');
    assert.deepEqual(await levelEntries(page), []);
    assert.deepEqual(await levelMarks(page), []);
    assert.equal(await page.$$eval('#profile path.profile-requested', (els) => els.length), 0);
    const lines = await profileLines(page);
    assert.deepEqual(lines.map((l) => [l.cs, l.vertical, l.orders]).sort(), req.aircraft.map((a) => [a.callsign, 'level', 0]).sort());
    assert.deepEqual(pageErrors.map(String), []);
  } finally {
    await context.close();
  }
});

// A head-on where BAW456 descends from FL370 to FL350 at 1,000 ft/min from T+300.4 s, fed
// to the page as a recorded stream: it leaves AFR123's band of levels 60 s later, at
// T+360.4 s, 9.9 NM along and 1 NM across from it (900 kt closing, nose to nose at
// T+400 s). That is the closest approach in 3-D: 9.95 NM, 1,000 ft apart; not the 1 NM
// of the crossing, 2,000 ft apart, that the requested (level) profiles would make a loss.
function levelChangeStream() {
  const bp = (t_s, x_nm, y_nm, heading_deg, alt_ft, vertical_rate_fpm = 0) =>
    ({ t_s, x_nm, y_nm, speed_kt: 450, heading_deg, alt_ft, vertical_rate_fpm, ground_speed_kt: 450, track_deg: heading_deg, buffer_nm: 0 });
  const ac = (callsign, trajectory, orders = []) => ({
    callsign, fuel_kg: 600, extra_fuel_kg: 0.4, orders, trajectory,
    performance_model: { source: 'type', model: 'A320' },
  });
  const order = (t_s, kind, level_ft, vertical_rate_fpm, text) => ({
    t_s, at: '2026-12-15T15:00:00.000Z', kind, turn_direction: null, turn_deg: null, heading_deg: null,
    speed_kt: null, speed_change_pct: null, waypoint: null, level_ft, vertical_rate_fpm, text,
  });
  const advisory = {
    seq: 1, elapsed_ms: 30, solver: 'exact', proven_optimal: true,
    discretisation: { segments: 4, max_orders: 2, granularity: 2 },
    total_fuel_kg: 1200, extra_fuel_kg: 0.4, min_separation_nm: 9.9504, separated: true, losses: [],
    aircraft: [
      ac('AFR123', [bp(0, -50, 0, 90, 37000), bp(800, 50, 0, 90, 37000)]),
      ac('BAW456', [bp(0, 50, 1, 270, 37000), bp(300.4, 12.45, 1, 270, 37000, -1000), bp(420.4, -2.55, 1, 270, 35000), bp(800, -50, 1, 270, 35000)],
        [order(300.4, 'descend', 35000, 1000, 'BAW456 DESCEND TO FL350')]),
    ],
  };
  const done = { reason: 'exhausted', advisories: 1, elapsed_ms: 40 };
  return `event: advisory\nid: 1\ndata: ${JSON.stringify(advisory)}\n\nevent: done\ndata: ${JSON.stringify(done)}\n\n`;
}

test('finds the closest approach where a level change leaves the other level (recorded stream)', { timeout: 30_000 }, async () => {
  const { context, page, pageErrors } = await newPage();
  try {
    await page.route('**/v1/conflicts', (route) => route.fulfill({
      status: 200, headers: { 'Content-Type': 'text/event-stream' }, body: levelChangeStream(),
    }));
    await page.goto(`${baseUrl}/`);
    const ac = (callsign, x_nm, y_nm, exit_x_nm) => ({
      callsign, type: 'A320', position: { x_nm, y_nm }, altitude_ft: 37000, speed_kt: 450, exit: { x_nm: exit_x_nm, y_nm },
    });
    await fillRequest(page, { aircraft: [ac('AFR123', -50, 0, 50), ac('BAW456', 50, 1, -50)], vertical_orders: true });
    await page.click('#resolve');
    await page.waitForSelector('#status[data-state="done"]', { timeout: 10_000 });

    assert.equal((await page.textContent('#map .cpa-label')).trim(), 'AFR123/BAW456 9.95 NM at T+06:00, 1000 ft apart');
    await page.waitForSelector('#closest-pair', { timeout: 10_000 });
    assert.equal((await page.textContent('#closest-pair')).trim(), 'AFR123/BAW456 9.95 NM at T+06:00, 1000 ft apart');
    assert.equal(await page.$$eval('#map .protected.lost', (els) => els.length), 0);
    assert.deepEqual((await levelMarks(page)).map((m) => [m.cs, m.kind, m.levelFt, m.label]), [['BAW456', 'descend', 35000, 'FL350']]);
    assert.equal((await levelEntries(page))[0].detail, '↓ FL350 at 1000 ft/min');
    assert.deepEqual(pageErrors.map(String), []);
  } finally {
    await context.close();
  }
});

// The examples of issue 11 use its new request fields: they are served (and so resolved
// here from the real stream) once the service's wire parses them.
for (const name of ['wind-climb-locked', 'swiss-fl380']) {
  test(`resolves the ${name} example from a real stream`, { timeout: 60_000 }, async (t) => {
    const list = await (await fetch(`${baseUrl}/v1/examples`)).json();
    if (!list.some((e) => e.name === name)) {
      t.skip(`${name} is not served by this build yet (issue 11's wire)`);
      return;
    }
    const { context, page, pageErrors } = await newPage();
    try {
      await page.goto(`${baseUrl}/`);
      await page.waitForSelector(`#example option[value="${name}"]`, { state: 'attached', timeout: 10_000 });
      await page.selectOption('#example', name);
      await page.waitForSelector('#map .start', { state: 'attached', timeout: 10_000 });
      const req = JSON.parse(await page.inputValue('#request'));
      req.deadline_s = 3;
      await fillRequest(page, req);
      await page.click('#resolve');
      await page.waitForSelector('#status[data-state="done"]', { timeout: 20_000 });
      assert.equal(await page.isVisible('#error'), false, `unexpected error: ${await page.textContent('#error')}`);
      const drawn = await page.$$eval('#map path.trajectory', (els) => els.map((e) => e.getAttribute('data-callsign')));
      assert.deepEqual([...new Set(drawn)].sort(), req.aircraft.map((a) => a.callsign).sort());
      const separated = (await page.textContent('#separated')).trim();
      assert.equal(await page.isVisible('#losses'), separated !== 'yes', `#separated says ${separated}`);
      if (name === 'wind-climb-locked') {
        assert.equal(await page.$$eval('#map .wind .wind-arrow', (els) => els.length), 2);
        assert.equal(await page.getAttribute('#profile path.profile-line[data-callsign="EZY12K"]', 'data-vertical'), 'climb');
        assert.match(await page.textContent('#orders .ac-orders.locked[data-callsign="DLH9Y"]'), /Locked/);
        for (const o of await page.$$eval('#orders li[data-kind="direct"]', (els) => els.map((e) => e.getAttribute('data-waypoint')))) {
          assert.ok(o, 'a direct order names its point');
        }
      }
      assert.deepEqual(pageErrors.map(String), []);
    } finally {
      await context.close();
    }
  });
}

// ------------------------------------------------------ the controller's choice (issue 24)

// The events of a recorded SSE body: [{event, data}] with the data parsed.
function parseSse(text) {
  const events = [];
  for (const block of text.split(/\r?\n\r?\n/)) {
    let event = 'message';
    const data = [];
    for (const line of block.split(/\r?\n/)) {
      if (line.startsWith('event:')) event = line.slice(6).trim();
      else if (line.startsWith('data:')) data.push(line.slice(5).replace(/^ /, ''));
    }
    if (data.length) events.push({ event, data: JSON.parse(data.join('\n')) });
  }
  return events;
}

// Every aircraft's orders as the display lists them: "T+mm:ss TEXT", in time order.
const orderLines = (adv) => adv.aircraft.flatMap((a) => a.orders.slice().sort((u, w) => u.t_s - w.t_s)
  .map((o) => `${o.text}`));
const planText = (adv) => JSON.stringify(adv.aircraft.map((a) => [a.callsign, a.orders.map((o) => [Math.round(o.t_s), o.text]).sort()]).sort());

async function shownOrders(page) {
  return page.$$eval('#orders li .order-text', (els) => els.map((e) => e.textContent.trim()));
}

test('lists the alternatives of a real solve, shows the plan picked and probes it', { timeout: 90_000 }, async () => {
  const { context, page, pageErrors } = await newPage();
  try {
    // The real server's stream, recorded on its way to the page (the page gets it whole at
    // the end, the test reads the same events).
    let recorded = null;
    await page.route('**/v1/conflicts', async (route) => {
      const resp = await route.fetch({ timeout: 60_000 });
      recorded = await resp.text();
      await route.fulfill({ response: resp, body: recorded });
    });
    await page.goto(`${baseUrl}/`);
    const req = JSON.parse(await fs.readFile(path.join(EXAMPLES_DIR, 'crossing.json'), 'utf8'));
    req.deadline_s = 3;
    req.vertical_orders = true;
    await fillRequest(page, req);
    await page.click('#resolve');
    await page.waitForSelector('#status[data-state="done"]', { timeout: 60_000 });
    assert.ok(recorded, 'the stream was recorded');

    const events = parseSse(recorded);
    const advisories = events.filter((e) => e.event === 'advisory').map((e) => e.data);
    const latest = new Map();
    for (const e of events) if (e.event === 'alternative') latest.set(e.data.label, e.data);
    const least = advisories[advisories.length - 1];
    assert.ok(least, 'the solve sent an advisory');
    assert.ok(latest.has('fewest-clearances'), `the solve sent a fewest-clearances alternative (labels: ${[...latest.keys()]})`);

    // One row per distinct plan, every label of the stream in one of them, each row's
    // counts and fuel those of its plan.
    const rows = await page.$$eval('#choice tr[data-labels]', (els) => els.map((e) => ({
      labels: e.dataset.labels.split(' '),
      orders: +e.dataset.orders,
      moved: +e.dataset.moved,
      extra: e.querySelector('[data-extra-kg]') ? +e.querySelector('[data-extra-kg]').dataset.extraKg : null,
      perAc: [...e.querySelectorAll('.per-ac')].map((s) => [s.dataset.callsign, +s.dataset.orders]),
    })));
    assert.deepEqual(rows.flatMap((r) => r.labels).sort(), ['least-fuel', ...latest.keys()].sort());
    assert.deepEqual(rows[0].labels[0], 'least-fuel');
    const planOf = (label) => (label === 'least-fuel' ? least : latest.get(label).advisory);
    for (const r of rows) {
      const adv = planOf(r.labels[0]);
      for (const label of r.labels) assert.equal(planText(planOf(label)), planText(adv), `${label} shares ${r.labels[0]}'s row`);
      assert.deepEqual(r.perAc, adv.aircraft.map((a) => [a.callsign, a.orders.length]));
      assert.equal(r.orders, adv.aircraft.reduce((s, a) => s + a.orders.length, 0));
      assert.equal(r.moved, adv.aircraft.filter((a) => a.orders.length).length);
      assert.ok(Math.abs(r.extra - (adv.total_fuel_kg - least.total_fuel_kg)) < 0.002, `${r.labels}: ${r.extra} kg`);
    }
    assert.equal(new Set(rows.map((r) => planText(planOf(r.labels[0])))).size, rows.length, 'no two rows show the same plan');

    // The least fuel is shown until another plan is picked; picking one shows its orders.
    assert.deepEqual(await shownOrders(page), orderLines(least));
    const other = rows.find((r) => r.labels[0] !== 'least-fuel');
    assert.ok(other, `some label differs from the least fuel (${rows.map((r) => r.labels.join('=')).join(', ')})`);
    const label = other.labels[0];
    const before = await page.$$eval('#map path.trajectory', (els) => els.map((e) => e.getAttribute('d')).join(' '));
    await page.check(`#choice input[name="pick"][value="${label}"]`);
    assert.deepEqual(await shownOrders(page), orderLines(latest.get(label).advisory));
    assert.notDeepEqual(orderLines(latest.get(label).advisory), orderLines(least));
    assert.equal(await page.getAttribute(`#choice tr[data-labels~="${label}"]`, 'data-picked'), 'true');
    assert.equal((await page.textContent('#summary-title')).trim(), 'Picked plan');
    const after = await page.$$eval('#map path.trajectory', (els) => els.map((e) => e.getAttribute('d')).join(' '));
    assert.notEqual(after, before, 'the map draws the picked plan');

    // The probe's trial is the picked plan's orders; flown as given it is separated.
    const trial = JSON.parse(await page.inputValue('#probe-orders'));
    const moved = latest.get(label).advisory.aircraft.filter((a) => a.orders.length);
    assert.deepEqual(trial.map((t) => [t.callsign, t.orders.length]), moved.map((a) => [a.callsign, a.orders.length]));
    await page.click('#probe');
    await page.waitForSelector('#probe-result[data-state="answered"]', { timeout: 15_000 });
    assert.equal(await page.getAttribute('#probe-result', 'data-separated'), 'true',
      `the picked plan probed: ${await page.textContent('#probe-result')}`);
    assert.equal((await page.textContent('#probe-separated')).trim(), 'yes');

    // Back to the least fuel.
    await page.check('#choice input[name="pick"][value="least-fuel"]');
    assert.deepEqual(await shownOrders(page), orderLines(least));
    assert.equal((await page.textContent('#summary-title')).trim(), 'Best advisory');
    await page.screenshot({ path: path.join(repoRoot, 'artifacts', 'display-choice.png'), fullPage: true });
    assert.deepEqual(pageErrors.map(String), []);
  } finally {
    await context.close();
  }
});

// Two A320s head-on at FL350, 100 NM apart at 450 kt in still air: they close at 900 kt,
// so with both on their direct flights they are within 5 NM from (100 - 5) / 900 h = 380 s
// to (100 + 5) / 900 h = 420 s, and meet at 400 s.
const HEAD_ON = {
  separation_nm: 5.0, vertical_separation_ft: 1000, deadline_s: 3,
  aircraft: [
    { callsign: 'EAST1', type: 'A320', position: { x_nm: -50.0, y_nm: 0.0 }, altitude_ft: 35000, speed_kt: 450, exit: { x_nm: 50.0, y_nm: 0.0 } },
    { callsign: 'WEST2', type: 'A320', position: { x_nm: 50.0, y_nm: 0.0 }, altitude_ft: 35000, speed_kt: 450, exit: { x_nm: -50.0, y_nm: 0.0 } },
  ],
};

test('probes a hand-built loss and shows it with its pair and times', { timeout: 30_000 }, async () => {
  const { context, page, pageErrors } = await newPage();
  try {
    // The token typed in goes with the probe (the server here asks for none).
    const auth = [];
    await page.route('**/v1/probe', (route) => {
      auth.push(route.request().headers().authorization);
      return route.continue();
    });
    await page.goto(`${baseUrl}/`);
    await page.fill('#token', 'probe-token-1');
    await fillRequest(page, HEAD_ON);
    // EAST1 told to fly direct to its exit, which it already does: the loss stays. The
    // order is added with the form: the trial's JSON gets it.
    await page.selectOption('#probe-callsign', 'EAST1');
    await page.fill('#probe-t', '30');
    await page.selectOption('#probe-kind', 'direct');
    await page.click('#probe-add');
    assert.deepEqual(JSON.parse(await page.inputValue('#probe-orders')), [{ callsign: 'EAST1', orders: [{ t_s: 30, kind: 'direct' }] }]);
    // A turn without its side is refused by the form, not sent.
    await page.selectOption('#probe-kind', 'turn');
    await page.fill('#probe-value', '20');
    await page.click('#probe-add');
    assert.match(await page.textContent('#probe-hint'), /L or R/);
    await page.check('#probe-complete');
    await page.click('#probe');
    await page.waitForSelector('#probe-result[data-state="answered"]', { timeout: 15_000 });
    assert.deepEqual(auth, ['Bearer probe-token-1']);
    assert.equal(await page.getAttribute('#probe-result', 'data-separated'), 'false');
    assert.equal((await page.textContent('#probe-separated')).trim(), 'NO — 1 loss');
    const losses = await page.$$eval('#probe-result .probe-losses li', (els) => els.map((e) => ({
      pair: e.dataset.pair, from: +e.dataset.fromS, to: +e.dataset.toS, text: e.textContent.trim(),
    })));
    assert.equal(losses.length, 1);
    assert.equal(losses[0].pair, 'EAST1/WEST2');
    assert.ok(Math.abs(losses[0].from - 380) < 0.01, `from ${losses[0].from} s`);
    assert.ok(Math.abs(losses[0].to - 420) < 0.01, `to ${losses[0].to} s`);
    assert.equal(losses[0].text, 'EAST1/WEST2 T+06:20–T+07:00 min 0.00 NM');
    // The completion moves WEST2 around EAST1's trial, for some fuel.
    assert.equal(await page.getAttribute('#probe-result .probe-completion', 'data-found'), 'true');
    assert.match(await page.textContent('#probe-result .probe-completion [data-callsign="WEST2"]'), /^WEST2: T\+\d{2}:\d{2} WEST2 /);
    // The trial's picture on the map: a best effort, its loss listed as the advisory's are.
    await page.click('#probe-result button[data-show="flown"]');
    assert.equal((await page.textContent('#summary-title')).trim(), 'Probed plan');
    assert.match(await page.textContent('#separated'), /^NO/);
    assert.deepEqual(await page.$$eval('#losses li', (els) => els.map((e) => e.textContent.trim())), ['EAST1/WEST2 T+06:20–T+07:00 min 0.00 NM']);
    assert.equal(await page.$$eval('#map .best-effort-banner', (els) => els.length), 1);
    // The completion's: separated, WEST2 moved.
    await page.click('#probe-result button[data-show="completion"]');
    assert.equal((await page.textContent('#separated')).trim(), 'yes');
    assert.ok((await page.$$eval('#orders section[data-callsign="WEST2"] li', (els) => els.length)) >= 1);
    assert.deepEqual(pageErrors.map(String), []);
  } finally {
    await context.close();
  }
});

test('shows the field of a refused probe (422)', { timeout: 30_000 }, async () => {
  const { context, page, pageErrors } = await newPage();
  try {
    await page.goto(`${baseUrl}/`);
    await fillRequest(page, HEAD_ON);
    const cases = [
      [[{ callsign: 'NOPE9', orders: [{ t_s: 30, kind: 'direct' }] }], '/orders/0/callsign', /NOPE9/],
      [[{ callsign: 'WEST2', orders: [{ t_s: -5, kind: 'direct' }] }], '/orders/0/orders/0/t_s', /past/],
    ];
    for (const [orders, pointer, reason] of cases) {
      await page.fill('#probe-orders', JSON.stringify(orders));
      await page.click('#probe');
      await page.waitForSelector('#probe-result[data-state="error"]', { timeout: 15_000 });
      assert.match(await page.textContent('#probe-result .probe-error strong'), /^HTTP 422/);
      const errors = await page.$$eval('#probe-result .problem-errors li', (els) => els.map((e) => [e.querySelector('code').textContent, e.textContent]));
      assert.deepEqual(errors.map(([p]) => p), [pointer]);
      assert.match(errors[0][1], reason);
    }
    assert.equal(await page.isVisible('#error'), false, 'a refused probe is shown in the probe, not as the request error');
    assert.deepEqual(pageErrors.map(String), []);
  } finally {
    await context.close();
  }
});
