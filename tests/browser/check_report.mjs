// Renders an adkit report in headless Chromium and checks its DOM.
//
//   node check_report.mjs REPORT_DIR SCREENSHOT.png
//
// Fails (exit 1) when Chromium is missing, when the page logs a console
// error or tries a network fetch, when a figure is missing or empty, or
// when the verdict table does not hold one row per verdict of
// results.json.
import { chromium } from 'playwright-core';
import fs from 'node:fs';
import path from 'node:path';

const [dir, shot] = process.argv.slice(2);
if (!dir || !shot) {
  console.error('usage: node check_report.mjs REPORT_DIR SCREENSHOT.png');
  process.exit(2);
}
const exe = process.env.CHROMIUM || '/usr/bin/chromium';
if (!fs.existsSync(exe)) {
  console.error(`browser test: Chromium not found at ${exe}; install Debian's chromium package (apt-get install chromium). Failing rather than skipping.`);
  process.exit(1);
}
const results = JSON.parse(fs.readFileSync(path.join(dir, 'results.json'), 'utf8'));
const problems = [];
const browser = await chromium.launch({
  executablePath: exe,
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
         '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
const page = await browser.newPage({ viewport: { width: 1200, height: 900 } });
page.on('console', (m) => { if (m.type() === 'error') problems.push(`console error: ${m.text()}`); });
page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
page.on('request', (r) => { if (!r.url().startsWith('file:')) problems.push(`network fetch: ${r.url()}`); });
await page.goto('file://' + path.resolve(dir, 'index.html'), { waitUntil: 'load' });

const rows = await page.$$eval('#verdicts tbody tr', (trs) => trs.map((tr) => [...tr.cells].map((c) => c.textContent)));
if (rows.length !== results.verdicts.length) problems.push(`verdict table has ${rows.length} rows, results.json ${results.verdicts.length}`);
for (const [i, v] of results.verdicts.entries()) {
  const r = rows[i] || [];
  const nums = Object.keys(v).filter((k) => /^(required|achieved|margin)_/.test(k));
  if (nums.length !== 3 || nums.some((k) => typeof v[k] !== 'number')) problems.push(`verdict ${i}: expected numeric required_/achieved_/margin_<unit>, got ${JSON.stringify(v)}`);
  if (r[0] !== v.requirement) problems.push(`verdict row ${i}: "${r[0]}" != "${v.requirement}"`);
  if (r[4] !== (v.pass ? 'PASS' : 'FAIL')) problems.push(`verdict row ${i}: verdict "${r[4]}"`);
}
for (const want of ['Sun keep-out', 'Earth-limb keep-out', 'Attitude knowledge', 'Drift knowledge']) {
  if (!rows.some((r) => r[0].includes(want))) problems.push(`no verdict row for ${want}`);
}
const figs = await page.$$eval('figure.plot', (fs) => fs.map((f) => {
  const svg = f.querySelector('svg');
  const box = svg ? svg.getBoundingClientRect() : { width: 0, height: 0 };
  return { id: f.id, w: box.width, h: box.height, marks: svg ? svg.querySelectorAll('polyline, path, line, rect, circle').length : 0 };
}));
const pngs = fs.readdirSync(dir).filter((f) => f.endsWith('.png')).map((f) => f.slice(0, -4));
if (figs.length === 0) problems.push('no figures');
for (const f of figs) {
  if (f.w < 200 || f.h < 100 || f.marks < 20) problems.push(`figure ${f.id} is empty (${f.w}x${f.h}, ${f.marks} marks)`);
}
for (const p of pngs) {
  if (!figs.some((f) => f.id === p)) problems.push(`figure ${p}.png is not in index.html`);
}
// The paper comparison is there exactly when results.json says so.
if (!!(await page.$('#paper')) !== !!results.reference_comparison) problems.push(`section #paper present: ${!!(await page.$('#paper'))}, results.json reference_comparison: ${results.reference_comparison}`);
for (const id of ['keepout', 'covariance']) {
  if (!(await page.$(`#${id}`))) problems.push(`section #${id} missing`);
}
await page.screenshot({ path: shot, fullPage: true });
await browser.close();
if (problems.length) {
  console.error('browser test FAILED:\n  ' + problems.join('\n  '));
  process.exit(1);
}
console.log(`browser test: ${figs.length} figures, ${rows.length} verdict rows, no console errors; screenshot ${shot}`);
console.log('1 passed, 0 failed');
