// End-to-end test of gaswarm's mission page: the real `gaswarm serve` on 127.0.0.1:0 with a
// temporary data dir, driven in Debian's headless Chromium by Playwright.
//
// Environment: GASWARM_BIN (the binary; default target/release/gaswarm), CHROMIUM (default
// /usr/bin/chromium), GASWARM_BROWSER_ARTEFACTS (where screenshots and the server log go;
// default target/browser). Prints "N passed, M failed" last and exits non-zero on a failure.

import { spawn, execFileSync } from 'node:child_process';
import { mkdtempSync, mkdirSync, readFileSync, rmSync, createWriteStream } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createInterface } from 'node:readline';
import { createServer, request as httpRequest } from 'node:http';
import { chromium } from 'playwright-core';

const HERE = dirname(fileURLToPath(import.meta.url));
const ROOT = resolve(HERE, '../..');
const BIN = process.env.GASWARM_BIN || join(ROOT, 'target/release/gaswarm');
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const ARTEFACTS = resolve(process.env.GASWARM_BROWSER_ARTEFACTS || join(ROOT, 'target/browser'));
/** How long any wait may take before the test fails (a bound, not a sleep). */
const DEADLINE_MS = 120_000;
const TOKEN = 'e2e-secret-token';

mkdirSync(ARTEFACTS, { recursive: true });
const scratch = mkdtempSync(join(tmpdir(), 'gaswarm-e2e-'));

function check(condition, message) {
  if (!condition) throw new Error(message);
}

/** Starts `gaswarm serve` and resolves with its base URL, read from the line it prints. */
function startServer(name, extraArgs = []) {
  const dataDir = join(scratch, `data-${name}`);
  const log = createWriteStream(join(ARTEFACTS, `server-${name}.log`));
  const child = spawn(BIN, ['serve', '--addr', '127.0.0.1:0', '--data-dir', dataDir, '--workers', '2', ...extraArgs], {
    stdio: ['ignore', 'pipe', 'pipe'],
  });
  child.stderr.pipe(log);
  const base = new Promise((resolveBase, reject) => {
    const timer = setTimeout(() => reject(new Error(`${name}: no "gaswarm listening on" line within the deadline`)), DEADLINE_MS);
    child.once('exit', (code) => reject(new Error(`${name}: gaswarm exited with ${code} before listening`)));
    createInterface({ input: child.stdout }).on('line', (line) => {
      log.write(`${line}\n`);
      const match = /^gaswarm listening on (http:\/\/\S+)$/.exec(line);
      if (match) {
        clearTimeout(timer);
        resolveBase(match[1]);
      }
    });
  });
  return { child, base };
}

async function stopServer(server) {
  if (server.child.exitCode !== null) return;
  const exited = new Promise((resolveExit) => server.child.once('exit', resolveExit));
  server.child.kill('SIGTERM');
  const timer = setTimeout(() => server.child.kill('SIGKILL'), 15_000);
  await exited;
  clearTimeout(timer);
}

async function launch(name) {
  return chromium.launchPersistentContext(join(scratch, `profile-${name}`), {
    executablePath: CHROMIUM,
    headless: true,
    args: [
      '--headless',
      '--no-sandbox',
      '--disable-gpu',
      '--disable-quic',
      '--no-first-run',
      '--disable-background-networking',
      '--disable-component-update',
      '--disable-sync',
    ],
    viewport: { width: 1400, height: 1000 },
    acceptDownloads: true,
  });
}

/** Opens the page with a fresh tab; page errors fail the test. */
async function openPage(context, base) {
  const page = await context.newPage();
  const errors = [];
  page.on('pageerror', (err) => errors.push(String(err)));
  page.on('console', (message) => {
    if (message.type() === 'error' && !/401/.test(message.text())) errors.push(message.text());
  });
  await page.goto(`${base}/`);
  await page.locator('#map-name option[value="map6"]').waitFor({ state: 'attached', timeout: DEADLINE_MS });
  return { page, errors };
}

async function waitStatus(page, status) {
  await page.locator(`#status.${status}`).waitFor({ timeout: DEADLINE_MS });
}

const tests = [];
const test = (name, body) => tests.push({ name, body });

let server;
let base;
let context;

test('the page lists the built-in maps and has no console errors', async () => {
  const { page, errors } = await openPage(context, base);
  const names = await page.locator('#map-name option').evaluateAll((options) => options.map((o) => o.value));
  for (const name of ['map1', 'map2', 'map3', 'map4', 'map5', 'map6']) check(names.includes(name), `no ${name} in ${names}`);
  check((await page.title()).includes('gaswarm'), 'title');
  check(errors.length === 0, `page errors: ${errors}`);
  await page.close();
});

test('map6 with 4 UAVs: submitted, followed live, drawn, with its downloads', async () => {
  const { page, errors } = await openPage(context, base);
  await page.selectOption('#map-name', 'map6');
  await page.fill('#uavs', '4');
  await page.fill('#geo-lat', '47.3977');
  await page.fill('#geo-lon', '8.5456');
  await page.fill('#geo-cell', '10');
  await page.selectOption('#flight-end', 'rtl');
  await page.fill('#label', 'page test');
  await page.fill('#seed', '7');
  await page.fill('#separation', '1');
  await page.fill('#speeds', '1, 1/2');
  await page.fill('#map-starts', '0, 4');
  await page.click('#submit');
  await waitStatus(page, 'succeeded');
  // The drawing: one path per UAV, each with its start marker, in the plan's own colours.
  const paths = page.locator('#plan svg polyline.path');
  await paths.nth(3).waitFor({ timeout: DEADLINE_MS });
  check((await paths.count()) === 4, `${await paths.count()} paths drawn`);
  check((await page.locator('#plan svg circle.start').count()) === 4, 'four start markers');
  const colours = new Set(await paths.evaluateAll((lines) => lines.map((line) => line.getAttribute('stroke'))));
  check(colours.size === 4, `paths share colours: ${[...colours]}`);
  const jobId = await page.textContent('#job-id');
  check(/^[0-9a-f-]{36}$/.test(jobId), `job id ${jobId}`);
  const epochs = await page.textContent('#epochs');
  check(/^\d+ \(lower bound \d+, /.test(epochs), `epochs shown as ${JSON.stringify(epochs)}`);

  // The bundle, SVG, GeoJSON, KML, and a .plan and .waypoints per UAV.
  check((await page.locator('#download-list a').count()) === 12, 'twelve downloads');
  check(/^\d+\.\d min \(\d+ epochs of 2\.0 s\)/.test(await page.textContent('#flight-time')), `flight time ${await page.textContent('#flight-time')}`);
  // The options reached the job: its flight ends with a return to launch.
  const stored = await page.evaluate(async (id) => (await fetch(`/v1/jobs/${id}`)).json(), jobId);
  check(stored.request.flight.end_action === 'rtl' && stored.request.label === 'page test' && stored.request.ga.seed === 7, `request ${JSON.stringify(stored.request)}`);
  // The swarm options too: the plan keeps the separation, UAV 1 flies at half speed, UAV 0
  // starts where it was told.
  check(stored.request.separation_epochs === 1 && stored.result.separation_epochs === 1, `separation ${stored.request.separation_epochs}, ${stored.result.separation_epochs}`);
  check(JSON.stringify(stored.result.periods.slice(0, 2)) === '[1,2]', `periods ${stored.result.periods}`);
  check(stored.result.paths[0].start.join(',') === '0,4', `UAV 0 starts at ${stored.result.paths[0].start}`);
  // The replay: at the last epoch every UAV is on its last cell.
  await page.locator('#replay:not([hidden])').waitFor({ timeout: DEADLINE_MS });
  const last = stored.result.epochs;
  await page.locator('#replay-epoch').fill(String(last));
  check((await page.textContent('#replay-label')) === `epoch ${last} of ${last}`, 'replay label');
  const cells = await page.locator('#replay-view circle.uav').evaluateAll((dots) => dots.map((dot) => dot.getAttribute('data-cell')));
  const expected = stored.result.paths.map((path) => path.cells[path.cells.length - 1].join(','));
  check(JSON.stringify(cells) === JSON.stringify(expected), `replay cells ${cells} vs ${expected}`);
  await page.locator('#replay-epoch').fill('0');
  const starts = await page.locator('#replay-view circle.uav').evaluateAll((dots) => dots.map((dot) => dot.getAttribute('data-cell')));
  check(JSON.stringify(starts) === JSON.stringify(stored.result.paths.map((path) => path.start.join(','))), `replay starts ${starts}`);
  await page.click('#replay-play');
  await page.waitForFunction(() => document.getElementById('replay-epoch').value !== '0', null, { timeout: DEADLINE_MS });
  await page.screenshot({ path: join(ARTEFACTS, 'map6-4-uavs.png'), fullPage: true });

  const [download] = await Promise.all([
    page.waitForEvent('download', { timeout: DEADLINE_MS }),
    page.click('#download-list a:text("UAV 2: .waypoints")'),
  ]);
  check(download.suggestedFilename() === `gaswarm-${jobId}-uav-2.waypoints`, `file name ${download.suggestedFilename()}`);
  const saved = join(ARTEFACTS, download.suggestedFilename());
  await download.saveAs(saved);
  const lines = readFileSync(saved, 'utf8').trimEnd().split('\n');
  check(lines[0] === 'QGC WPL 110', `first line ${lines[0]}`);
  check(lines.slice(1).every((line) => line.split('\t').length === 12), '12 tab-separated fields per line');
  check(errors.length === 0, `page errors: ${errors}`);
  await page.close();
});

test('a running job can be cancelled from the page', async () => {
  const { page, errors } = await openPage(context, base);
  // The paper planner's default GA on an open 40 x 40 map with 4 UAVs runs for minutes, so
  // the job is still running when the page cancels it (map 6 with one UAV, which this used,
  // runs all its generations in under a second and could end before the click).
  await page.selectOption('#map-name', '');
  await page.fill('#map-rows', Array(40).fill('.'.repeat(40)).join('\n'));
  await page.fill('#uavs', '4');
  await page.selectOption('#planner', 'paper');
  await page.click('#submit');
  await page.locator('#cancel:not([disabled])').waitFor({ timeout: DEADLINE_MS });
  await page.locator('#generation', { hasText: 'generation' }).waitFor({ timeout: DEADLINE_MS });
  await page.click('#cancel');
  await waitStatus(page, 'cancelled');
  check(await page.locator('#submit:not([disabled])').count() === 1, 'submit enabled again');
  check(errors.length === 0, `page errors: ${errors}`);
  await page.screenshot({ path: join(ARTEFACTS, 'cancelled.png'), fullPage: true });
  await page.close();
});

test('a pasted map with a fault shows the problem naming the row', async () => {
  const { page } = await openPage(context, base);
  await page.selectOption('#map-name', '');
  await page.fill('#map-rows', '....\n..x.\n....');
  await page.fill('#uavs', '2');
  await page.click('#submit');
  await page.locator('#error:not([hidden])').waitFor({ timeout: DEADLINE_MS });
  const text = await page.textContent('#error');
  check(text.includes('map.rows[1]'), `error shows ${JSON.stringify(text)}`);
  await page.close();
});

test('a GeoJSON field with a pond and a no-go file: previewed on its grid, planned, with its downloads', async () => {
  const { page, errors } = await openPage(context, base);
  await page.selectOption('#source', 'field');
  check(await page.locator('#map-part').isHidden(), 'the map choice is hidden for a field');
  await page.fill('#uavs', '3');
  await page.fill('#field-cell', '20');
  await page.fill('#field-launch', '47.3901, 8.5401');
  await page.setInputFiles('#no-go-file', join(ROOT, 'tests/exports/house.geojson'));
  await page.setInputFiles('#field-file', join(ROOT, 'tests/exports/field.geojson'));
  // Loading the field previews it: the grid over the outline, and its figures.
  await page.locator('#plan svg.preview path.outline').waitFor({ timeout: DEADLINE_MS });
  const facts = await page.textContent('#preview-facts');
  const match = /^(\d+) x (\d+) cells, (\d+) free/.exec(facts);
  check(match, `preview facts ${JSON.stringify(facts)}`);
  const free = Number(match[3]);
  check(free > 0 && free < Number(match[1]) * Number(match[2]), `free cells ${free} of ${match[1]} x ${match[2]}`);
  check((await page.locator('#plan svg.preview circle.launch').count()) === 3, 'three launch cells');
  await page.screenshot({ path: join(ARTEFACTS, 'field-preview.png'), fullPage: true });
  // Three rings: the field, its pond and the house.
  const outline = await page.getAttribute('#plan svg.preview path.outline', 'd');
  check((outline.match(/M/g) || []).length === 3, `outline rings: ${outline}`);
  // A click on the preview adds a launch point and previews again.
  await page.locator('#plan svg.preview circle.launch').first().click();
  await page.waitForFunction(() => document.getElementById('field-launch').value.trim().split('\n').length === 2, null, { timeout: DEADLINE_MS });
  await page.fill('#field-launch', '47.3901, 8.5401');
  await page.click('#submit');
  await waitStatus(page, 'succeeded');
  await page.locator('#plan svg polyline.path').nth(2).waitFor({ timeout: DEADLINE_MS });
  // A field carries its own georeference: GeoJSON and ground-station files for every UAV.
  check((await page.locator('#download-list a').count()) === 10, 'ten downloads');
  await page.screenshot({ path: join(ARTEFACTS, 'field.png'), fullPage: true });
  check(errors.length === 0, `page errors: ${errors}`);
  await page.close();
});

test('a KML field dropped on the page is previewed; a bad launch point names its line', async () => {
  const { page, errors } = await openPage(context, base);
  await page.selectOption('#source', 'field');
  await page.fill('#field-cell', '25');
  const kml = readFileSync(join(HERE, 'field.kml'), 'utf8');
  const transfer = await page.evaluateHandle((text) => {
    const data = new DataTransfer();
    data.items.add(new File([text], 'field.kml', { type: 'application/vnd.google-earth.kml+xml' }));
    return data;
  }, kml);
  await page.dispatchEvent('#field-drop', 'drop', { dataTransfer: transfer });
  await page.locator('#plan svg.preview path.free').waitFor({ timeout: DEADLINE_MS });
  check((await page.textContent('#field-name')).includes('field.kml'), 'the dropped file is named');
  // A launch point in the hole is refused by the server, which says which one.
  await page.fill('#field-launch', '47.39075, 8.54125');
  await page.click('#preview');
  await page.locator('#error:not([hidden])').waitFor({ timeout: DEADLINE_MS });
  const text = await page.textContent('#error');
  check(text.includes('launch[0]'), `error shows ${JSON.stringify(text)}`);
  await page.fill('#field-launch', 'north pad');
  await page.click('#submit');
  check((await page.textContent('#error')).includes('line 1'), 'a malformed launch line is named');
  // The refused preview is the one failed request the browser logs.
  const others = errors.filter((error) => !/status of 422/.test(error));
  check(others.length === errors.length - 1, `page errors: ${errors}`);
  await page.close();
});

/**
 * A proxy in front of gaswarm that answers 401 to any /v1/ call without the bearer token, for
 * a gaswarm that has no --api-token of its own. Records each /v1/ call and whether it had it.
 */
async function startTokenProxy(upstream) {
  const calls = [];
  const proxy = createServer((req, res) => {
    const authorised = req.headers.authorization === `Bearer ${TOKEN}`;
    if (req.url.startsWith('/v1/')) calls.push({ path: req.url, authorised });
    if (req.url.startsWith('/v1/') && !authorised) {
      res.writeHead(401, { 'Content-Type': 'application/problem+json', 'WWW-Authenticate': 'Bearer' });
      res.end(JSON.stringify({ type: 'urn:gaswarm:problem:unauthorized', title: 'Unauthorized', status: 401, detail: 'a bearer token is needed' }));
      return;
    }
    const target = new URL(req.url, upstream);
    const forward = httpRequest(target, { method: req.method, headers: req.headers }, (answer) => {
      res.writeHead(answer.statusCode, answer.headers);
      answer.pipe(res);
    });
    forward.on('error', () => res.destroy());
    req.pipe(forward);
  });
  await new Promise((resolveListen) => proxy.listen(0, '127.0.0.1', resolveListen));
  return { proxy, calls, base: `http://127.0.0.1:${proxy.address().port}` };
}

async function tokenFlow(pageBase, calls) {
  const page = await context.newPage();
  await page.goto(`${pageBase}/`);
  await page.locator('#token-dialog[open]').waitFor({ timeout: DEADLINE_MS });
  await page.fill('#token', TOKEN);
  await page.click('#token-form button');
  await page.locator('#map-name option[value="map6"]').waitFor({ state: 'attached', timeout: DEADLINE_MS });
  await page.selectOption('#map-name', 'map2');
  await page.fill('#uavs', '2');
  await page.click('#submit');
  await waitStatus(page, 'succeeded');
  await page.locator('#plan svg polyline.path').nth(1).waitFor({ timeout: DEADLINE_MS });
  await page.screenshot({ path: join(ARTEFACTS, 'token.png'), fullPage: true });
  if (calls) {
    const refused = calls.filter((call) => !call.authorised);
    check(refused.length === 1 && refused[0].path === '/v1/maps', `calls without the token: ${JSON.stringify(refused)}`);
    check(calls.some((call) => /^\/v1\/jobs\/[0-9a-f-]{36}\/events$/.test(call.path) && call.authorised), 'the event stream carried the token');
    check(calls.some((call) => call.path.endsWith('/plan.svg') && call.authorised), 'the picture carried the token');
  }
  await page.close();
}

function serverHasTokens() {
  try {
    return execFileSync(BIN, ['serve', '--help'], { encoding: 'utf8' }).includes('--api-token');
  } catch {
    return false;
  }
}

let passed = 0;
let failed = 0;
try {
  server = startServer('main');
  base = await server.base;
  context = await launch('main');
  for (const { name, body } of tests) {
    try {
      await body();
      passed += 1;
      console.log(`ok: ${name}`);
    } catch (err) {
      failed += 1;
      console.log(`FAILED: ${name}\n  ${err.stack || err}`);
      for (const page of context.pages()) {
        await page.screenshot({ path: join(ARTEFACTS, `failed-${passed + failed}.png`), fullPage: true }).catch(() => {});
      }
    }
  }
  await context.close();
  await stopServer(server);

  // With tokens set, the page asks for one on the first 401 and sends it on every call,
  // the event stream included.
  const name = 'the page asks for a token on a 401 and sends it on every call, the event stream included';
  const ownTokens = serverHasTokens();
  server = startServer('token', ownTokens ? ['--api-token', TOKEN] : []);
  base = await server.base;
  const proxy = ownTokens ? null : await startTokenProxy(base);
  context = await launch('token');
  try {
    await tokenFlow(proxy ? proxy.base : base, proxy?.calls);
    passed += 1;
    console.log(`ok: ${name}${proxy ? ' (behind a token-checking proxy: this gaswarm has no --api-token)' : ''}`);
  } catch (err) {
    failed += 1;
    console.log(`FAILED: ${name}\n  ${err.stack || err}`);
  }
  await context.close();
  proxy?.proxy.close();
  await stopServer(server);
} catch (err) {
  failed += 1;
  console.log(`FAILED: setup\n  ${err.stack || err}`);
  if (server) await stopServer(server);
} finally {
  rmSync(scratch, { recursive: true, force: true });
}
console.log(`screenshots and logs: ${ARTEFACTS}`);
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed === 0 ? 0 : 1);
