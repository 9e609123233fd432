// Browser test of the kinrepair HTML report (registered in ctest as BrowserReportSlow.Chromium).
//
//   node tests/browser/report_browser_test.mjs --cli build/kinrepair --fixture build/tests/browser/report_fixture \
//        --work /tmp/kr-browser [--data ../shared/data] [--screenshot docs/images/report.png]
//
// Makes a report of a real take (CMU 01_01 from the data folder, else the synthetic walker) with a
// stand-in repair, a hand-made repair JSON and a solved skeleton, and one of a 20,000-frame x
// 100-marker take; opens both in headless Debian chromium (playwright-core from web/node_modules)
// and checks: no console errors, every marker in the timeline, a click on an interval moves the
// player, the large take opens and plays. The review loop: a real `kinrepair repair --report` of a
// made, corrupted take; an interval rejected in the page, the decisions saved (a download) and given
// to `kinrepair repair --decisions`, whose output must be the input on that interval and the plain
// repair everywhere else. Saves a screenshot. Exit 77 = skipped (no browser).
import { execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, readFileSync, rmSync, statSync, copyFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';
import { launchChromium } from './chromium.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const root = resolve(here, '..', '..');
const args = {};
for (let i = 2; i < process.argv.length; i += 2) args[process.argv[i].replace(/^--/, '')] = process.argv[i + 1];
const SKIP = 77;
const chromium = process.env.KINREPAIR_CHROMIUM || '/usr/bin/chromium';
if (!existsSync(chromium)) {
  console.log(`skipped: ${chromium} not found (scripts/install-deps.sh installs Debian's chromium)`);
  process.exit(SKIP);
}
let playwright;
try {
  playwright = createRequire(join(root, 'web', 'package.json'))('playwright-core');
} catch {
  console.log('skipped: playwright-core not found in web/node_modules (cd web && npm ci)');
  process.exit(SKIP);
}
for (const k of ['cli', 'fixture', 'work']) {
  if (!args[k]) {
    console.error(`usage: missing --${k}`);
    process.exit(2);
  }
}

const work = resolve(args.work);
rmSync(work, { recursive: true, force: true });
mkdirSync(work, { recursive: true });
const run = (cmd, argv) => {
  const t0 = Date.now();
  const out = execFileSync(cmd, argv, { encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe'] });
  return { out, seconds: (Date.now() - t0) / 1000 };
};
const failures = [];
const check = (ok, what) => {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures.push(what);
};
const facts = {};

// 1. Inputs: a real take with real gaps (or the walker), its stand-in repair and JSON, a solve.
const real = args.data && join(args.data, 'takes', 'cmu-01_01', '01_01.c3d');
let take;
if (real && existsSync(real)) {
  take = real;
} else {
  take = join(work, 'walker.c3d');
  run(args.cli, ['synth', '-o', take, '--frames', '1200']);
}
run(args.fixture, ['take', take, join(work, 'real')]);
const reportArgs = ['report', take, '--repaired', join(work, 'real.repaired.c3d'), '--json', join(work, 'real.json')];
try {
  const solve = run(args.cli, ['solve', take, '--template', 'cmu41', '--allow-missing', '-o', join(work, 'real.bvh')]);
  facts.solve_seconds = solve.seconds;
  reportArgs.push('--bvh', join(work, 'real.bvh'), '--template', 'cmu41');
} catch (e) {
  console.log(`note: no skeleton (solve failed: ${String(e.stderr || e.message).trim().split('\n')[0]})`);
}
// The review loop's take: the walker broken by `corrupt`, repaired by the real CLI with its report.
const walker = join(work, 'review-clean.c3d'), reviewTake = join(work, 'review.c3d');
run(args.cli, ['synth', '-o', walker, '--frames', '600', '--gaps', '0']);
run(args.cli, ['corrupt', walker, '-o', reviewTake, '--truth', join(work, 'review-truth.json'), '--seed', '1', '--profile', 'default']);
const reviewHtml = join(work, 'review.html'), reviewPlain = join(work, 'review.plain.c3d');
facts.review_repair_seconds = run(args.cli, ['repair', reviewTake, '-o', reviewPlain, '--json', join(work, 'review.plain.json'),
  '--report', reviewHtml, '--threads', '2']).seconds;
const realHtml = join(work, 'real.html');
facts.real_report_seconds = run(args.cli, [...reportArgs, '-o', realHtml]).seconds;
facts.real_take = take;
facts.real_report_mb = statSync(realHtml).size / 1e6;

// 2. The large take: 20,000 frames x 100 markers.
const big = join(work, 'large');
run(args.fixture, ['wide', '20000', '100', big]);
const bigHtml = join(work, 'large.html');
facts.large_report_seconds = run(args.cli, ['report', `${big}.c3d`, '--repaired', `${big}.repaired.c3d`,
  '--json', `${big}.json`, '-o', bigHtml]).seconds;
facts.large_report_mb = statSync(bigHtml).size / 1e6;
check(facts.large_report_mb < 30, `20,000 x 100 report is under 30 MB (${facts.large_report_mb.toFixed(1)} MB)`);

// 3. The browser.
const { browser, profile } = await launchChromium(playwright, chromium, { viewport: { width: 1440, height: 1000 } });
try {
  const page = browser.pages()[0] || (await browser.newPage());
  const errors = [];
  const requests = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('request', (r) => { if (!r.url().startsWith('file:') && !r.url().startsWith('data:')) requests.push(r.url()); });

  let t0 = Date.now();
  await page.goto(pathToFileURL(realHtml).href);
  await page.waitForSelector('body[data-kr-ready="1"]', { timeout: 60000 });
  facts.real_open_seconds = (Date.now() - t0) / 1000;
  const meta = await page.evaluate(() => JSON.parse(document.getElementById('kr-meta').textContent));
  const labels = await page.$$eval('.kr-timeline-label', (els) => els.map((e) => e.textContent));
  check(labels.length === meta.labels.length && labels.every((l, i) => l === meta.labels[i]),
    `timeline lists every marker (${labels.length} of ${meta.labels.length})`);
  check(await page.evaluate(() => window.kinrepairReport.webgl), '3D view has a WebGL context');
  check(meta.intervals.length > 2, `report has intervals (${meta.intervals.length})`);
  check(meta.skeleton !== null || !reportArgs.includes('--bvh'), 'skeleton is in the page');

  // Clicking an interval moves the player to its first frame.
  await page.evaluate(() => window.kinrepairReport.setFrame(0));
  const rows = await page.$$('.kr-interval');
  const pick = rows[Math.min(rows.length - 1, Math.floor(rows.length / 2))];
  const first = Number(await pick.getAttribute('data-first'));
  await (await pick.$('td')).click();  // the marker's cell (the decision buttons decide)
  const moved = await page.evaluate(() => window.kinrepairReport.frame);
  check(first > 0 && moved === first, `click on an interval moves the player to frame ${first} (at ${moved})`);
  const sliderValue = Number(await page.inputValue('#kr-slider'));
  check(sliderValue === first, 'the scrub bar follows');
  // Clicking the timeline picks marker and frame.
  const box = await (await page.$('.kr-timeline-canvas')).boundingBox();
  await page.mouse.click(box.x + box.width * 0.25, box.y + 12 * 2 + 6);
  const afterTimeline = await page.evaluate(() => [window.kinrepairReport.frame, window.kinrepairReport.selected]);
  check(afterTimeline[1] === 2 && Math.abs(afterTimeline[0] - meta.take.frames * 0.25) < meta.take.frames * 0.01 + 2,
    `click on the timeline selects marker 2 near 25 % (${afterTimeline})`);
  await (await pick.$('td')).click();  // the marker's cell (the decision buttons decide)
  await page.waitForTimeout(500);
  mkdirSync(work, { recursive: true });
  const shot = join(work, 'report.png');
  await page.screenshot({ path: shot, fullPage: false });
  if (args.screenshot) {
    mkdirSync(dirname(resolve(args.screenshot)), { recursive: true });
    copyFileSync(shot, resolve(args.screenshot));
  }
  console.log(`screenshot: ${shot}`);
  // A real click on play.
  await page.click('#kr-play');
  await page.waitForTimeout(1000);
  await page.click('#kr-play');
  check((await page.evaluate(() => window.kinrepairReport.frame)) > first, 'play advances the frame');

  // The review loop: reject an interval in the page, save the decisions, repair with them.
  await page.goto(pathToFileURL(reviewHtml).href);
  await page.waitForSelector('body[data-kr-ready="1"]', { timeout: 60000 });
  const reviewMeta = await page.evaluate(() => JSON.parse(document.getElementById('kr-meta').textContent));
  check(reviewMeta.intervals.length > 1 && reviewMeta.intervals.every((iv) => typeof iv.confidence === 'number' && Array.isArray(iv.evidence)),
    `the repair's intervals carry confidence and evidence (${reviewMeta.intervals.length} intervals)`);
  const confCells = await page.$$eval('.kr-interval .kr-conf', (els) => els.map((e) => e.textContent));
  check(confCells.length === reviewMeta.intervals.length && confCells.every((t, i) => t === reviewMeta.intervals[i].confidence.toFixed(2)),
    'every interval row shows its confidence');
  // An interval of an observed marker (not a gap) when there is one: its samples were moved.
  const target = reviewMeta.intervals.find((iv) => iv.reason !== 'missing') || reviewMeta.intervals[0];
  const rowSel = `tr.kr-interval[data-index="${target.index ?? reviewMeta.intervals.indexOf(target)}"]`;
  await page.click(`${rowSel} button[data-action="reject"]`);
  check(await page.$eval(rowSel, (r) => r.classList.contains('kr-rejected')), `a rejected interval is struck out (${target.label} ${target.first}-${target.last})`);
  // The filter re-renders the list: below 0.5 shows only those intervals, and the decision survives.
  const below = reviewMeta.intervals.filter((iv) => iv.confidence < 0.5).length;
  await page.fill('#kr-conf-max', '0.5');
  await page.check('#kr-low-only');
  const shownBelow = await page.$$eval('.kr-interval', (els) => els.length);
  check(shownBelow === Math.min(below, 3000), `the confidence filter shows the ${below} intervals below 0.5 (${shownBelow})`);
  await page.uncheck('#kr-low-only');
  check(await page.$eval(rowSel, (r) => r.classList.contains('kr-rejected') && r.dataset.decision === 'reject'),
    'the decision survives re-rendering');
  const [download] = await Promise.all([page.waitForEvent('download', { timeout: 30000 }), page.click('#kr-save-decisions')]);
  const decisionsPath = join(work, 'review.decisions.json');
  await download.saveAs(decisionsPath);
  const saved = JSON.parse(readFileSync(decisionsPath, 'utf8'));
  check(saved.format === 'kinrepair-decisions' && saved.version === 1 && saved.input === reviewTake &&
    saved.frames === reviewMeta.take.frames && saved.markers === reviewMeta.take.markers && saved.decisions.length === 1 &&
    saved.decisions[0].marker === target.label && saved.decisions[0].first === target.first &&
    saved.decisions[0].last === target.last && saved.decisions[0].decision === 'reject',
  `Save decisions downloads the decisions file (${download.suggestedFilename()}: ${JSON.stringify(saved.decisions)})`);
  const reviewed = join(work, 'review.reviewed.c3d');
  const reviewRun = run(args.cli, ['repair', reviewTake, '-o', reviewed, '--decisions', decisionsPath, '--threads', '2']);
  check(/1 intervals left as they were \(1 rejected by --decisions/.test(reviewRun.out), `repair --decisions says what it left (${reviewRun.out.split('\n').find((l) => l.includes('left as they were')) || reviewRun.out.trim()})`);
  const cmp = JSON.parse(run(args.fixture, ['compare', reviewTake, reviewPlain, reviewed, target.label, String(target.first), String(target.last)]).out);
  facts.review_compare = cmp;
  check(cmp.interval_is_input && cmp.rest_is_plain && cmp.differing > 0 && cmp.differing_outside === 0,
    `the rejected interval is the input's samples and the output differs from the plain repair exactly there (${JSON.stringify(cmp)})`);

  // One half of a label swap rejected: the other half is shown as left with it (the repair leaves both),
  // and undoing the rejection clears it. The review take's swaps are relabelled by the repair.
  const relabelledIvs = reviewMeta.intervals.filter((iv) => iv.reason === 'relabelled' && Array.isArray(iv.partners) && iv.partners.length);
  const reciprocal = (a) => reviewMeta.intervals.find((b) => b !== a && b.reason === 'relabelled' && a.partners.includes(b.label) &&
    Array.isArray(b.partners) && b.partners.includes(a.label) && b.first <= a.last && b.last >= a.first);
  const half = relabelledIvs.find((iv) => reciprocal(iv));
  check(!!half, `the review take has a swap relabelled both ways, each half naming the other (${relabelledIvs.map((iv) => `${iv.label} ${iv.first}-${iv.last}: ${iv.partners.join(',')}`).join('; ') || 'no relabelled interval'})`);
  if (half) {
    const idx = (iv) => iv.index ?? reviewMeta.intervals.indexOf(iv);
    const other = reciprocal(half);
    {
      const halfSel = `tr.kr-interval[data-index="${idx(half)}"]`, otherSel = `tr.kr-interval[data-index="${idx(other)}"]`;
      check(!(await page.$eval(otherSel, (r) => r.classList.contains('kr-partner-rejected'))), 'no partner mark before a rejection');
      await page.click(`${halfSel} button[data-action="reject"]`);
      check(await page.$eval(otherSel, (r) => r.classList.contains('kr-partner-rejected') && r.title.includes('other half of the swap')),
        `rejecting ${half.label} ${half.first}-${half.last} marks ${other.label} as left with it`);
      await page.click(`${halfSel} button[data-action="reject"]`);
      check(!(await page.$eval(otherSel, (r) => r.classList.contains('kr-partner-rejected'))), 'undoing the rejection clears the mark');
    }
  }

  // The large take opens and plays.
  t0 = Date.now();
  await page.goto(pathToFileURL(bigHtml).href);
  await page.waitForSelector('body[data-kr-ready="1"]', { timeout: 120000 });
  facts.large_open_seconds = (Date.now() - t0) / 1000;
  facts.large_decode_ms = await page.evaluate(() => window.kinrepairReport.decodeMs);
  check((await page.$$('.kr-timeline-label')).length === 100, 'large take: 100 markers in the timeline');
  // The review controls on the large take: a decision and a filter in a blink.
  const rowsBig = await page.$$eval('.kr-interval', (els) => els.length);
  let t1 = Date.now();
  await page.click('tr.kr-interval:nth-child(5) button[data-action="reject"]');
  facts.large_reject_ms = Date.now() - t1;
  t1 = Date.now();
  await page.check('#kr-low-only');
  await page.uncheck('#kr-low-only');
  facts.large_filter_twice_ms = Date.now() - t1;
  check(await page.$eval('tr.kr-interval:nth-child(5)', (r) => r.classList.contains('kr-rejected')) && rowsBig > 0,
    `large take: reject and filter work (${rowsBig} rows, reject ${facts.large_reject_ms} ms, filter on+off ${facts.large_filter_twice_ms} ms)`);
  const start = await page.evaluate(() => window.kinrepairReport.frame);
  const fps = await page.evaluate(() => new Promise((done) => {
    window.kinrepairReport.play();
    let n = 0;
    const t = performance.now();
    const count = () => {
      n++;
      if (performance.now() - t < 2000) requestAnimationFrame(count);
      else done(n / ((performance.now() - t) / 1000));
    };
    requestAnimationFrame(count);
  }));
  const end = await page.evaluate(() => { window.kinrepairReport.pause(); return window.kinrepairReport.frame; });
  facts.large_play_fps = fps;
  check(end > start + 60, `large take plays (frame ${start} -> ${end} in 2 s, ${fps.toFixed(0)} redraws/s)`);
  check(errors.length === 0, `no console errors${errors.length ? `: ${errors.slice(0, 5).join(' | ')}` : ''}`);
  check(requests.length === 0, `no network requests${requests.length ? `: ${requests.slice(0, 3).join(' ')}` : ''}`);
} finally {
  await browser.close();
  rmSync(profile, { recursive: true, force: true });
}
console.log(JSON.stringify(facts, null, 1));
if (failures.length) {
  console.error(`${failures.length} check(s) failed`);
  process.exit(1);
}
console.log('all browser checks passed');
