// Browser test of the viewer: starts `uru3 serve` on a free loopback port, drives the page in
// Debian's Chromium with playwright-core, and checks what the page shows against `uru3 eval`
// run as a separate process at the same pose. Saves a screenshot.
//
//   node viewer/tests/browser.mjs --uru3 target/release/uru3 --design examples/optimum.toml \
//        --screenshot docs/viewer.png
//
// Chromium: /usr/bin/chromium, or $URU3_CHROMIUM. Exit status 0 when every check passed.
import { chromium } from 'playwright-core';
import { execFileSync, spawn } from 'node:child_process';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import assert from 'node:assert/strict';

function option(name) {
  const i = process.argv.indexOf(`--${name}`);
  if (i < 0 || i + 1 >= process.argv.length) {
    console.error(`usage: node browser.mjs --uru3 BIN --design FILE --screenshot PNG (missing --${name})`);
    process.exit(2);
  }
  return process.argv[i + 1];
}

const uru3 = option('uru3');
const designFile = option('design');
const screenshot = option('screenshot');
const executablePath = process.env.URU3_CHROMIUM || '/usr/bin/chromium';
// Without these flags Chromium tries the (closed) network at start.
const CHROMIUM_ARGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync'];

let passed = 0;
function ok(name) {
  passed += 1;
  console.log(`ok ${passed} - ${name}`);
}

// `uru3 eval --json` at the pose, from the exact decimal strings the page shows.
function cliEval(pose) {
  const out = execFileSync(uru3, ['eval', '--design', designFile, '--pose', `${pose.xi_z},${pose.xi_x},${pose.phi}`, '--json']);
  return JSON.parse(out.toString());
}

function startServer() {
  return new Promise((resolve, reject) => {
    const child = spawn(uru3, ['serve', '--design', designFile, '--port', '0'], { stdio: ['ignore', 'pipe', 'inherit'] });
    let text = '';
    const timer = setTimeout(() => reject(new Error(`uru3 serve printed no address in 20 s: '${text}'`)), 20000);
    child.on('exit', (code) => reject(new Error(`uru3 serve exited with status ${code}: '${text}'`)));
    child.stdout.on('data', (d) => {
      text += d.toString();
      const m = text.match(/listening on (http:\/\/127\.0\.0\.1:\d+\/)/);
      if (m) {
        clearTimeout(timer);
        resolve({ child, url: m[1] });
      }
    });
  });
}

// Wait until the page has applied the answer to the last change.
async function settle(page) {
  await page.waitForSelector('body[data-state="idle"]');
}

async function shown(page) {
  return page.evaluate(() => {
    const $ = (id) => document.getElementById(id);
    const idx = $('index');
    return {
      status: $('status').dataset.status,
      statusText: $('status').textContent,
      index: idx.textContent,
      indexValue: idx.dataset.value,
      pose: { xi_z: idx.dataset.xiZ, xi_x: idx.dataset.xiX, phi: idx.dataset.phi },
      detQ: $('det-q').textContent,
      detM: $('det-m').textContent,
      sources: [1, 2, 3, 4].map((k) => $(`e${k}`).textContent),
      sliders: { xi_x: $('xi-x').value, xi_z: $('xi-z').value, phi: $('phi').value },
      follow: $('follow').checked,
    };
  });
}

// The read-outs equal `uru3 eval`'s numbers at the displayed pose, rounded the same way
// (6 significant digits), and the index's full value is the same double.
function assertMatchesCli(s, what) {
  const ev = cliEval(s.pose);
  assert.equal(s.status, ev.status, `${what}: status`);
  if (ev.status === 'ok') {
    assert.equal(s.index, ev.error_index.toPrecision(6), `${what}: displayed index`);
    assert.equal(s.indexValue, String(ev.error_index), `${what}: index value`);
    assert.equal(s.detQ, ev.det_q.toPrecision(6), `${what}: det Q`);
    assert.equal(s.detM, ev.det_m.toPrecision(6), `${what}: det M`);
    assert.deepEqual(s.sources, ev.per_source.map((x) => x.toPrecision(6)), `${what}: per-source indices`);
  } else {
    assert.equal(s.index, '—', `${what}: no index shown`);
    assert.ok(s.statusText.includes(ev.reason), `${what}: status '${s.statusText}' should carry '${ev.reason}'`);
  }
  return ev;
}

// A digest of the 3-D canvas and how many of its pixels differ from the background.
async function canvasPicture(page) {
  return page.evaluate(() => {
    const gl = document.querySelector('#view3d canvas');
    if (!gl) return null;
    const c = document.createElement('canvas');
    c.width = gl.width;
    c.height = gl.height;
    const ctx = c.getContext('2d');
    ctx.drawImage(gl, 0, 0);
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    let drawn = 0;
    let hash = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (Math.abs(d[i] - 0xe4) + Math.abs(d[i + 1] - 0xe8) + Math.abs(d[i + 2] - 0xee) > 40) drawn += 1;
      hash = (hash * 31 + d[i] + 7 * d[i + 1] + 13 * d[i + 2]) >>> 0;
    }
    return { drawn: drawn / (d.length / 4), hash };
  });
}

// Set sliders as a user's drag would end: value, then the input event the page listens to.
async function setSliders(page, values) {
  await page.evaluate((v) => {
    for (const [id, x] of Object.entries(v)) {
      const el = document.getElementById(id);
      el.value = String(x);
      el.dispatchEvent(new Event('input', { bubbles: true }));
    }
  }, values);
}

async function clickSlider(page, id, fraction) {
  const box = await page.locator(`#${id}`).boundingBox();
  await page.mouse.click(box.x + fraction * box.width, box.y + box.height / 2);
}

async function main() {
  const { child, url } = await startServer();
  const profile = mkdtempSync(join(tmpdir(), 'uru3-chromium-'));
  let context = null;
  try {
    context = await chromium.launchPersistentContext(profile, {
      executablePath, headless: true, args: CHROMIUM_ARGS, viewport: { width: 1400, height: 1040 },
    });
    const page = context.pages()[0] || (await context.newPage());
    page.setDefaultTimeout(20000);
    const errors = [];
    page.on('pageerror', (e) => errors.push(e.message));
    page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
    // Offline: every request the page makes goes to the server under test.
    const foreign = [];
    page.on('request', (r) => { if (!r.url().startsWith(url) && !r.url().startsWith('data:')) foreign.push(r.url()); });

    await page.goto(url);
    await page.waitForSelector('body[data-grid="ready"]');
    await settle(page);
    let s = await shown(page);
    assertMatchesCli(s, 'first pose');
    const pic0 = await canvasPicture(page);
    assert.ok(pic0 && pic0.drawn > 0.01, `the 3-D view draws the mechanism (${pic0 && pic0.drawn} of the canvas)`);
    assert.ok(await page.locator('#webgl-msg').isHidden(), 'WebGL started');
    ok(`page loads, WebGL draws ${(pic0.drawn * 100).toFixed(1)} % of the canvas, index ${s.index} equals uru3 eval's`);

    // Move the inclination slider with the mouse.
    const before = s.sliders.xi_x;
    await clickSlider(page, 'xi-x', 0.6);
    await settle(page);
    s = await shown(page);
    assert.notEqual(s.sliders.xi_x, before, 'the xi_x slider moved');
    assert.equal(s.pose.xi_x, String(parseFloat(s.sliders.xi_x)), 'the pose evaluated is the slider\'s');
    assertMatchesCli(s, 'after xi_x slider');
    const pic1 = await canvasPicture(page);
    assert.notEqual(pic1.hash, pic0.hash, 'the 3-D view changed with the pose');
    ok(`xi_x slider to ${s.sliders.xi_x}: index ${s.index}, det Q ${s.detQ}, det M ${s.detM} equal uru3 eval's; the 3-D view redrew`);

    // Tilt direction by keyboard.
    await page.locator('#xi-z').focus();
    for (let k = 0; k < 3; k++) await page.keyboard.press('PageUp');
    await settle(page);
    s = await shown(page);
    assert.ok(parseFloat(s.sliders.xi_z) > 1.0, `PageUp moved xi_z (${s.sliders.xi_z})`);
    assert.equal(s.pose.xi_z, String(parseFloat(s.sliders.xi_z)));
    assertMatchesCli(s, 'after xi_z keys');
    ok(`xi_z by keyboard to ${s.sliders.xi_z}, field phi ${s.pose.phi}: index ${s.index} equals uru3 eval's`);

    // Redundant angle by hand: leaving the field.
    await page.locator('#follow').uncheck();
    await clickSlider(page, 'phi', 0.3);
    await settle(page);
    s = await shown(page);
    assert.equal(s.follow, false);
    assert.equal(s.pose.phi, String(parseFloat(s.sliders.phi)), 'phi from its slider');
    assertMatchesCli(s, 'after phi slider');
    ok(`phi slider to ${s.sliders.phi}: read-outs equal uru3 eval's`);

    // A click on the heat map, half-way out at 45 degrees.
    const xiMax = await page.evaluate(() => fetch('/api/design').then((r) => r.json()).then((d) => d.xi_x_max));
    const heat = await page.locator('#heatmap').boundingBox();
    const R = 140;
    await page.mouse.click(heat.x + heat.width / 2 + 0.5 * R * Math.SQRT1_2, heat.y + heat.height / 2 - 0.5 * R * Math.SQRT1_2);
    await settle(page);
    s = await shown(page);
    assert.equal(s.follow, true, 'a heat-map click follows the field');
    assert.ok(Math.abs(parseFloat(s.sliders.xi_x) - 0.5 * xiMax) < 0.01, `xi_x slider at half the workspace (${s.sliders.xi_x})`);
    assert.ok(Math.abs(parseFloat(s.sliders.xi_z) - Math.PI / 4) < 0.02, `xi_z slider at pi/4 (${s.sliders.xi_z})`);
    assert.equal(s.pose.xi_x, String(parseFloat(s.sliders.xi_x)));
    assertMatchesCli(s, 'after heat-map click');
    ok(`heat-map click moved the sliders to xi_x ${s.sliders.xi_x}, xi_z ${s.sliders.xi_z}: index ${s.index} equals uru3 eval's`);

    // An unreachable pose: uru3 eval says which limb; the page must say the same, and live on.
    const far = { xi_z: '0', xi_x: '1.5', phi: '2.1' };
    const farCli = cliEval(far);
    assert.equal(farCli.status, 'unreachable', 'the chosen pose is unreachable for this design');
    await page.locator('#follow').uncheck();
    await setSliders(page, { 'xi-z': far.xi_z, 'xi-x': far.xi_x, phi: far.phi });
    await settle(page);
    s = await shown(page);
    assert.deepEqual(s.pose, far);
    assert.equal(s.status, 'unreachable');
    assert.match(s.statusText, /limb [123] cannot reach/);
    assertMatchesCli(s, 'unreachable pose');
    const pic2 = await canvasPicture(page);
    assert.ok(pic2.drawn > 0.01, 'the 3-D view still draws');
    ok(`unreachable pose shown as '${s.statusText}'`);

    // A singular pose: the vertical with zero torsion (det Q = 0, SPEC §2).
    await setSliders(page, { 'xi-z': 0, 'xi-x': 0, phi: 0 });
    await settle(page);
    s = await shown(page);
    assert.equal(s.status, 'singular');
    assertMatchesCli(s, 'singular pose');
    ok(`singular pose shown as '${s.statusText}'`);

    // Back into the workspace for the picture.
    await page.mouse.click(heat.x + heat.width / 2 + 0.8 * R * Math.cos(0.5), heat.y + heat.height / 2 - 0.8 * R * Math.sin(0.5));
    await settle(page);
    s = await shown(page);
    assertMatchesCli(s, 'screenshot pose');
    assert.deepEqual(errors, [], 'no script or console errors');
    assert.deepEqual(foreign, [], 'no request leaves the server under test');
    ok('no script or console errors, no request to any other address');
    await page.screenshot({ path: screenshot });
    ok(`screenshot saved to ${screenshot}`);
  } finally {
    if (context) await context.close();
    child.kill();
    rmSync(profile, { recursive: true, force: true });
  }
}

const guard = setTimeout(() => {
  console.error('browser test: timed out after 180 s');
  process.exit(1);
}, 180000);
try {
  await main();
  clearTimeout(guard);
  console.log(`browser: ${passed} passed, 0 failed`);
} catch (e) {
  clearTimeout(guard);
  console.error(`not ok ${passed + 1} - ${e.message}`);
  console.log(`browser: ${passed} passed, 1 failed`);
  process.exit(1);
}
