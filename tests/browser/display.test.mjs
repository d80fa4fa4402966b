// Browser test of the controller display served by the real server binary.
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
