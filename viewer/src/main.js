// Front end of `uru3 serve`: the mechanism in 3-D (three.js), pose sliders, the read-outs of
// `/api/eval` and a workspace heat map from `/api/grid`. Every number shown comes from the
// server (the uru3 library); this file only draws. Frame: base axes with origin at O, z up.
// For a design with `[hardware]` the bodies are drawn at their sizes (the solids of
// crate::model::hardware) and a body the pose's hardware check names is drawn red.
import {
  AmbientLight, BufferGeometry, CircleGeometry, Color, CylinderGeometry, DirectionalLight,
  DoubleSide, Float32BufferAttribute, Group, Line, LineBasicMaterial, LineDashedMaterial,
  LineSegments, Matrix4, Mesh, MeshStandardMaterial, PerspectiveCamera, Quaternion, Scene,
  SphereGeometry, Vector3, WebGLRenderer,
} from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const LIMB_COLOURS = [0xd62728, 0x2ca02c, 0x1f77b4];
// With hardware, red means a broken limit: limb 1 is drawn purple instead.
const HW_LIMB_COLOURS = [0x9467bd, 0x2ca02c, 0x1f77b4];
const BROKEN_COLOUR = 0xff1f1f;
const BASE_COLOUR = 0x8a96a3;
const PLATFORM_COLOUR = 0xf0a030;
const JOINT_COLOUR = 0x333333;
const $ = (id) => document.getElementById(id);
const fmt6 = (x) => (x === null || x === undefined ? '—' : Number(x).toPrecision(6));

// ---------------------------------------------------------------- state and requests

const state = { xi_x: 0.5, xi_z: 0.3, phi: 0.9, follow: false };
let design = null;
let grid = null;
let inflight = false;
let dirty = false;

async function getJSON(url, body) {
  const res = await fetch(url, body === undefined ? {} : {
    method: 'POST', headers: { 'content-type': 'application/json' }, body,
  });
  let data;
  try {
    data = await res.json();
  } catch (e) {
    throw new Error(`${url}: HTTP ${res.status}, not JSON`);
  }
  if (!res.ok) throw new Error(data && data.error ? data.error : `${url}: HTTP ${res.status}`);
  return data;
}

// Coalescing refresh: one request chain at a time; changes made meanwhile trigger one more
// round, so the last state shown is always the last state asked for.
async function refresh() {
  if (inflight) { dirty = true; return; }
  inflight = true;
  document.body.dataset.state = 'busy';
  try {
    do {
      dirty = false;
      const q = { ...state };
      try {
        if (q.follow) {
          const f = await getJSON(`/api/field?xi_x=${q.xi_x}&xi_z=${q.xi_z}`);
          q.phi = f.phi;
          if (state.follow && state.xi_x === q.xi_x && state.xi_z === q.xi_z) {
            state.phi = f.phi;
            showPhi();
          }
        }
        const body = JSON.stringify({ xi_z: q.xi_z, xi_x: q.xi_x, phi: q.phi });
        const [ev, geo] = await Promise.all([getJSON('/api/eval', body), getJSON('/api/geometry', body)]);
        showEvaluation(ev);
        showHardware(ev.hardware);
        drawGeometry(geo);
      } catch (e) {
        showError(e.message);
      }
    } while (dirty);
  } finally {
    inflight = false;
    document.body.dataset.state = 'idle';
  }
  drawHeatmap();
}

// ---------------------------------------------------------------- controls

const sliders = { xi_x: $('xi-x'), xi_z: $('xi-z'), phi: $('phi') };

function wrapPi(a) {
  const t = Math.PI * 2;
  let x = ((a + Math.PI) % t + t) % t - Math.PI;
  return x;
}

function showPhi() {
  sliders.phi.value = String(wrapPi(state.phi));
  $('phi-out').textContent = state.phi.toFixed(4);
}

function showSliders() {
  $('xi-x-out').textContent = state.xi_x.toFixed(3);
  $('xi-z-out').textContent = state.xi_z.toFixed(3);
  showPhi();
  sliders.phi.disabled = state.follow;
  $('follow').checked = state.follow;
}

for (const [name, el] of Object.entries(sliders)) {
  el.addEventListener('input', () => {
    state[name] = parseFloat(el.value);
    if (name === 'phi') state.follow = false;
    showSliders();
    refresh();
  });
}
$('follow').addEventListener('change', (e) => {
  state.follow = e.target.checked;
  if (!state.follow) state.phi = parseFloat(sliders.phi.value);
  showSliders();
  refresh();
});

// ---------------------------------------------------------------- read-outs

// Margin colours: below the margin is bad, below twice the margin is near.
function marginClass(value, margin) {
  if (value === null || value === undefined) return '';
  const a = Math.abs(value);
  if (a < margin) return 'bad';
  if (a < 2 * margin) return 'near';
  return 'ok';
}

function setCell(id, value, cls) {
  const el = $(id);
  el.textContent = fmt6(value);
  el.className = (id === 'index' ? 'big ' : '') + (cls || '');
}

function showEvaluation(ev) {
  const st = $('status');
  st.dataset.status = ev.status;
  st.textContent = ev.status === 'ok' ? 'ok: every number computed' : `${ev.status}: ${ev.reason}`;
  const m = design ? design.margins : { det_q: 0.05, det_m: 0.05, limb: 0.05 };
  setCell('index', ev.error_index);
  const idx = $('index');
  idx.dataset.value = ev.error_index === null ? '' : String(ev.error_index);
  idx.dataset.xiZ = String(ev.pose.xi_z);
  idx.dataset.xiX = String(ev.pose.xi_x);
  idx.dataset.phi = String(ev.pose.phi);
  for (let k = 0; k < 4; k++) setCell(`e${k + 1}`, ev.per_source ? ev.per_source[k] : null);
  setCell('error-max', ev.error_max);
  setCell('det-q', ev.det_q, marginClass(ev.det_q, m.det_q));
  setCell('det-m', ev.det_m, marginClass(ev.det_m, m.det_m));
  setCell('limb-min', ev.min_limb_measure, marginClass(ev.min_limb_measure, m.limb));
  const elbow = ev.limbs ? Math.min(...ev.limbs.map((l) => l.elbow_measure)) : null;
  setCell('elbow-min', elbow, marginClass(elbow, m.limb));
  const sigma = ev.pose.xi_z + ev.pose.phi;
  $('pose-readout').textContent =
    `evaluated at ξz = ${ev.pose.xi_z}, ξx = ${ev.pose.xi_x}, φ = ${ev.pose.phi} (torsion σ = ${sigma.toFixed(6)})`;
}

function showError(message) {
  const st = $('status');
  st.dataset.status = 'error';
  st.textContent = `error: ${message}`;
}

// ---------------------------------------------------------------- hardware

// The body sizes of a design's `[hardware]` (absent sizes are zero, as the check takes them),
// or null for a design without one.
function hardwareSizes(d) {
  if (!d.hardware) return null;
  const z = (k) => d.hardware[k] ?? 0;
  return {
    link: z('link_radius'), joint: z('joint_radius'), base: z('base_thickness'),
    platform: z('platform_thickness'), margin: z('outline_margin'),
  };
}

// A body of the hardware check (`{"body": "link2", "limb": 0}`, `{"body": "base"}`) as a key
// of model.bodies and in words.
const bodyKey = (b) => (b.limb === undefined ? b.body : `${b.body}-${b.limb + 1}`);
function bodyName(b) {
  if (b.limb === undefined) return `the ${b.body}`;
  return `link ${b.body === 'link2' ? 2 : 3} of limb ${b.limb + 1}`;
}

// The bodies a violation names: a bend, the link at that U joint (U1: link 2, U2: link 3);
// an elbow, both links of the limb; a clearance, both bodies.
function brokenBodies(v) {
  if (v.limit === 'bend') return [`${v.joint === 1 ? 'link2' : 'link3'}-${v.limb + 1}`];
  if (v.limit === 'elbow') return [`link2-${v.limb + 1}`, `link3-${v.limb + 1}`];
  return [bodyKey(v.at.a), bodyKey(v.at.b)];
}

const f3 = (x) => (x === null || x === undefined ? '—' : Number(x).toFixed(3));

function violationText(v) {
  if (v.limit === 'bend') return `bend of limb ${v.limb + 1} at U${v.joint} ${f3(v.angle)} > ${f3(v.max)} rad`;
  if (v.limit === 'elbow') return `elbow of limb ${v.limb + 1} ${f3(v.angle)} rad outside [${f3(v.min)}, ${f3(v.max)}]`;
  return `clearance ${f3(v.at.distance)} < ${v.min} between ${bodyName(v.at.a)} and ${bodyName(v.at.b)}`;
}

// The hardware line and the bodies' colours for `/api/eval`'s `hardware` (absent where the
// pose does not assemble: nothing is checked, every body in its normal colour).
function showHardware(h) {
  if (!model || !model.hw) return;
  const el = $('hardware');
  const broken = new Set(h ? h.violations.flatMap(brokenBodies) : []);
  if (!h) {
    el.dataset.state = 'unchecked';
    el.textContent = 'hardware: not checked (the pose does not assemble)';
  } else if (h.violations.length === 0) {
    el.dataset.state = 'held';
    const c = h.clearance;
    el.textContent = 'hardware: all limits held' +
      (c ? `; least clearance ${f3(c.distance)} between ${bodyName(c.a)} and ${bodyName(c.b)}` : '');
  } else {
    el.dataset.state = 'broken';
    el.textContent = `hardware: ${h.violations.map(violationText).join('; ')}`;
  }
  for (const [key, body] of Object.entries(model.bodies)) {
    for (const part of body.parts) {
      const red = part.owners.some((k) => broken.has(k));
      part.mesh.material.color.setHex(red ? BROKEN_COLOUR : part.colour);
      part.mesh.material.emissive.setHex(red ? 0x550000 : 0x000000);
    }
    body.broken = broken.has(key);
  }
}

// Test hook (viewer/tests/browser.mjs): every body's drawn colour and size, from the scene.
window.uru3Scene = () => {
  if (!model) return null;
  const hex = (m) => `#${m.material.color.getHexString()}`;
  const bodies = {};
  for (const [key, body] of Object.entries(model.bodies)) {
    bodies[key] = { colour: hex(body.parts[0].mesh), colours: body.parts.map((p) => hex(p.mesh)), ...body.size };
  }
  return { hardware: model.hw !== null, broken: `#${new Color(BROKEN_COLOUR).getHexString()}`, bodies };
};

// ---------------------------------------------------------------- 3-D view

const view = $('view3d');
let renderer = null;
try {
  renderer = new WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  if (!renderer.getContext()) throw new Error('no WebGL context');
} catch (e) {
  renderer = null;
  const msg = $('webgl-msg');
  msg.hidden = false;
  msg.textContent = `3-D view unavailable: WebGL could not start (${e.message}). The read-outs and the heat map still work.`;
}
const scene = new Scene();
scene.background = new Color(0xe4e8ee);
const camera = new PerspectiveCamera(40, 1, 0.01, 100);
camera.up.set(0, 0, 1);
let controls = null;
const render = () => { if (renderer) renderer.render(scene, camera); };
if (renderer) {
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  view.prepend(renderer.domElement);
  controls = new OrbitControls(camera, renderer.domElement);
  controls.addEventListener('change', render);
}
scene.add(new AmbientLight(0xffffff, 0.7));
const sun = new DirectionalLight(0xffffff, 1.6);
sun.position.set(3, -4, 6);
scene.add(sun);

function resize() {
  const w = view.clientWidth;
  const h = view.clientHeight;
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
  if (renderer) renderer.setSize(w, h);
  render();
}
window.addEventListener('resize', resize);

const v3 = (a) => new Vector3(a[0], a[1], a[2]);
const mat = (colour, extra = {}) => new MeshStandardMaterial({ color: colour, roughness: 0.5, metalness: 0.1, ...extra });
const unitCylinder = new CylinderGeometry(1, 1, 1, 20);
const unitSphere = new SphereGeometry(1, 20, 14);
const Y = new Vector3(0, 1, 0);

// A rod of radius r from a to b: the unit cylinder (along y) scaled and turned.
function placeRod(mesh, a, b, r) {
  const d = new Vector3().subVectors(b, a);
  const len = d.length();
  mesh.visible = len > 1e-12;
  if (!mesh.visible) return;
  mesh.position.copy(a).addScaledVector(d, 0.5);
  mesh.quaternion.copy(new Quaternion().setFromUnitVectors(Y, d.clone().divideScalar(len)));
  mesh.scale.set(r, len, r);
}

function setLine(line, points) {
  line.geometry.setAttribute('position', new Float32BufferAttribute(points.flatMap((p) => [p.x, p.y, p.z]), 3));
  line.geometry.computeBoundingSphere();
  if (line.computeLineDistances) line.computeLineDistances();
}

let model = null;

// Build the scene objects once the design's size is known; drawGeometry moves them.
function buildModel(d) {
  const m = d.mechanism;
  const s = m.rp;
  const hw = hardwareSizes(d);
  const g = new Group();
  const baseMat = mat(BASE_COLOUR, { transparent: true, opacity: 0.4, side: DoubleSide });
  let base;
  let platformSolid = null;
  if (hw) {
    // The solids the hardware check uses: the base −t ≤ z_B ≤ 0, the platform 0 ≤ z_P ≤ t.
    base = solidDisc(m.rb + hw.margin, -hw.base, hw.base, baseMat);
    platformSolid = solidDisc(m.rp + hw.margin, 0, hw.platform,
      mat(PLATFORM_COLOUR, { transparent: true, opacity: 0.5, side: DoubleSide }));
    g.add(platformSolid.group);
  } else {
    base = { group: new Mesh(new CircleGeometry(m.rb * 1.25, 64), baseMat) };
    base.mesh = base.group;
  }
  base.group.position.set(0, 0, -d.derived.center_height);
  g.add(base.group);
  const platform = new Mesh(new BufferGeometry(), mat(PLATFORM_COLOUR, { transparent: true, opacity: 0.45, side: DoubleSide }));
  // With hardware the solid disc holds the joint triangle (its bottom face): only its edge is drawn.
  platform.visible = !hw;
  g.add(platform);
  const normal = new Line(new BufferGeometry(), new LineBasicMaterial({ color: 0x8a5200 }));
  g.add(normal);
  const centre = new Mesh(unitSphere, mat(0x111111));
  centre.scale.setScalar(0.045 * s);
  g.add(centre);
  const axisLines = new LineSegments(new BufferGeometry(), new LineBasicMaterial({ color: 0x111111 }));
  g.add(axisLines);
  const platformEdge = new Line(new BufferGeometry(), new LineBasicMaterial({ color: 0x8a5200 }));
  g.add(platformEdge);
  // With hardware: links of link_radius, joint housings of joint_radius (the larger of the two:
  // a link's capsule ends in balls of its own radius), every body its own material.
  const rodRadius = hw && hw.link > 0 ? hw.link : 0.025 * s;
  const ballRadius = hw ? Math.max(hw.link, hw.joint) : 0;
  const own = (material) => (hw ? material.clone() : material);
  const limbs = (hw ? HW_LIMB_COLOURS : LIMB_COLOURS).map((c) => {
    const rodMat = mat(c);
    const l = {
      upper: new Mesh(unitCylinder, own(rodMat)), lower: new Mesh(unitCylinder, own(rodMat)),
      u1: new Mesh(unitSphere, mat(JOINT_COLOUR)), j3: new Mesh(unitSphere, own(rodMat)), u2: new Mesh(unitSphere, mat(JOINT_COLOUR)),
      force: new Line(new BufferGeometry(), new LineDashedMaterial({ color: c, dashSize: 0.06 * s, gapSize: 0.04 * s })),
      broken: new Line(new BufferGeometry(), new LineDashedMaterial({ color: 0xc62828, dashSize: 0.02 * s, gapSize: 0.03 * s })),
    };
    for (const k of ['u1', 'j3', 'u2']) l[k].scale.setScalar(ballRadius > 0 ? ballRadius : (k === 'j3' ? 0.05 : 0.06) * s);
    for (const o of Object.values(l)) g.add(o);
    return l;
  });
  // The bodies of the hardware check and the meshes drawing each; a joint housing belongs to
  // the links it ends (the check sweeps a link's ends by joint_radius), so J3's to both.
  const bodies = {};
  const part = (mesh, colour, owners) => ({ mesh, colour, owners });
  limbs.forEach((l, i) => {
    const [k2, k3] = [`link2-${i + 1}`, `link3-${i + 1}`];
    const c = (hw ? HW_LIMB_COLOURS : LIMB_COLOURS)[i];
    const size = { radius: rodRadius, joint_radius: l.u1.scale.x };
    bodies[k2] = { parts: [part(l.upper, c, [k2]), part(l.u1, JOINT_COLOUR, [k2]), part(l.j3, c, [k2, k3])], size };
    bodies[k3] = { parts: [part(l.lower, c, [k3]), part(l.u2, JOINT_COLOUR, [k3]), part(l.j3, c, [k2, k3])], size };
  });
  bodies.base = {
    parts: [part(base.mesh, BASE_COLOUR, ['base'])],
    size: hw ? { radius: m.rb + hw.margin, thickness: hw.base } : { radius: m.rb * 1.25, thickness: 0 },
  };
  bodies.platform = platformSolid
    ? { parts: [part(platformSolid.mesh, PLATFORM_COLOUR, ['platform'])], size: { radius: m.rp + hw.margin, thickness: hw.platform } }
    : { parts: [part(platform, PLATFORM_COLOUR, ['platform'])], size: { radius: m.rp, thickness: 0 } };
  scene.add(g);
  const reach = d.derived.rho_b + Math.max(m.l2, m.l3);
  camera.position.set(1.75 * reach, -2.1 * reach, 0.75 * reach);
  const target = new Vector3(0, 0, -0.45 * d.derived.center_height);
  camera.lookAt(target);
  if (controls) { controls.target.copy(target); controls.update(); }
  model = { s, hw, rodRadius, base, platform, platformSolid, normal, axisLines, platformEdge, limbs, bodies };
  resize();
}

// A solid disc of radius r about its group's z axis, from z0 to z0 + t (flat when t = 0).
function solidDisc(r, z0, t, material) {
  const group = new Group();
  let mesh;
  if (t > 0) {
    mesh = new Mesh(new CylinderGeometry(r, r, t, 64), material);
    mesh.rotation.x = Math.PI / 2; // the cylinder stands on y: turned onto z
    mesh.position.z = z0 + t / 2;
  } else {
    mesh = new Mesh(new CircleGeometry(r, 64), material);
    mesh.position.z = z0;
  }
  group.add(mesh);
  return { group, mesh };
}

function drawGeometry(geo) {
  if (!model) return;
  const s = model.s;
  // The platform: its joint triangle, and its normal z_P from its centre.
  const pc = v3(geo.platform_centre);
  setLine(model.normal, [pc, pc.clone().addScaledVector(v3(geo.platform_axes[2]), 0.6 * s)]);
  setLine(model.platform, geo.limbs.map((lg) => v3(lg.u2)));
  model.platform.geometry.computeVertexNormals();
  if (model.platformSolid) {
    // The platform frame: origin its centre, axes the columns of R.
    const [x, y, z] = geo.platform_axes.map(v3);
    model.platformSolid.group.position.copy(pc);
    model.platformSolid.group.quaternion.setFromRotationMatrix(new Matrix4().makeBasis(x, y, z));
  }
  const axisPts = [];
  const axis = (p, w, len) => {
    const half = w.clone().multiplyScalar(len / 2);
    axisPts.push(p.clone().sub(half), p.clone().add(half));
  };
  const edge = [];
  geo.limbs.forEach((lg, i) => {
    const l = model.limbs[i];
    const u1 = v3(lg.u1);
    const u2 = v3(lg.u2);
    edge.push(u2);
    l.u1.position.copy(u1);
    l.u2.position.copy(u2);
    axis(u1, v3(lg.w1), 0.35 * s);
    axis(u2, v3(lg.w5), 0.35 * s);
    const whole = lg.j3 !== null;
    l.upper.visible = l.lower.visible = l.j3.visible = whole;
    l.broken.visible = !whole;
    if (whole) {
      const j3 = v3(lg.j3);
      placeRod(l.upper, u1, j3, model.rodRadius);
      placeRod(l.lower, j3, u2, model.rodRadius);
      l.j3.position.copy(j3);
      const w2 = v3(lg.w2);
      for (const p of [u1, j3, u2]) axis(p, w2, 0.3 * s);
    } else {
      setLine(l.broken, [u1, u2]);
    }
    l.force.visible = lg.w2 !== null;
    if (lg.w2 !== null) {
      const w2 = v3(lg.w2).multiplyScalar(1.6 * s);
      setLine(l.force, [w2.clone().negate(), w2]);
    }
  });
  edge.push(edge[0]);
  setLine(model.platformEdge, edge);
  model.axisLines.geometry.dispose();
  model.axisLines.geometry = new BufferGeometry();
  setLine(model.axisLines, axisPts);
  render();
}

// ---------------------------------------------------------------- heat map

// Viridis at nine stops, linearly interpolated.
const VIRIDIS = [[68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
  [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37]];
function viridis(t) {
  const x = Math.min(Math.max(t, 0), 1) * (VIRIDIS.length - 1);
  const i = Math.min(Math.floor(x), VIRIDIS.length - 2);
  const f = x - i;
  const c = VIRIDIS[i].map((v, k) => Math.round(v + f * (VIRIDIS[i + 1][k] - v)));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}

const heat = $('heatmap');
const HEAT_R = 140;

function cellFails(c, m) {
  return c.status !== 'ok' || Math.abs(c.det_q) < m.det_q || Math.abs(c.det_m) < m.det_m || c.min_limb_measure < m.limb;
}

function drawHeatmap() {
  const ctx = heat.getContext('2d');
  const cx = heat.width / 2;
  const cy = heat.height / 2;
  ctx.clearRect(0, 0, heat.width, heat.height);
  if (!grid || !design) return;
  // Colour scale from the least index to its 95th percentile (near a singularity the index
  // grows without bound and would wash out the rest); higher cells saturate.
  const ok = grid.cells.filter((c) => c.status === 'ok').map((c) => c.error_index).sort((a, b) => a - b);
  const lo = ok.length ? ok[0] : 0;
  const hi = ok.length ? ok[Math.floor(0.95 * (ok.length - 1))] : 1;
  const dr = HEAT_R / (grid.nx - 1);
  const dz = (2 * Math.PI) / grid.nz;
  grid.cells.forEach((c, k) => {
    const i = Math.floor(k / grid.nz);
    const r0 = Math.max(0, (i - 0.5) * dr);
    const r1 = Math.min(HEAT_R, (i + 0.5) * dr);
    // Screen y points down: the angle xi_z is drawn counter-clockwise from +x.
    const a0 = -(c.xi_z + dz / 2);
    const a1 = -(c.xi_z - dz / 2);
    ctx.beginPath();
    ctx.arc(cx, cy, r1, a0, a1);
    ctx.arc(cx, cy, r0, a1, a0, true);
    ctx.closePath();
    ctx.fillStyle = c.status === 'ok' ? viridis((c.error_index - lo) / Math.max(hi - lo, 1e-12))
      : c.status === 'unreachable' ? '#b9bec5' : '#000';
    ctx.fill();
    // The cell's own colour on its edge hides the anti-aliasing seams between cells.
    ctx.strokeStyle = ctx.fillStyle;
    ctx.lineWidth = 0.6;
    ctx.stroke();
    if (c.status === 'ok' && cellFails(c, design.margins)) {
      ctx.fillStyle = 'rgba(198,40,40,0.55)';
      ctx.fill();
    }
  });
  ctx.strokeStyle = '#555';
  ctx.lineWidth = 1;
  ctx.beginPath();
  ctx.arc(cx, cy, HEAT_R, 0, 2 * Math.PI);
  ctx.stroke();
  ctx.fillStyle = '#333';
  ctx.font = '11px system-ui, sans-serif';
  ctx.fillText('ξz = 0', cx + HEAT_R - 34, cy - 4);
  ctx.fillText('π/2', cx + 3, cy - HEAT_R + 12);
  ctx.fillText(`ξx = ${grid.xi_x_max.toFixed(2)}`, cx + 4, cy + HEAT_R - 4);
  // The current pose, when it lies in the map.
  if (state.xi_x <= grid.xi_x_max) {
    const r = (state.xi_x / grid.xi_x_max) * HEAT_R;
    ctx.beginPath();
    ctx.arc(cx + r * Math.cos(state.xi_z), cy - r * Math.sin(state.xi_z), 6, 0, 2 * Math.PI);
    ctx.lineWidth = 2.5;
    ctx.strokeStyle = '#fff';
    ctx.stroke();
    ctx.lineWidth = 1;
    ctx.strokeStyle = '#000';
    ctx.stroke();
  }
  $('heat-min').textContent = fmt6(lo);
  $('heat-max').textContent = `${fmt6(hi)} (95th percentile) and above`;
  const bar = $('colorbar').getContext('2d');
  const w = bar.canvas.width;
  for (let x = 0; x < w; x++) {
    bar.fillStyle = viridis(x / (w - 1));
    bar.fillRect(x, 0, 1, 12);
  }
}

heat.addEventListener('click', (e) => {
  if (!grid) return;
  const rect = heat.getBoundingClientRect();
  const dx = (e.clientX - rect.left) * (heat.width / rect.width) - heat.width / 2;
  const dy = heat.height / 2 - (e.clientY - rect.top) * (heat.height / rect.height);
  const r = Math.hypot(dx, dy) / HEAT_R;
  if (r > 1.0001) return;
  const xiZ = ((Math.atan2(dy, dx) % (2 * Math.PI)) + 2 * Math.PI) % (2 * Math.PI);
  // Snap through the sliders so that slider and pose agree to the digit.
  sliders.xi_x.value = String(Math.min(r, 1) * grid.xi_x_max);
  sliders.xi_z.value = String(xiZ);
  state.xi_x = parseFloat(sliders.xi_x.value);
  state.xi_z = parseFloat(sliders.xi_z.value);
  state.follow = true;
  showSliders();
  refresh();
});

// ---------------------------------------------------------------- start

async function start() {
  try {
    design = await getJSON('/api/design');
  } catch (e) {
    showError(`cannot load the design: ${e.message}`);
    document.body.dataset.state = 'idle';
    return;
  }
  const m = design.mechanism;
  const deg = (r) => ((r * 180) / Math.PI).toFixed(2);
  $('design-info').textContent = `${design.file ?? 'design'}: rp = ${m.rp}, rb = ${m.rb}, psi = ${deg(m.psi)}°, zeta = ${deg(m.zeta)}°, ` +
    `l2 = ${m.l2}, l3 = ${m.l3}, elbows [${m.elbow.map((e) => (e > 0 ? '+1' : '−1')).join(', ')}], Δθ̄ = ${design.tolerance} rad`;
  const fromDesign = design.field.source === 'design';
  $('follow-label').textContent = fromDesign ? "follow the design's field for φ"
    : 'follow a constant torsion σ = π/2 for φ (the design has no saved field)';
  $('heat-note').textContent = (fromDesign
    ? `The design's ${design.field.kind} field over its workspace ξx ≤ ${design.xi_x_max}.`
    : `No saved field: constant torsion σ = π/2 over ξx ≤ ${design.xi_x_max}.`) +
    ' Polar: radius ξx, angle ξz. Grey: unreachable; black: singular; reddened: a margin fails.';
  const mg = design.margins;
  $('margins-note').textContent = `Margins (${design.margins_source}): |det Q| ≥ ${mg.det_q}, |det M| ≥ ${mg.det_m}, ` +
    `limb and elbow ≥ ${mg.limb}; amber below twice the margin, red below it.`;
  state.follow = fromDesign;
  if (design.hardware) {
    const h = design.hardware;
    const hwNote = $('hardware');
    hwNote.hidden = false;
    hwNote.textContent = 'hardware: waiting for the server…';
    $('legend-limb1').style.background = `#${new Color(HW_LIMB_COLOURS[0]).getHexString()}`;
    $('legend-hw').hidden = false;
    $('hardware-note').hidden = false;
    $('hardware-note').textContent = `Hardware (the design's [hardware]): links of radius ${h.link_radius ?? 0}, ` +
      `joint housings ${h.joint_radius ?? 0}, base and platform ${h.base_thickness ?? 0} and ${h.platform_thickness ?? 0} thick ` +
      `with a rim of ${h.outline_margin ?? 0}; U-joint bend ≤ ${f3(h.u_joint_max_bend)} rad, elbow in ` +
      `[${f3(h.elbow_min)}, ${f3(h.elbow_max)}] rad, clearance ≥ ${h.min_clearance ?? '—'}. A body drawn red breaks a limit.`;
  }
  buildModel(design);
  showSliders();
  await refresh();
  try {
    grid = await getJSON('/api/grid?nx=25&nz=72');
  } catch (e) {
    $('heat-note').textContent = `heat map unavailable: ${e.message}`;
  }
  drawHeatmap();
  document.body.dataset.grid = grid ? 'ready' : 'failed';
}

start();
