// Browser check of the episode.html that `mhgame run` writes (see README.md beside this file).
//   node tests/browser/episode_page_test.mjs RUN_DIR [--expect-collision]
// Exit codes: 0 all checks passed, 1 a check failed, 77 skipped (no chromium or playwright-core).
// The oracle is RUN_DIR/steps.csv (and collisions.csv), read here independently of the page.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import zlib from 'node:zlib';
import { createRequire } from 'node:module';
import { fileURLToPath, pathToFileURL } from 'node:url';

const HERE = path.dirname(fileURLToPath(import.meta.url));
const SKIP = 77;
const EGO_TOLERANCE = 40;  // per channel
const POS_TOLERANCE_M = 0.02;

let failures = 0;
function check(name, ok, detail) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${name}${detail ? ': ' + detail : ''}`);
  if (!ok) failures++;
  return ok;
}

// ---------- CSV (RFC 4180: quoted fields, "" escapes, newlines inside quotes) ----------
function parseCsv(text) {
  const rows = [];
  let row = [], field = '', quoted = false;
  for (let i = 0; i < text.length; i++) {
    const c = text[i];
    if (quoted) {
      if (c === '"' && text[i + 1] === '"') { field += '"'; i++; }
      else if (c === '"') quoted = false;
      else field += c;
    } else if (c === '"') quoted = true;
    else if (c === ',') { row.push(field); field = ''; }
    else if (c === '\n' || c === '\r') {
      if (c === '\r' && text[i + 1] === '\n') i++;
      row.push(field); rows.push(row); row = []; field = '';
    } else field += c;
  }
  if (field !== '' || row.length) { row.push(field); rows.push(row); }
  return rows.filter(r => !(r.length === 1 && r[0] === ''));
}
function readCsv(file) {
  const rows = parseCsv(fs.readFileSync(file, 'utf8'));
  const header = rows.shift() || [];
  return rows.map(r => Object.fromEntries(header.map((h, i) => [h.trim(), r[i]])));
}

// ---------- PNG decoding (8-bit RGB / RGBA, non-interlaced) ----------
function decodePng(buf) {
  let pos = 8, width = 0, height = 0, colorType = 0;
  const idat = [];
  while (pos < buf.length) {
    const len = buf.readUInt32BE(pos), type = buf.toString('ascii', pos + 4, pos + 8);
    const data = buf.subarray(pos + 8, pos + 8 + len);
    if (type === 'IHDR') {
      width = data.readUInt32BE(0); height = data.readUInt32BE(4); colorType = data[9];
      if (data[8] !== 8 || (colorType !== 2 && colorType !== 6) || data[12] !== 0)
        throw new Error(`unsupported PNG: depth ${data[8]} colour type ${colorType} interlace ${data[12]}`);
    } else if (type === 'IDAT') idat.push(data);
    else if (type === 'IEND') break;
    pos += 12 + len;
  }
  const bpp = colorType === 6 ? 4 : 3, stride = width * bpp;
  const raw = zlib.inflateSync(Buffer.concat(idat));
  const px = Buffer.alloc(height * stride);
  for (let y = 0; y < height; y++) {
    const filter = raw[y * (stride + 1)], src = y * (stride + 1) + 1, dst = y * stride;
    for (let x = 0; x < stride; x++) {
      const a = x >= bpp ? px[dst + x - bpp] : 0;
      const b = y > 0 ? px[dst + x - stride] : 0;
      const c = x >= bpp && y > 0 ? px[dst + x - stride - bpp] : 0;
      let v = raw[src + x];
      if (filter === 1) v += a;
      else if (filter === 2) v += b;
      else if (filter === 3) v += (a + b) >> 1;
      else if (filter === 4) {
        const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
        v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      } else if (filter !== 0) throw new Error(`bad PNG filter ${filter}`);
      px[dst + x] = v & 255;
    }
  }
  return { width, height, pixel: (x, y) => { const o = y * stride + x * bpp; return [px[o], px[o + 1], px[o + 2]]; } };
}

function hexRgb(hex) { const n = parseInt(hex.replace('#', ''), 16); return [n >> 16, (n >> 8) & 255, n & 255]; }
function near(rgb, ref) { return rgb.every((v, i) => Math.abs(v - ref[i]) <= EGO_TOLERANCE); }

// ---------- setup ----------
// scripts/test installs Chromium and playwright-core and sets MHGAME_BROWSER_REQUIRED=1: there a
// missing one is a failure, not a skip.
function fail77(msg) {
  const required = process.env.MHGAME_BROWSER_REQUIRED === '1';
  console.log(`${required ? 'FAIL' : 'SKIP'} ${msg}`);
  process.exit(required ? 1 : SKIP);
}
function usage() { console.error('usage: node episode_page_test.mjs RUN_DIR [--expect-collision]'); process.exit(2); }

async function loadPlaywright() {
  try {
    return createRequire(path.join(HERE, 'package.json'))('playwright-core');
  } catch (e) {
    fail77(`playwright-core not installed (npm ci in ${HERE}): ${e.message.split('\n')[0]}`);
  }
}

async function main() {
  const args = process.argv.slice(2);
  const expectCollision = args.includes('--expect-collision');
  const runDir = args.find(a => !a.startsWith('--'));
  if (!runDir) usage();
  const dir = path.resolve(runDir);
  const chromium = process.env.MHGAME_CHROMIUM || '/usr/bin/chromium';
  if (!fs.existsSync(chromium)) fail77(`no chromium at ${chromium} (set MHGAME_CHROMIUM)`);
  const { chromium: pwChromium } = await loadPlaywright();

  const rows = readCsv(path.join(dir, 'steps.csv'));
  if (!check('steps.csv has rows', rows.length > 0, `${rows.length} rows`)) return;
  const collisionsCsv = path.join(dir, 'collisions.csv');
  const collisionRows = fs.existsSync(collisionsCsv) ? readCsv(collisionsCsv).length : 0;

  const userDir = fs.mkdtempSync(path.join(os.tmpdir(), 'mhgame-browser-'));
  const context = await pwChromium.launchPersistentContext(userDir, {
    executablePath: chromium,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1280, height: 800 },
    deviceScaleFactor: 1
  });
  const problems = [];
  try {
    const page = context.pages()[0] || await context.newPage();
    page.on('console', m => { if (m.type() === 'error' || m.type() === 'warning') problems.push(`console ${m.type()}: ${m.text()}`); });
    page.on('pageerror', e => problems.push(`page error: ${e.message}`));
    context.on('request', r => { if (!/^(file|data):/.test(r.url())) problems.push(`network request: ${r.url()}`); });
    await page.goto(pathToFileURL(path.join(dir, 'episode.html')).href);
    await page.waitForFunction(() => window.mhgameView && window.mhgameView.ready === true, null, { timeout: 20000 });
    check('page ready', true);
    await runChecks(page, rows, collisionRows, expectCollision);
    await page.waitForTimeout(100);
  } catch (e) {
    check('test ran', false, e.message.split('\n')[0]);
  } finally {
    await context.close();
    fs.rmSync(userDir, { recursive: true, force: true });
  }
  check('no console errors/warnings, page errors or network requests', problems.length === 0, problems.join(' | '));
}

async function runChecks(page, rows, collisionRows, expectCollision) {
  const state = () => page.evaluate(() => window.mhgameView.state());
  // 4. a known time: the row at about 40 % of the episode
  const k = Math.floor(rows.length * 0.4);
  const row = { t: Number(rows[k].t), x: Number(rows[k].x), y: Number(rows[k].y) };
  await page.evaluate(t => window.mhgameView.setTime(t), row.t);
  let s = await state();
  check('setTime lands on the steps.csv row', Math.abs(s.t - row.t) <= 1e-6, `row ${k}: t ${row.t}, page t ${s.t}, step ${s.step}`);
  const dx = s.ego.x - row.x, dy = s.ego.y - row.y;
  check('ego position equals steps.csv x/y', Math.hypot(dx, dy) <= POS_TOLERANCE_M && Math.abs(dx) <= POS_TOLERANCE_M,
        `csv (${row.x}, ${row.y}), page (${s.ego.x}, ${s.ego.y})`);

  // 5./6. the ego's colour at its screen position, and not two car lengths ahead of it
  const ego = hexRgb(await page.evaluate(() => window.mhgameView.egoColor));
  check('egoColor is #0050ff', near(ego, [0, 80, 255]) && ego.join() === '0,80,255', ego.join());
  const at = await page.evaluate(([x, y]) => window.mhgameView.worldToScreen(x, y), [row.x, row.y]);
  const h = Number.isFinite(s.ego.heading) ? s.ego.heading : 0;
  const ahead = await page.evaluate(([x, y]) => window.mhgameView.worldToScreen(x, y),
                                    [row.x + 9 * Math.cos(h), row.y + 9 * Math.sin(h)]);
  const png = decodePng(await page.screenshot({ type: 'png' }));
  const inside = p => p.x >= 1 && p.y >= 1 && p.x < png.width - 1 && p.y < png.height - 1;
  if (check('ego on screen', inside(at), `(${at.x.toFixed(1)}, ${at.y.toFixed(1)}) in ${png.width}x${png.height}`)) {
    const cx = Math.round(at.x), cy = Math.round(at.y);
    const centre = png.pixel(cx, cy);
    let hits = 0;
    for (let oy = -1; oy <= 1; oy++) for (let ox = -1; ox <= 1; ox++) if (near(png.pixel(cx + ox, cy + oy), ego)) hits++;
    check('ego colour at the ego position', near(centre, ego) && hits >= 5, `pixel ${centre.join(',')}, ${hits}/9 ego-coloured`);
  }
  if (inside(ahead)) {
    const p = png.pixel(Math.round(ahead.x), Math.round(ahead.y));
    check('no ego colour 2 car lengths ahead', !near(p, ego), `pixel ${p.join(',')} at (${ahead.x.toFixed(1)}, ${ahead.y.toFixed(1)})`);
  } else check('point 2 car lengths ahead on screen', false, `(${ahead.x}, ${ahead.y})`);

  // 7. collision markers on the timeline
  const last = Number(rows[rows.length - 1].t);
  await page.evaluate(t => window.mhgameView.setTime(t), last);
  s = await state();
  check('setTime(last) reaches the last row', Math.abs(s.t - last) <= 1e-6, `t ${s.t}, last row ${last}`);
  if (expectCollision) check('collision marker shown', s.collisionMarkers >= 1, `${s.collisionMarkers} markers`);
  else check('collision markers match collisions.csv', s.collisionMarkers === collisionRows,
             `${s.collisionMarkers} markers, ${collisionRows} rows`);

  // 8. keyboard: space toggles playing, ArrowRight steps once when paused
  await page.evaluate(t => window.mhgameView.setTime(t), row.t);
  const before = await state();
  await page.keyboard.press('Space');
  const playing = await state();
  await page.keyboard.press('Space');
  const paused = await state();
  check('space toggles play/pause', before.playing === false && playing.playing === true && paused.playing === false,
        `${before.playing} -> ${playing.playing} -> ${paused.playing}`);
  const s0 = paused.step;
  await page.keyboard.press('ArrowRight');
  const s1 = (await state()).step;
  check('ArrowRight steps one step forward', s1 === s0 + 1, `step ${s0} -> ${s1}`);
}

main().then(() => {
  console.log(failures ? `${failures} check(s) failed` : 'all checks passed');
  process.exit(failures ? 1 : 0);
}, e => { console.log(`FAIL ${e.stack || e}`); process.exit(1); });
