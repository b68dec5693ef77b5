// Drives marrt's page in headless Chromium (Debian's, through playwright-core from npm) with a fake
// camera playing a Y4M file, as a phone would use it: the page opens with ?autostart=1, streams
// until enough frames are posed, is tapped in the middle, and shows the model. Writes what the
// page recorded (window.marrt) and two screenshots to --out for test_page.py to check. With
// --expect-end it only waits for the session to end by itself (an open the page or the server
// refuses) and writes what the page recorded.
//
//   node drive_page.mjs --url URL --y4m FILE --out DIR [--posed N] [--timeout-s S] [--expect-end]
import { createRequire } from 'node:module';
import { mkdirSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { parseArgs } from 'node:util';

const require = createRequire(`${process.env.MARRT_NODE_MODULES}/`);
const { chromium } = require('playwright-core');

const { values: args } = parseArgs({
  options: {
    url: { type: 'string' }, y4m: { type: 'string' }, out: { type: 'string' },
    posed: { type: 'string', default: '30' }, 'timeout-s': { type: 'string', default: '120' },
    chromium: { type: 'string', default: '/usr/bin/chromium' },
    'expect-end': { type: 'boolean', default: false },
  },
});
const timeout = Number(args['timeout-s']) * 1000;
const posedWanted = Number(args.posed);
mkdirSync(args.out, { recursive: true });

const browser = await chromium.launch({
  executablePath: args.chromium,
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
    '--disable-component-update', '--disable-sync', '--use-fake-ui-for-media-stream',
    '--use-fake-device-for-media-stream', `--use-file-for-fake-video-capture=${args.y4m}`],
});
const status = { phases: {}, shown: {} };
const consoleLines = [];

// Stops sending, waits for the frame in flight, and names the frame on screen; resume() goes on.
async function freeze(page) {
  await page.evaluate(() => { window.marrt.session.running = false; });
  await page.waitForFunction(() => !window.marrt.session.inFlight, null, { timeout: 20000, polling: 50 });
  await page.waitForTimeout(300);  // the canvases' last draw reaches the screen
  return page.evaluate(() => window.marrt.shown);
}
const resume = (page) => page.evaluate(() => { const s = window.marrt.session; s.running = true; s.sendNext(); });
const since = Date.now();
const phase = (name) => { status.phases[name] = (Date.now() - since) / 1000; console.error(`drive_page: ${name} at ${status.phases[name]} s`); };
try {
  // A phone-sized viewport with touch: the stage must fit its width.
  const context = await browser.newContext({ viewport: { width: 390, height: 844 }, hasTouch: true, isMobile: true });
  const page = await context.newPage();
  page.on('console', (m) => consoleLines.push(m.text()));
  page.on('pageerror', (e) => consoleLines.push(`pageerror: ${e.message}`));
  await page.goto(args.url);
  await page.waitForFunction(() => window.marrt?.started || window.marrt?.ended, null, { timeout });
  phase('session started');
  if (args['expect-end']) {
    await page.waitForFunction(() => window.marrt.ended, null, { timeout });
    phase('ended');
    const ended = await page.evaluate(() => window.marrt.ended);
    writeFileSync(join(args.out, 'page.json'), JSON.stringify({ ended, status, console: consoleLines }));
    await browser.close();
    process.exit(0);
  }
  await page.waitForFunction((n) => window.marrt.ended || window.marrt.responses.filter((r) => r.hasPose).length >= n,
    posedWanted, { timeout, polling: 200 });
  phase('posed');
  status.shown.before_tap = await freeze(page);
  await page.locator('#stage').screenshot({ path: join(args.out, 'before_tap.png') });
  await resume(page);
  // A tap at the stage's centre; a miss (no scene found under it yet) is tapped again, as a user would.
  for (let taps = 1; ; ++taps) {
    const misses = await page.evaluate(() => window.marrt.anchorMisses.length);
    await page.tap('#stage');
    await page.waitForFunction((m) => window.marrt.ended || window.marrt.anchors.length > 0 || window.marrt.anchorMisses.length > m,
      misses, { timeout: 30000 });
    status.taps = taps;
    if (await page.evaluate(() => window.marrt.ended || window.marrt.anchors.length > 0)) break;
    if (taps >= 5) throw new Error('five taps missed the scene');
    await page.waitForTimeout(1000);
  }
  phase('anchor placed');
  const answered = await page.evaluate(() => window.marrt.responses.length);
  await page.waitForFunction((k) => window.marrt.ended || window.marrt.responses.slice(k).filter((r) => r.models > 0).length >= 5,
    answered, { timeout, polling: 100 });
  phase('model shown');
  status.shown.after_tap = await freeze(page);
  await page.locator('#stage').screenshot({ path: join(args.out, 'after_tap.png') });
  await resume(page);
  await page.screenshot({ path: join(args.out, 'page.png'), fullPage: true });
  // The bars over the stage (state, hint), in stage pixels: the model test leaves them out.
  status.bars = await page.evaluate(() => {
    const stage = document.getElementById('stage').getBoundingClientRect();
    return ['hud', 'hint'].map((id) => {
      const r = document.getElementById(id).getBoundingClientRect();
      return [r.left - stage.left, r.top - stage.top, r.right - stage.left, r.bottom - stage.top].map(Math.round);
    });
  });
  status.layout = await page.evaluate(() => ({
    viewport: window.innerWidth,
    stage: document.getElementById('stage').getBoundingClientRect().width,
    scroll: document.documentElement.scrollWidth,
  }));
  await page.evaluate(() => window.marrt.session.stop());
  await page.waitForFunction(() => window.marrt.ended, null, { timeout: 20000 });
  phase('ended');
  const recorded = await page.evaluate(() => {
    const { session, map, ...rest } = window.marrt;
    return { ...rest, map: map.export() };
  });
  writeFileSync(join(args.out, 'page.json'), JSON.stringify({ ...recorded, status, console: consoleLines }));
} catch (e) {
  writeFileSync(join(args.out, 'page.json'), JSON.stringify({ failure: String(e), status, console: consoleLines }));
  console.error(`drive_page: ${e}`);
  process.exitCode = 1;
} finally {
  await browser.close();
}
