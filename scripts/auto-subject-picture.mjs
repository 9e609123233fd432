// Screenshots of the 3D player of kinrepair HTML reports, side by side with captions, as one PNG
// (scripts/auto-subject-picture.sh runs it):
//   node scripts/auto-subject-picture.mjs OUT.png 'REPORT.html|FRAME|ZOOM_STEPS|TURN_PX|CAPTION' ...
// Headless Debian chromium through playwright-core (web/node_modules, as tests/browser uses). The
// report's code is not changed: a style tag makes the player fill the panel, the page's own controls
// pick the frame, turn the camera's follow on and clear the selected marker, and the mouse zooms (wheel)
// and turns (drag) the view as a user would. The panels are then put side by side in a plain page.
import { createRequire } from 'node:module';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';

const root = resolve(dirname(fileURLToPath(import.meta.url)), '..');
const [out, ...specs] = process.argv.slice(2);
if (!out || !specs.length) {
  console.error("usage: node scripts/auto-subject-picture.mjs OUT.png 'REPORT.html|FRAME|ZOOM_STEPS|TURN_PX|CAPTION' ...");
  process.exit(2);
}
const { chromium } = createRequire(join(root, 'web', 'package.json'))('playwright-core');
const browser = await chromium.launch({
  executablePath: process.env.KINREPAIR_CHROMIUM || '/usr/bin/chromium',
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
    '--disable-component-update', '--disable-sync'],
});
const W = 1200, H = 800, CAPTION = 44;
const PW = Math.floor(W / specs.length), PH = H - CAPTION;
const errors = [];
const panels = [];
for (const spec of specs) {
  const [report, frameArg, zoomArg, turnArg, caption] = spec.split('|');
  const page = await browser.newPage({ viewport: { width: PW, height: PH } });
  page.on('pageerror', (e) => errors.push(`${report}: ${e.message}`));
  await page.goto(pathToFileURL(resolve(report)).href);
  await page.waitForSelector('body[data-kr-ready="1"]', { timeout: 60000 });
  // The player alone, filling the panel (its ResizeObserver resizes the renderer).
  await page.addStyleTag({ content: `.kr-view { position: fixed !important; left: 0; top: 0;
    width: ${PW}px !important; height: ${PH}px !important; z-index: 1000; }` });
  const frames = await page.evaluate(() => window.kinrepairReport.frames);
  const frame = frameArg ? Number(frameArg) : Math.floor(frames / 2);
  await page.evaluate((f) => {
    // The camera follows the body (the page's own "follow" box), so that any frame shows it.
    for (const label of document.querySelectorAll('.kr-player label')) {
      const box = label.querySelector('input');
      if (label.textContent.trim() === 'follow' && box && !box.checked) {
        box.checked = true;
        box.dispatchEvent(new Event('change'));
      }
    }
    // No selected marker (the page selects one with intervals: drawn larger, with its label).
    window.kinrepairReport.select(-1);
    window.kinrepairReport.setFrame(f);
  }, frame);
  await page.waitForTimeout(300);
  await page.mouse.move(PW / 2, PH / 2);
  const turn = Number(turnArg || 0);
  if (turn) {
    await page.mouse.down();
    await page.mouse.move(PW / 2 + turn, PH / 2, { steps: 10 });
    await page.mouse.up();
  }
  for (let i = 0; i < Number(zoomArg || 0); i++) {
    await page.mouse.wheel(0, -100);
    await page.waitForTimeout(50);
  }
  await page.mouse.move(PW - 1, PH - 1);  // off the markers: no hover label
  await page.waitForTimeout(500);
  const png = await page.screenshot({ clip: { x: 0, y: 0, width: PW, height: PH } });
  panels.push({ png: png.toString('base64'), caption: `${caption || report} · frame ${frame} of ${frames}` });
  await page.close();
}
// Side by side, each with its caption.
const page = await browser.newPage({ viewport: { width: W, height: H } });
const esc = (s) => s.replace(/&/g, '&amp;').replace(/</g, '&lt;');
await page.setContent(`<body style="margin:0;background:#15161a;display:flex;font:15px sans-serif;color:#d8dbe2">
  ${panels.map((p) => `<div style="width:${PW}px"><img style="display:block" src="data:image/png;base64,${p.png}">
  <div style="height:${CAPTION}px;line-height:${CAPTION}px;text-align:center">${esc(p.caption)}</div></div>`).join('')}
  </body>`);
await page.screenshot({ path: out, clip: { x: 0, y: 0, width: W, height: H } });
await browser.close();
if (errors.length) {
  console.error(`page errors: ${errors.join('; ')}`);
  process.exit(1);
}
console.log(`wrote ${out} (${W}x${H}, ${panels.length} panels)`);
