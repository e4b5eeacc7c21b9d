// Browser test of the viewer: starts `uru3 serve` on a free loopback port, drives the page in
// Debian's Chromium with playwright-core, and checks what the page shows against `uru3 eval`
// run as a separate process at the same pose. Saves a screenshot. With --hardware-design (a
// design with `[hardware]`), also checks on a second server that the bodies are drawn at their
// hardware sizes and exactly those `uru3 eval` finds breaking a limit are red (and, for a pose
// that does not assemble, on the first design's mechanism with that `[hardware]`), and saves
// a broken pose as SCREENSHOT with `-hardware` before `.png`.
//
//   node viewer/tests/browser.mjs --uru3 target/release/uru3 --design examples/optimum.toml \
//        --screenshot docs/viewer.png [--hardware-design examples/hardware.toml]
//
// Chromium: /usr/bin/chromium, or $URU3_CHROMIUM. Exit status 0 when every check passed.
import { chromium } from 'playwright-core';
import { execFileSync, spawn } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import assert from 'node:assert/strict';

function option(name, optional = false) {
  const i = process.argv.indexOf(`--${name}`);
  if (i < 0 && optional) return null;
  if (i < 0 || i + 1 >= process.argv.length) {
    console.error(`usage: node browser.mjs --uru3 BIN --design FILE --screenshot PNG [--hardware-design FILE] (missing --${name})`);
    process.exit(2);
  }
  return process.argv[i + 1];
}

const uru3 = option('uru3');
const designFile = option('design');
const screenshot = option('screenshot');
const hardwareFile = option('hardware-design', true);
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
function cliEval(pose, file = designFile) {
  const out = execFileSync(uru3, ['eval', '--design', file, '--pose', `${pose.xi_z},${pose.xi_x},${pose.phi}`, '--json']);
  return JSON.parse(out.toString());
}

function startServer(file = designFile) {
  return new Promise((resolve, reject) => {
    const child = spawn(uru3, ['serve', '--design', file, '--port', '0'], { stdio: ['ignore', 'pipe', 'inherit'] });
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

// Load the page from `url` and wait for its first answers; collects its script and console
// errors and every request that leaves the server under test (the page must work offline).
async function openPage(page, url) {
  page.setDefaultTimeout(20000);
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  const foreign = [];
  page.on('request', (r) => { if (!r.url().startsWith(url) && !r.url().startsWith('data:')) foreign.push(r.url()); });
  await page.goto(url);
  await page.waitForSelector('body[data-grid="ready"]');
  await settle(page);
  return { errors, foreign };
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
function assertMatchesCli(s, what, file = designFile) {
  const ev = cliEval(s.pose, file);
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

// A digest of the 3-D canvas, the share of its pixels that differ from the background and the
// share that is red (with `[hardware]` only bodies breaking a limit are drawn that red, and
// the dotted line of a limb that cannot close).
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
    let red = 0;
    let hash = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (Math.abs(d[i] - 0xe4) + Math.abs(d[i + 1] - 0xe8) + Math.abs(d[i + 2] - 0xee) > 40) drawn += 1;
      if (d[i] > 150 && d[i + 1] < 90 && d[i + 2] < 90) red += 1;
      hash = (hash * 31 + d[i] + 7 * d[i + 1] + 13 * d[i + 2]) >>> 0;
    }
    const n = d.length / 4;
    return { drawn: drawn / n, red: red / n, hash };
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
    const { errors, foreign } = await openPage(page, url);
    let s = await shown(page);
    assertMatchesCli(s, 'first pose');
    const pic0 = await canvasPicture(page);
    assert.ok(pic0 && pic0.drawn > 0.01, `the 3-D view draws the mechanism (${pic0 && pic0.drawn} of the canvas)`);
    assert.ok(await page.locator('#webgl-msg').isHidden(), 'WebGL started');
    ok(`page loads, WebGL draws ${(pic0.drawn * 100).toFixed(1)} % of the canvas, index ${s.index} equals uru3 eval's`);

    // Without `[hardware]` nothing of it shows: no hardware line, no body in the broken red.
    const plain = await page.evaluate(() => window.uru3Scene());
    assert.equal(plain.hardware, false, 'no hardware mode for a design without [hardware]');
    assert.ok(await page.locator('#hardware').isHidden(), 'no hardware line');
    assert.ok(await page.locator('#legend-hw').isHidden(), 'no hardware legend');
    for (const [k, b] of Object.entries(plain.bodies)) assert.ok(!b.colours.includes(plain.broken), `${k} is not drawn broken`);
    ok('a design without [hardware] shows no hardware line and no broken body');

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

    // A singular pose: the vertical with zero torsion (det Q = 0, CONVENTIONS §2).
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
    if (hardwareFile) await hardwareChecks(context);
  } finally {
    if (context) await context.close();
    child.kill();
    rmSync(profile, { recursive: true, force: true });
  }
}

// The `[hardware]` values of a design file, read here without the server (key = number lines).
function hardwareOfFile(file) {
  const section = readFileSync(file, 'utf8').split(/^\[hardware\]\s*$/m)[1];
  assert.ok(section !== undefined, `${file} has a [hardware] section`);
  const hw = {};
  for (const line of section.split('\n')) {
    if (/^\s*\[/.test(line)) break;
    const m = line.match(/^\s*(\w+)\s*=\s*([-+0-9.eE]+)/);
    if (m) hw[m[1]] = Number(m[2]);
  }
  return hw;
}

// The bodies a violation of `uru3 eval --json` names, as the page's keys: a bend the link at
// that U joint (U1: link 2, U2: link 3), an elbow both links of its limb, a clearance its pair.
function violatedBodies(hardware) {
  const key = (b) => (b.limb === undefined ? b.body : `${b.body}-${b.limb + 1}`);
  const out = new Set();
  for (const v of hardware ? hardware.violations : []) {
    if (v.limit === 'bend') out.add(`link${v.joint + 1}-${v.limb + 1}`);
    else if (v.limit === 'elbow') { out.add(`link2-${v.limb + 1}`); out.add(`link3-${v.limb + 1}`); }
    else if (v.limit === 'clearance') { out.add(key(v.at.a)); out.add(key(v.at.b)); }
    else assert.fail(`unknown limit ${v.limit}`);
  }
  return out;
}

// One design with `[hardware]` on its own server: the bodies at the file's sizes, then at each
// pose (null: the first one the page shows) exactly the bodies `uru3 eval --json` finds
// breaking a limit drawn red and the hardware line saying what; counts the poses by state in
// `seen` and the largest share of red on the canvas per state in `reds`. Saves the screenshot
// at the first assembled pose that breaks a limit when `shot` is given.
async function hardwarePage(context, file, poses, seen, reds, shot) {
  const want = hardwareOfFile(file);
  const text = readFileSync(file, 'utf8');
  const constant = (name) => Number(text.match(new RegExp(`^${name}\\s*=\\s*([0-9.eE+-]+)`, 'm'))[1]);
  const { child, url } = await startServer(file);
  try {
    const page = await context.newPage();
    const { errors, foreign } = await openPage(page, url);
    const scene = await page.evaluate(() => window.uru3Scene());
    assert.equal(scene.hardware, true, `${file}: hardware mode`);
    assert.ok(await page.locator('#legend-hw').isVisible(), 'the hardware legend is shown');
    const near = (a, b, what) => assert.ok(Math.abs(a - b) < 1e-12, `${what}: ${a}, want ${b}`);
    for (let i = 1; i <= 3; i += 1) {
      for (const k of [`link2-${i}`, `link3-${i}`]) {
        near(scene.bodies[k].radius, want.link_radius, `${k} rod radius`);
        near(scene.bodies[k].joint_radius, Math.max(want.link_radius, want.joint_radius), `${k} joint housing radius`);
      }
    }
    near(scene.bodies.base.radius, constant('rb') + want.outline_margin, 'base radius');
    near(scene.bodies.base.thickness, want.base_thickness, 'base thickness');
    near(scene.bodies.platform.radius, constant('rp') + want.outline_margin, 'platform radius');
    near(scene.bodies.platform.thickness, want.platform_thickness, 'platform thickness');
    ok(`${file}: links drawn of radius ${want.link_radius}, housings ${want.joint_radius}, base and platform discs as in the file`);

    for (const pose of poses) {
      if (pose) {
        await page.locator('#follow').uncheck();
        await setSliders(page, { 'xi-z': pose.xi_z, 'xi-x': pose.xi_x, phi: pose.phi });
        await settle(page);
      }
      const s = await shown(page);
      if (pose) assert.deepEqual(s.pose, pose, 'the pose asked for');
      const at = JSON.stringify(s.pose);
      const cli = assertMatchesCli(s, `hardware pose ${at}`, file);
      const expected = violatedBodies(cli.hardware);
      const now = await page.evaluate(() => window.uru3Scene());
      for (const [k, b] of Object.entries(now.bodies)) {
        assert.equal(b.colour === now.broken, expected.has(k), `${k} at ${at}: drawn ${b.colour}, broken: ${[...expected]}`);
      }
      const line = await page.evaluate(() => ({ text: document.getElementById('hardware').textContent, state: document.getElementById('hardware').dataset.state }));
      const state = !cli.hardware ? 'unchecked' : cli.hardware.violations.length ? 'broken' : 'held';
      assert.equal(line.state, state, `hardware line state at ${at}: '${line.text}'`);
      if (state === 'held') assert.match(line.text, /^hardware: all limits held/);
      if (state === 'unchecked') assert.match(line.text, /not checked/);
      for (const v of cli.hardware ? cli.hardware.violations : []) {
        const name = v.limit === 'bend' ? `bend of limb ${v.limb + 1} at U${v.joint} ${v.angle.toFixed(3)}`
          : v.limit === 'elbow' ? `elbow of limb ${v.limb + 1} ${v.angle.toFixed(3)}` : `clearance ${v.at.distance.toFixed(3)} < ${v.min}`;
        assert.ok(line.text.includes(name), `'${line.text}' names '${name}'`);
      }
      seen[state] += 1;
      reds[state] = Math.max(reds[state] ?? 0, (await canvasPicture(page)).red);
      if (shot && state === 'broken' && cli.status === 'ok' && !reds.shot) {
        reds.shot = true;
        await page.screenshot({ path: shot });
        ok(`screenshot saved to ${shot}`);
      }
      ok(`hardware at ${at}: ${line.state}, red ${[...expected].join(', ') || 'nothing'}; '${line.text}'`);
    }
    assert.deepEqual(errors, [], `no script or console errors on ${file}`);
    assert.deepEqual(foreign, [], 'no request leaves the server under test');
    await page.close();
  } finally {
    child.kill();
  }
}

// A design with `[hardware]` (--hardware-design): a pose where every limit holds (the first),
// one that breaks a bend and the clearance, and the singular vertical (which assembles: it is
// checked). Its joints reach every pose of the sliders, so the pose that does not assemble (not
// checked, nothing red) is tried on the main design's mechanism with that `[hardware]`.
async function hardwareChecks(context) {
  const seen = { held: 0, broken: 0, unchecked: 0 };
  const reds = {};
  const shot = screenshot.replace(/\.png$/, '') + '-hardware.png';
  await hardwarePage(context, hardwareFile, [null, { xi_z: '0.3', xi_x: '1', phi: '0.9' }, { xi_z: '0', xi_x: '0', phi: '0' }], seen, reds, shot);
  assert.ok(reds.shot, 'a broken pose was pictured');
  const far = { xi_z: '0', xi_x: '1.5', phi: '2.1' };
  const dir = mkdtempSync(join(tmpdir(), 'uru3-hardware-'));
  try {
    const mixed = join(dir, 'main-with-hardware.toml');
    const section = readFileSync(hardwareFile, 'utf8').split(/^\[hardware\]\s*$/m)[1].split(/^\s*\[/m)[0];
    writeFileSync(mixed, `${readFileSync(designFile, 'utf8')}\n[hardware]\n${section}`);
    assert.equal(cliEval(far, mixed).status, 'unreachable', 'the pose does not assemble on the main design');
    await hardwarePage(context, mixed, [null, far], seen, reds, null);
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
  assert.ok(seen.held >= 1 && seen.broken >= 1 && seen.unchecked >= 1, `held, broken and unchecked poses seen: ${JSON.stringify(seen)}`);
  // The red is on the canvas where a body breaks a limit, and nowhere when all hold or nothing
  // is checked.
  assert.ok(reds.held < 1e-4, `no red drawn when all limits hold (${reds.held} of the canvas)`);
  assert.ok(reds.broken > 1e-3, `red drawn where a limit is broken (${reds.broken} of the canvas)`);
  ok(`the canvas shows red where a limit is broken (${(reds.broken * 100).toFixed(2)} %), none where all hold (${reds.held})`);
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
