// glTF viewer test (registered in ctest as BrowserGltfSlow.ValidatorAndThreeJs).
//
//   node tests/browser/gltf_browser_test.mjs --cli build/kinrepair --expected build/tests/gltf/gltf_expected \
//        --work /tmp/kr-gltf --data ../shared/data [--screenshot docs/images/gltf.png]
//
// Makes the .glb cases of tests/gltf/make_cases.sh (convert of AMC and BVH; solves and a repair with the
// CMU template, the HDM05 skeleton and the automatic subject), then
//   1. runs the Khronos glTF validator (npm gltf-validator, web/node_modules) on each: no errors, no warnings;
//      and on a damaged copy, which it must reject (so that a validator that passes everything fails here);
//   2. opens each in headless Debian chromium with three.js's GLTFLoader (web/node_modules/three), plays its
//      animation with an AnimationMixer and compares every joint's world position at three frames with the
//      project's forward kinematics of the same motion (gltf_expected): at most 0.1 mm apart;
//      and checks that the stick figure is a SkinnedMesh bound to every joint and the markers are there.
// Exit 77 = skipped (no browser, no validator, no data).
import { execFileSync } from 'node:child_process';
import { existsSync, readFileSync, rmSync } from 'node:fs';
import { createRequire } from 'node:module';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { launchChromium } from './chromium.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const root = resolve(here, '..', '..');
const args = {};
for (let i = 2; i < process.argv.length; i += 2) args[process.argv[i].replace(/^--/, '')] = process.argv[i + 1];
const SKIP = 77;
const TOLERANCE_M = 1e-4;
for (const k of ['cli', 'expected', 'work', 'data']) {
  if (!args[k]) {
    console.error(`usage: missing --${k}`);
    process.exit(2);
  }
}
const chromium = process.env.KINREPAIR_CHROMIUM || '/usr/bin/chromium';
if (!existsSync(chromium)) {
  console.log(`skipped: ${chromium} not found (scripts/install-deps.sh installs Debian's chromium)`);
  process.exit(SKIP);
}
const webRequire = createRequire(join(root, 'web', 'package.json'));
let playwright, validator;
try {
  playwright = webRequire('playwright-core');
  validator = webRequire('gltf-validator');
} catch {
  console.log('skipped: playwright-core or gltf-validator not found in web/node_modules (cd web && npm ci)');
  process.exit(SKIP);
}
const threeDir = join(root, 'web', 'node_modules', 'three');
if (!existsSync(join(threeDir, 'examples', 'jsm', 'loaders', 'GLTFLoader.js'))) {
  console.log('skipped: three not found in web/node_modules (cd web && npm ci)');
  process.exit(SKIP);
}

const work = resolve(args.work);
try {
  execFileSync('sh', [join(root, 'tests', 'gltf', 'make_cases.sh'), resolve(args.cli), resolve(args.expected),
    resolve(args.data), work], { stdio: ['ignore', 'inherit', 'inherit'] });
} catch (e) {
  if (e.status === SKIP) process.exit(SKIP);
  throw e;
}
const cases = readFileSync(join(work, 'cases.txt'), 'utf8').trim().split('\n').map((line) => {
  const [name, glb, expected] = line.split(' ');
  return { name, glb: join(work, glb), expected: JSON.parse(readFileSync(join(work, expected), 'utf8')) };
});

const failures = [];
const check = (ok, what) => {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures.push(what);
};

// 1. The validator.
for (const c of cases) {
  const report = await validator.validateBytes(new Uint8Array(readFileSync(c.glb)), { maxIssues: 20 });
  const { numErrors, numWarnings } = report.issues;
  const first = report.issues.messages.slice(0, 3).map((m) => `${m.code} ${m.pointer || ''}`).join('; ');
  check(numErrors === 0 && numWarnings === 0,
    `validator: ${c.name}.glb has ${numErrors} errors and ${numWarnings} warnings${first ? ` (${first})` : ''}`);
}
{
  // A damaged copy: one accessor's data cut off by shortening the binary chunk's declared length.
  const bytes = new Uint8Array(readFileSync(cases[0].glb));
  const view = new DataView(bytes.buffer);
  const jsonLength = view.getUint32(12, true);
  const binHeader = 20 + jsonLength;
  view.setUint32(binHeader, view.getUint32(binHeader, true) - 4096, true);
  const report = await validator.validateBytes(bytes.slice(0, bytes.length - 4096), { maxIssues: 5 });
  check(report.issues.numErrors > 0, `validator: a cut ${cases[0].name}.glb is rejected (${report.issues.numErrors} errors)`);
}

// 2. three.js in chromium. Pages and modules are served from a made-up origin by request routing (module
// imports are not allowed from file: URLs).
const origin = 'http://kinrepair.test';
const page_html = `<!doctype html><html><head><script type="importmap">
{"imports": {"three": "${origin}/three/build/three.module.js", "three/addons/": "${origin}/three/examples/jsm/"}}
</script></head><body><script type="module">
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
// Joint world positions of a .glb at the given frames, with the skinning and marker facts.
window.measure = async (url, names, frames, frameTime) => {
  const gltf = await new GLTFLoader().loadAsync(url);
  const scene = gltf.scene;
  const skeletonRoot = scene.getObjectByName('skeleton');
  const mixer = new THREE.AnimationMixer(scene);
  // Played once and held at its end: a repeating action would show frame 0 again at the last frame's time.
  const action = mixer.clipAction(gltf.animations[0]);
  action.setLoop(THREE.LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
  const positions = {};
  const v = new THREE.Vector3();
  const missing = [];
  for (const name of names) {
    const object = skeletonRoot.getObjectByName(THREE.PropertyBinding.sanitizeNodeName(name));
    if (!object) missing.push(name);
  }
  for (const frame of frames) {
    mixer.setTime(frame * frameTime);
    scene.updateMatrixWorld(true);
    for (const name of names) {
      const object = skeletonRoot.getObjectByName(THREE.PropertyBinding.sanitizeNodeName(name));
      if (!object) continue;
      object.getWorldPosition(v);
      (positions[name] ||= []).push([v.x, v.y, v.z]);
    }
  }
  let skinned = null;
  scene.traverse((o) => { if (o.isSkinnedMesh) skinned = o; });
  const markers = scene.getObjectByName('markers');
  return {
    positions, missing,
    duration: gltf.animations[0].duration,
    bones: skinned ? skinned.skeleton.bones.length : 0,
    markers: markers ? markers.children.length : 0,
  };
};
// Renders a .glb at a time (seconds) into the page, the camera framing the whole scene: the picture in docs/.
window.show = async (url, time) => {
  const gltf = await new GLTFLoader().loadAsync(url);
  const mixer = new THREE.AnimationMixer(gltf.scene);
  const action = mixer.clipAction(gltf.animations[0]);
  action.setLoop(THREE.LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
  mixer.setTime(time);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf4f4f2);
  scene.add(gltf.scene);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x666666, 2.5));
  const sun = new THREE.DirectionalLight(0xffffff, 2.0);
  sun.position.set(3, 6, 4);
  scene.add(sun);
  gltf.scene.updateMatrixWorld(true);
  // The box of the joints and the markers in view at that time (a skinned mesh's own box is its bind pose).
  const box = new THREE.Box3();
  const p = new THREE.Vector3(), s = new THREE.Vector3();
  gltf.scene.traverse((o) => {
    if (o.isSkinnedMesh) for (const bone of o.skeleton.bones) box.expandByPoint(bone.getWorldPosition(p));
    else if (o.isMesh && o.getWorldScale(s).x > 0) box.expandByPoint(o.getWorldPosition(p));
  });
  const centre = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3());
  const grid = new THREE.GridHelper(6, 24, 0x999999, 0xcccccc);
  grid.position.set(centre.x, box.min.y, centre.z);
  scene.add(grid);
  const camera = new THREE.PerspectiveCamera(35, 4 / 3, 0.01, 100);
  const distance = 0.75 * Math.max(size.y, size.x, size.z) / Math.tan((35 * Math.PI) / 360);
  camera.position.set(centre.x + 0.6 * distance, centre.y + 0.2 * distance, centre.z + 0.78 * distance);
  camera.lookAt(centre);
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setSize(800, 600);
  document.body.style.margin = '0';
  document.body.appendChild(renderer.domElement);
  renderer.render(scene, camera);
  return true;
};
window.ready = true;
</script></body></html>`;

const { browser, profile } = await launchChromium(playwright, chromium);
try {
  const page = browser.pages()[0] || (await browser.newPage());
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  await browser.route(`${origin}/**`, async (route) => {
    const path = new URL(route.request().url()).pathname;
    if (path === '/index.html') return route.fulfill({ contentType: 'text/html', body: page_html });
    if (path.startsWith('/three/')) {
      const file = join(threeDir, path.slice('/three/'.length));
      if (existsSync(file)) return route.fulfill({ contentType: 'text/javascript', body: readFileSync(file) });
    }
    if (path.startsWith('/cases/')) {
      const file = join(work, path.slice('/cases/'.length));
      if (existsSync(file)) return route.fulfill({ contentType: 'model/gltf-binary', body: readFileSync(file) });
    }
    return route.fulfill({ status: 404, body: 'not found' });
  });
  await page.goto(`${origin}/index.html`);
  await page.waitForFunction(() => window.ready === true, null, { timeout: 30000 });
  for (const c of cases) {
    const e = c.expected;
    const names = Object.keys(e.joints);
    const got = await page.evaluate(
      ([url, n, f, t]) => window.measure(url, n, f, t),
      [`${origin}/cases/${c.glb.split('/').pop()}`, names, e.frames, e.frame_time]);
    check(got.missing.length === 0, `three.js: ${c.name} has a node for every joint${got.missing.length ? ` (missing ${got.missing.join(', ')})` : ''}`);
    let worst = 0, worstJoint = '';
    for (const name of names) {
      (got.positions[name] || []).forEach((p, k) => {
        const w = e.joints[name][k];
        const d = Math.hypot(p[0] - w[0], p[1] - w[1], p[2] - w[2]);
        if (d > worst) worst = d, worstJoint = `${name} at frame ${e.frames[k]}`;
      });
    }
    check(worst <= TOLERANCE_M, `three.js: ${c.name}: ${names.length} joints x ${e.frames.length} frames within ` +
      `${(worst * 1000).toFixed(5)} mm of forward kinematics${worstJoint ? ` (largest: ${worstJoint})` : ''}`);
    check(Math.abs(got.duration - (e.num_frames - 1) * e.frame_time) < 1e-4,
      `three.js: ${c.name}: the animation lasts ${got.duration.toFixed(4)} s (${e.num_frames} frames)`);
    check(got.bones === names.length, `three.js: ${c.name}: the stick figure is skinned to ${got.bones} bones`);
    if (c.name.startsWith('solve') || c.name.startsWith('repair'))
      check(got.markers > 0, `three.js: ${c.name}: ${got.markers} markers`);
  }
  if (args.screenshot) {
    // The solve of CMU 01_01 with the cmu41 template: the stick figure among the take's markers.
    const c = cases.find((x) => x.name === 'solve-cmu41-01_01') || cases[0];
    const shot = await browser.newPage();
    await shot.setViewportSize({ width: 800, height: 600 });
    shot.on('pageerror', (e) => errors.push(String(e)));
    await shot.goto(`${origin}/index.html`);
    await shot.waitForFunction(() => window.ready === true, null, { timeout: 30000 });
    await shot.evaluate(([url, t]) => window.show(url, t), [`${origin}/cases/${c.glb.split('/').pop()}`,
      c.expected.frames[1] * c.expected.frame_time]);
    await shot.screenshot({ path: resolve(args.screenshot) });
    console.log(`wrote ${args.screenshot} (${c.name} at frame ${c.expected.frames[1]})`);
  }
  check(errors.length === 0, `no errors in the page${errors.length ? `: ${errors.slice(0, 3).join(' | ')}` : ''}`);
} finally {
  await browser.close();
  rmSync(profile, { recursive: true, force: true });
}
if (failures.length) {
  console.log(`${failures.length} checks failed`);
  process.exit(1);
}
console.log('all checks passed');
