// gaswarm's mission page: submit a mission (a cell map, or a field file with launch points,
// previewed on its grid first), follow it live, draw the plan, download exports.
//
// Every call goes through api(), which adds `Authorization: Bearer` once a token is known and
// asks for one when the server answers 401. The event stream is read with fetch() rather than
// EventSource, because EventSource cannot send that header.
'use strict';

const TOKEN_KEY = 'gaswarm-token';
const $ = (id) => document.getElementById(id);

/** The job being followed: its id and the AbortController of its event stream. */
let current = null;

/** Resolves with a token typed into the token dialog. */
function askToken() {
  return new Promise((resolve) => {
    const dialog = $('token-dialog');
    $('token').value = '';
    dialog.addEventListener('close', () => resolve($('token').value.trim()), { once: true });
    dialog.showModal();
  });
}

/** fetch() with the bearer token; on 401 asks for a token and tries again. */
async function api(path, options = {}) {
  for (;;) {
    const headers = new Headers(options.headers || {});
    const token = sessionStorage.getItem(TOKEN_KEY);
    if (token) headers.set('Authorization', `Bearer ${token}`);
    const response = await fetch(path, { ...options, headers });
    if (response.status !== 401) return response;
    const fresh = await askToken();
    if (!fresh) return response;
    sessionStorage.setItem(TOKEN_KEY, fresh);
  }
}

/** The message of a problem answer (RFC 9457), or of any other failed response. */
async function problemText(response) {
  try {
    const problem = await response.json();
    return `${problem.title || response.status}: ${problem.detail || ''}`;
  } catch {
    return `HTTP ${response.status}`;
  }
}

function showError(text) {
  $('error').textContent = text;
  $('error').hidden = !text;
}

async function loadMaps() {
  const select = $('map-name');
  const response = await api('/v1/maps');
  if (!response.ok) {
    showError(`Cannot list the maps: ${await problemText(response)}`);
    return;
  }
  const { items } = await response.json();
  select.replaceChildren(
    ...items.map((map) => new Option(`${map.name}: ${map.height} x ${map.width}, ${map.free_cells} free cells`, map.name)),
    new Option('paste a map…', ''),
  );
}

function onMapChoice() {
  $('rows-label').hidden = $('map-name').value !== '';
}

/** The number in an input, or undefined when it is empty. */
function numberIn(id) {
  const text = $(id).value.trim();
  return text === '' ? undefined : Number(text);
}

/** The field the page holds: what was read from the files, as the API takes it. */
const field = { boundary: null, kml: null, noGo: [], name: '' };

/** The `field` object of a request, from the loaded files and the field inputs. */
function fieldFromForm() {
  if (!field.boundary && !field.kml) throw new Error('Load a field file (GeoJSON or KML) first.');
  const spec = { cell_size_m: numberIn('field-cell') };
  if (field.boundary) spec.boundary = field.boundary;
  else spec.kml = field.kml;
  if (field.noGo.length) spec.no_go = field.noGo;
  const rotation = $('field-rotation').value.trim();
  if (rotation !== '') spec.rotation_deg = rotation.toLowerCase() === 'auto' ? 'auto' : Number(rotation);
  const margin = numberIn('field-margin');
  if (margin !== undefined) spec.margin_m = margin;
  spec.rule = $('field-rule').value;
  return spec;
}

/** The launch points typed one `lat, lon` per line. */
function launchFromForm() {
  const points = [];
  $('field-launch').value.split(/\r?\n/).forEach((line, index) => {
    const text = line.trim();
    if (text === '') return;
    const parts = text.split(/[\s,;]+/).filter((part) => part !== '');
    const [lat, lon] = parts.map(Number);
    if (parts.length !== 2 || !Number.isFinite(lat) || !Number.isFinite(lon)) {
      throw new Error(`Launch point on line ${index + 1}: write "lat, lon" in degrees, not ${JSON.stringify(text)}.`);
    }
    points.push({ lat, lon });
  });
  return points;
}

/** The mission's `flight`: the inputs that are filled in (the server's defaults for the rest). */
function flightFromForm() {
  const flight = {};
  const numbers = { altitude_m: 'geo-alt', altitude_step_m: 'flight-step', speed_m_s: 'geo-speed' };
  for (const [name, id] of Object.entries(numbers)) {
    const value = numberIn(id);
    if (value !== undefined) flight[name] = value;
  }
  const choices = { end_action: 'flight-end', firmware: 'flight-firmware', start_time: 'flight-start' };
  for (const [name, id] of Object.entries(choices)) {
    const value = $(id).value.trim();
    if (value !== '') flight[name] = value;
  }
  return flight;
}

/** Numbers typed on one line, split by commas, semicolons or spaces; `1/2` is a half. */
function numberList(id, what) {
  const text = $(id).value.trim();
  if (text === '') return undefined;
  return text.split(/[\s,;]+/).filter((part) => part !== '').map((part) => {
    const [num, den] = part.split('/');
    const value = den === undefined ? Number(num) : Number(num) / Number(den);
    if (!Number.isFinite(value)) throw new Error(`${what}: ${JSON.stringify(part)} is not a number.`);
    return value;
  });
}

/** The starts typed one `row, col` per line. */
function startsFromForm() {
  const starts = [];
  $('map-starts').value.split(/\r?\n/).forEach((line, index) => {
    const text = line.trim();
    if (text === '') return;
    const parts = text.split(/[\s,;]+/).filter((part) => part !== '');
    const cell = parts.map(Number);
    if (parts.length !== 2 || !cell.every((n) => Number.isInteger(n) && n >= 0)) {
      throw new Error(`Start on line ${index + 1}: write "row, col" as whole numbers, not ${JSON.stringify(text)}.`);
    }
    starts.push(cell);
  });
  return starts;
}

/** The swarm options, where given: separation, speeds, return to start. */
function swarmFromForm(mission) {
  const separation = numberIn('separation');
  if (separation !== undefined) mission.separation_epochs = separation;
  const speeds = numberList('speeds', 'Speeds');
  if (speeds !== undefined) mission.speeds = speeds;
  if ($('return-to-start').checked) mission.return_to_start = true;
  return mission;
}

/** The label and seed, where given. */
function jobFromForm(mission) {
  swarmFromForm(mission);
  const label = $('label').value.trim();
  if (label !== '') mission.label = label;
  const seed = numberIn('seed');
  if (seed !== undefined) mission.ga = { seed };
  const flight = flightFromForm();
  if (Object.keys(flight).length) mission.flight = flight;
  return mission;
}

/** The CreateJobRequest the form describes. */
function missionFromForm() {
  const uavs = Number($('uavs').value);
  const planner = $('planner').value;
  if ($('source').value === 'field') {
    const mission = { field: fieldFromForm(), uavs, planner };
    const launch = launchFromForm();
    if (launch.length) mission.launch = launch;
    return jobFromForm(mission);
  }
  const name = $('map-name').value;
  const map = name
    ? { name }
    : { rows: $('map-rows').value.split(/\r?\n/).map((row) => row.trim()).filter((row) => row !== '') };
  const mission = { map, uavs, planner };
  const starts = startsFromForm();
  if (starts.length) mission.starts = starts;
  const lat = numberIn('geo-lat');
  const lon = numberIn('geo-lon');
  const cellSize = numberIn('geo-cell');
  if (lat !== undefined || lon !== undefined || cellSize !== undefined) {
    const geo = { origin: { lat, lon }, cell_size_m: cellSize };
    const rotation = numberIn('geo-rotation');
    if (rotation !== undefined) geo.rotation_deg = rotation;
    mission.geo = geo;
  }
  return jobFromForm(mission);
}

function onSourceChoice() {
  const isField = $('source').value === 'field';
  $('map-part').hidden = isField;
  $('geo-part').hidden = isField;
  $('field-part').hidden = !isField;
}

/** The rings (lists of [lon, lat]) of every polygon in a GeoJSON value. */
function geojsonRings(value) {
  if (!value || typeof value !== 'object') return [];
  switch (value.type) {
    case 'FeatureCollection': return (value.features || []).flatMap(geojsonRings);
    case 'Feature': return geojsonRings(value.geometry);
    case 'GeometryCollection': return (value.geometries || []).flatMap(geojsonRings);
    case 'Polygon': return value.coordinates || [];
    case 'MultiPolygon': return (value.coordinates || []).flat();
    default: return [];
  }
}

/** The rings of every polygon in a KML document, read with the browser's XML parser. */
function kmlRings(text) {
  const doc = new DOMParser().parseFromString(text, 'application/xml');
  if (doc.getElementsByTagName('parsererror').length) throw new Error('The KML file is not well-formed XML.');
  const rings = [];
  for (const polygon of doc.getElementsByTagNameNS('*', 'Polygon')) {
    for (const coordinates of polygon.getElementsByTagNameNS('*', 'coordinates')) {
      const ring = coordinates.textContent.trim().split(/\s+/).map((tuple) => tuple.split(',').slice(0, 2).map(Number));
      if (ring.length) rings.push(ring);
    }
  }
  return rings;
}

/** Reads a field file: KML when it looks like XML, else GeoJSON. */
async function loadFieldFile(file) {
  showError('');
  if (!file) return;
  try {
    const text = await file.text();
    if (/^\s*</.test(text)) {
      if (!kmlRings(text).length) throw new Error('The KML file has no polygon.');
      Object.assign(field, { boundary: null, kml: text });
    } else {
      let value;
      try {
        value = JSON.parse(text);
      } catch (err) {
        throw new Error(`The file is neither KML nor JSON: ${err.message}`);
      }
      if (!geojsonRings(value).length) throw new Error('The GeoJSON file has no Polygon or MultiPolygon.');
      Object.assign(field, { boundary: value, kml: null });
    }
    field.name = file.name;
    $('field-name').textContent = `Field: ${file.name}`;
    await preview();
  } catch (err) {
    showError(err.message);
  }
}

async function loadNoGoFile(file) {
  showError('');
  field.noGo = [];
  if (!file) return;
  try {
    const value = JSON.parse(await file.text());
    if (!geojsonRings(value).length) throw new Error('The no-go file has no Polygon or MultiPolygon.');
    // The API takes a list of geometries, Features or FeatureCollections.
    field.noGo = [value];
    if (field.boundary || field.kml) await preview();
  } catch (err) {
    showError(`No-go zones: ${err.message}`);
  }
}

/** Every ring the page knows of the field, in lon/lat, and the KML or GeoJSON's kind. */
function outlineRings() {
  const rings = field.boundary ? geojsonRings(field.boundary) : field.kml ? kmlRings(field.kml) : [];
  return rings.concat(field.noGo.flatMap(geojsonRings));
}

// The grid on the Earth (see src/geo.rs): the origin is the north-west corner of cell [0, 0],
// "up" points at azimuth rotation_deg, and north/east metres become degrees with the WGS 84
// radii at the origin. The drawing uses this tangent plane: exact enough to see the grid
// over the outline (the server's own projection is geodesic).
const WGS84_A = 6378137;
const WGS84_E2 = (1 / 298.257223563) * (2 - 1 / 298.257223563);
function radii(latDeg) {
  const sin = Math.sin((latDeg * Math.PI) / 180);
  const w = 1 - WGS84_E2 * sin * sin;
  return { meridian: (WGS84_A * (1 - WGS84_E2)) / w ** 1.5, prime: WGS84_A / Math.sqrt(w) };
}

/** [col, row] in cells of a [lon, lat] point, for a grid with georeference `geo`. */
function toGrid(geo, [lon, lat]) {
  const { meridian, prime } = radii(geo.origin.lat);
  const rad = Math.PI / 180;
  const north = (lat - geo.origin.lat) * rad * meridian;
  const east = (lon - geo.origin.lon) * rad * prime * Math.cos(geo.origin.lat * rad);
  const theta = geo.rotation_deg * rad;
  const v = north * Math.cos(theta) + east * Math.sin(theta);
  const u = -north * Math.sin(theta) + east * Math.cos(theta);
  return [u / geo.cell_size_m, -v / geo.cell_size_m];
}

/** {lat, lon} of a point [col, row] in cells. */
function toEarth(geo, [col, row]) {
  const { meridian, prime } = radii(geo.origin.lat);
  const rad = Math.PI / 180;
  const u = col * geo.cell_size_m;
  const v = -row * geo.cell_size_m;
  const theta = geo.rotation_deg * rad;
  const north = v * Math.cos(theta) - u * Math.sin(theta);
  const east = v * Math.sin(theta) + u * Math.cos(theta);
  return {
    lat: geo.origin.lat + north / meridian / rad,
    lon: geo.origin.lon + east / (prime * Math.cos(geo.origin.lat * rad)) / rad,
  };
}

const SVG_NS = 'http://www.w3.org/2000/svg';
function svgElement(name, attributes) {
  const element = document.createElementNS(SVG_NS, name);
  for (const [key, value] of Object.entries(attributes)) element.setAttribute(key, value);
  return element;
}

/** One path of unit squares, a run of cells per rectangle, for the cells `keep` accepts. */
function cellRuns(rows, keep) {
  const parts = [];
  rows.forEach((row, r) => {
    let start = -1;
    for (let c = 0; c <= row.length; c++) {
      const inside = c < row.length && keep(r, c, row[c]);
      if (inside && start < 0) start = c;
      if (!inside && start >= 0) {
        parts.push(`M${start} ${r}h${c - start}v1h${start - c}z`);
        start = -1;
      }
    }
  });
  return parts.join('');
}

/** The preview's grid drawn over the field's outline; a click adds a launch point there. */
function drawPreview(view) {
  const { geo, rows, starts, dropped } = view;
  const rings = outlineRings().map((ring) => ring.map((point) => toGrid(geo, point)));
  let [minX, minY, maxX, maxY] = [0, 0, view.width, view.height];
  for (const [x, y] of rings.flat()) {
    minX = Math.min(minX, x); minY = Math.min(minY, y);
    maxX = Math.max(maxX, x); maxY = Math.max(maxY, y);
  }
  const pad = Math.max(1, 0.03 * Math.max(maxX - minX, maxY - minY));
  const svg = svgElement('svg', {
    viewBox: `${minX - pad} ${minY - pad} ${maxX - minX + 2 * pad} ${maxY - minY + 2 * pad}`,
    class: 'preview',
    role: 'img',
    'aria-label': `grid preview: ${view.free_cells} free cells`,
  });
  const droppedCells = new Set(dropped.cells.map(([r, c]) => `${r},${c}`));
  svg.append(svgElement('path', { class: 'free', d: cellRuns(rows, (r, c, ch) => ch !== '#' && !droppedCells.has(`${r},${c}`)) }));
  svg.append(svgElement('path', { class: 'dropped', d: cellRuns(rows, (r, c) => droppedCells.has(`${r},${c}`)) }));
  svg.append(svgElement('path', {
    class: 'outline',
    d: rings.map((ring) => `M${ring.map(([x, y]) => `${x} ${y}`).join('L')}z`).join(''),
    'vector-effect': 'non-scaling-stroke',
  }));
  starts.forEach(([r, c], uav) => {
    const marker = svgElement('circle', { class: 'launch', cx: c + 0.5, cy: r + 0.5, r: 0.4 });
    marker.append(svgElement('title', {}));
    marker.firstChild.textContent = `UAV ${uav} starts at cell [${r}, ${c}]`;
    svg.append(marker);
  });
  svg.addEventListener('click', (event) => {
    const matrix = svg.getScreenCTM();
    if (!matrix) return;
    const point = new DOMPoint(event.clientX, event.clientY).matrixTransform(matrix.inverse());
    const { lat, lon } = toEarth(geo, [point.x, point.y]);
    const launch = $('field-launch');
    launch.value = `${launch.value.trimEnd()}${launch.value.trim() ? '\n' : ''}${lat.toFixed(7)}, ${lon.toFixed(7)}`;
    preview();
  });
  const title = Object.assign(document.createElement('p'), {
    className: 'hint',
    textContent: view.starts.length
      ? 'Grid preview: free cells in blue, dropped cells (no launch point reaches them) in red, start cells as dots. Click to add a launch point.'
      : 'Grid preview: free cells in blue. Click in the field to add a launch point.',
  });
  $('plan').replaceChildren(title, svg);
}

/** Asks the server to lay the grid over the field, and draws and reports what it made. */
async function preview() {
  showError('');
  let body;
  try {
    // Without launch points the preview lays the grid only: no starts, nothing dropped yet.
    body = { field: fieldFromForm() };
    const launch = launchFromForm();
    if (launch.length) Object.assign(body, { launch, uavs: Number($('uavs').value) });
  } catch (err) {
    showError(err.message);
    return;
  }
  const response = await api('/v1/fields/preview', {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify(body),
  });
  if (!response.ok) {
    showError(await problemText(response));
    return;
  }
  const view = await response.json();
  const droppedText = view.dropped.count ? `, ${view.dropped.count} dropped (unreachable)` : '';
  $('preview-facts').textContent =
    `${view.height} x ${view.width} cells, ${view.free_cells} free${droppedText}, rotation ${view.rotation_deg.toFixed(1)}°`;
  $('preview-facts').hidden = false;
  drawPreview(view);
}

function setStatus(status) {
  const badge = $('status');
  badge.textContent = status;
  badge.className = `status ${status}`;
  const active = status === 'queued' || status === 'running';
  $('cancel').disabled = !active;
  $('submit').disabled = active;
}

function showProgress(progress) {
  if (!progress) return;
  $('progress').max = Math.max(progress.generations, 1);
  $('progress').value = progress.generation;
  $('generation').textContent = `generation ${progress.generation} of ${progress.generations}`;
  $('fitness').textContent = progress.best_fitness;
  $('evaluations').textContent = progress.evaluations.toLocaleString('en');
}

function showJob(job) {
  $('job-id').textContent = job.id;
  setStatus(job.status);
  showProgress(job.progress);
  const plan = job.result;
  if (plan) {
    const verdict = plan.optimal ? 'optimal, ' : plan.gap_percent === null ? '' : `gap ${plan.gap_percent} %, `;
    const coverage = plan.covered ? 'all covered' : `${(plan.coverage * 100).toFixed(1)} % covered`;
    $('epochs').textContent = `${plan.epochs} (lower bound ${plan.lower_bound}, ${verdict}${coverage})`;
    // A run may stop early (at the lower bound, or cancelled): say so rather than show a
    // bar that stopped part way.
    const stop = plan.stats.stop_reason.replace('_', ' ');
    const generations = plan.stats.generations;
    $('generation').textContent = `${generations} generation${generations === 1 ? '' : 's'}, stopped: ${stop}`;
    if (plan.stats.stop_reason !== 'cancelled') $('progress').value = $('progress').max;
    $('flight-time').textContent = flightTime(job);
  }
  if (job.status === 'failed' && job.error) showError(`The job failed: ${job.error.detail}`);
}

/** Reads a text/event-stream body, calling onEvent(name, data) per event. */
async function readEvents(response, onEvent) {
  const reader = response.body.pipeThrough(new TextDecoderStream()).getReader();
  let buffer = '';
  for (;;) {
    const { value, done } = await reader.read();
    if (done) return;
    buffer += value.replace(/\r\n?/g, '\n');
    let end;
    while ((end = buffer.indexOf('\n\n')) >= 0) {
      const block = buffer.slice(0, end);
      buffer = buffer.slice(end + 2);
      let name = 'message';
      const data = [];
      for (const line of block.split('\n')) {
        if (line.startsWith(':')) continue; // a keep-alive comment
        const colon = line.indexOf(':');
        const field = colon < 0 ? line : line.slice(0, colon);
        const text = colon < 0 ? '' : line.slice(colon + 1).replace(/^ /, '');
        if (field === 'event') name = text;
        if (field === 'data') data.push(text);
      }
      if (data.length) onEvent(name, data.join('\n'));
    }
  }
}

/** Follows a job's events until `done`; reconnects if the stream ends early. */
async function follow(id, signal) {
  for (let attempt = 0; !signal.aborted; attempt++) {
    let finished = null;
    try {
      const response = await api(`/v1/jobs/${id}/events`, { headers: { Accept: 'text/event-stream' }, signal });
      if (!response.ok) {
        showError(await problemText(response));
        return;
      }
      await readEvents(response, (name, data) => {
        if (name === 'progress') {
          setStatus('running');
          showProgress(JSON.parse(data));
        } else if (name === 'done') {
          finished = JSON.parse(data);
        }
      });
    } catch (err) {
      if (signal.aborted) return;
    }
    if (finished) {
      await finish(finished);
      return;
    }
    // The stream ended without `done` (a restart, a proxy): wait a little and reconnect.
    await new Promise((resolve) => setTimeout(resolve, Math.min(500 * (attempt + 1), 5000)));
  }
}

async function finish(job) {
  showJob(job);
  if (job.result) {
    await drawPlan(job.id);
    showDownloads(job);
    showReplay(job);
  }
}

/** The plan's flight time in minutes, where the mission says where it flies (an epoch is a
 * cell side at the UAVs' ground speed). */
function flightTime(job) {
  const geo = job.request.geo;
  if (!geo) return 'needs a georeference';
  const speed = job.request.flight?.speed_m_s ?? geo.speed_m_s ?? 5;
  const epochSeconds = geo.cell_size_m / speed;
  const minutes = (job.result.epochs * epochSeconds) / 60;
  return `${minutes.toFixed(1)} min (${job.result.epochs} epochs of ${epochSeconds.toFixed(1)} s), take-off and landing not included`;
}

/** The plan picture's colours (Tableau 10, as `export::uav_colour`), so a UAV keeps its colour. */
const UAV_COLOURS = ['#4e79a7', '#f28e2b', '#e15759', '#76b7b2', '#59a14f', '#edc948', '#b07aa1', '#ff9da7', '#9c755f', '#bab0ac'];

/** The replay: every UAV's cell at the chosen epoch over the map, and the cells seen so far. */
const replay = { job: null, rows: [], timer: null };

async function showReplay(job) {
  stopReplay();
  replay.job = job;
  replay.rows = job.request.map.rows || [];
  // A built-in map is stored by name: its rows come from the maps resource.
  if (!replay.rows.length && job.request.map.name) {
    const response = await api(`/v1/maps/${encodeURIComponent(job.request.map.name)}`);
    if (response.ok) replay.rows = (await response.json()).rows;
  }
  const slider = $('replay-epoch');
  slider.max = String(job.result.epochs);
  slider.value = '0';
  drawReplay();
  $('replay').hidden = false;
}

function drawReplay() {
  const { job } = replay;
  if (!job) return;
  const t = Number($('replay-epoch').value);
  const { rows } = replay;
  const height = rows.length || 1 + Math.max(...job.result.paths.flatMap((p) => p.cells.map(([r]) => r)));
  const width = rows[0]?.length || 1 + Math.max(...job.result.paths.flatMap((p) => p.cells.map(([, c]) => c)));
  const svg = svgElement('svg', { viewBox: `0 0 ${width} ${height}`, class: 'replay', role: 'img', 'aria-label': `the swarm at epoch ${t}` });
  const seen = new Set();
  for (const path of job.result.paths) {
    for (const [r, c] of path.cells.slice(0, t + 1)) seen.add(`${r},${c}`);
  }
  if (rows.length) {
    svg.append(svgElement('path', { class: 'free', d: cellRuns(rows, (r, c, ch) => ch !== '#' && !seen.has(`${r},${c}`)) }));
    svg.append(svgElement('path', { class: 'seen', d: cellRuns(rows, (r, c) => seen.has(`${r},${c}`)) }));
  }
  job.result.paths.forEach((path, uav) => {
    const [r, c] = path.cells[Math.min(t, path.cells.length - 1)];
    const colour = UAV_COLOURS[uav % UAV_COLOURS.length];
    const marker = svgElement('circle', { class: 'uav', cx: c + 0.5, cy: r + 0.5, r: 0.42, fill: colour, 'data-uav': uav, 'data-cell': `${r},${c}` });
    svg.append(marker);
  });
  $('replay-view').replaceChildren(svg);
  $('replay-label').textContent = `epoch ${t} of ${job.result.epochs}`;
}

function stopReplay() {
  if (replay.timer) clearInterval(replay.timer);
  replay.timer = null;
  $('replay-play').textContent = 'Play';
}

function toggleReplay() {
  if (replay.timer) {
    stopReplay();
    return;
  }
  const slider = $('replay-epoch');
  if (Number(slider.value) >= Number(slider.max)) slider.value = '0';
  $('replay-play').textContent = 'Pause';
  replay.timer = setInterval(() => {
    if (Number(slider.value) >= Number(slider.max)) {
      stopReplay();
      return;
    }
    slider.value = String(Number(slider.value) + 1);
    drawReplay();
  }, 200);
}

/** Draws the server's SVG of the plan inline, so its paths are part of the page. */
async function drawPlan(id) {
  const response = await api(`/v1/jobs/${id}/plan.svg`);
  if (!response.ok) {
    showError(`Cannot draw the plan: ${await problemText(response)}`);
    return;
  }
  const svg = new DOMParser().parseFromString(await response.text(), 'image/svg+xml').documentElement;
  if (svg.nodeName !== 'svg') {
    showError('Cannot draw the plan: the picture is not SVG');
    return;
  }
  $('plan').replaceChildren(document.importNode(svg, true));
}

function showDownloads(job) {
  const base = `/v1/jobs/${job.id}`;
  const links = [['Picture (SVG)', `${base}/plan.svg`]];
  if (job.request.geo) {
    links.unshift(['Every mission, one file (ZIP)', `${base}/missions.zip`]);
    links.push(['GeoJSON', `${base}/plan.geojson`]);
    links.push(['KML (Google Earth)', `${base}/plan.kml`]);
    for (const path of job.result.paths) {
      links.push([`UAV ${path.uav}: QGroundControl .plan`, `${base}/uavs/${path.uav}/mission.plan`]);
      links.push([`UAV ${path.uav}: .waypoints (QGC WPL 110)`, `${base}/uavs/${path.uav}/mission.waypoints`]);
    }
  }
  const items = links.map(([text, href]) => {
    const link = Object.assign(document.createElement('a'), { href, textContent: text });
    link.addEventListener('click', (event) => {
      event.preventDefault();
      download(href);
    });
    const item = document.createElement('li');
    item.append(link);
    return item;
  });
  if (!job.request.geo) {
    const note = document.createElement('li');
    note.textContent = 'GeoJSON and ground-station files need a georeference: fill in latitude, longitude and cell size.';
    note.className = 'hint';
    items.push(note);
  }
  $('download-list').replaceChildren(...items);
  $('downloads').hidden = false;
}

/** Downloads an export with the token, under the file name the server gives. */
async function download(href) {
  const response = await api(href);
  if (!response.ok) {
    showError(await problemText(response));
    return;
  }
  const disposition = response.headers.get('Content-Disposition') || '';
  const name = /filename="([^"]+)"/.exec(disposition)?.[1] || href.split('/').pop();
  const url = URL.createObjectURL(await response.blob());
  const link = Object.assign(document.createElement('a'), { href: url, download: name });
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

async function submit(event) {
  event.preventDefault();
  showError('');
  let mission;
  try {
    mission = missionFromForm();
  } catch (err) {
    showError(err.message);
    return;
  }
  current?.controller.abort();
  const response = await api('/v1/jobs', {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify(mission),
  });
  if (!response.ok) {
    showError(await problemText(response));
    return;
  }
  const job = await response.json();
  $('epochs').textContent = '–';
  $('flight-time').textContent = '–';
  $('downloads').hidden = true;
  $('replay').hidden = true;
  stopReplay();
  $('plan').replaceChildren(Object.assign(document.createElement('p'), { className: 'hint', textContent: 'Planning…' }));
  showJob(job);
  current = { id: job.id, controller: new AbortController() };
  follow(job.id, current.controller.signal);
}

async function cancel() {
  if (!current) return;
  const response = await api(`/v1/jobs/${current.id}/cancel`, { method: 'POST' });
  if (!response.ok) showError(await problemText(response));
  // The event stream brings the end.
}

/** A file dropped on the drop zone is read as the field. */
function onDrop(event) {
  event.preventDefault();
  $('field-drop').classList.remove('over');
  const [file] = event.dataTransfer?.files || [];
  if (file) loadFieldFile(file);
}

$('mission').addEventListener('submit', submit);
$('cancel').addEventListener('click', cancel);
$('map-name').addEventListener('change', onMapChoice);
$('source').addEventListener('change', onSourceChoice);
$('field-file').addEventListener('change', (event) => loadFieldFile(event.target.files[0]));
$('no-go-file').addEventListener('change', (event) => loadNoGoFile(event.target.files[0]));
$('preview').addEventListener('click', preview);
$('replay-epoch').addEventListener('input', () => {
  stopReplay();
  drawReplay();
});
$('replay-play').addEventListener('click', toggleReplay);
$('field-drop').addEventListener('dragover', (event) => {
  event.preventDefault();
  $('field-drop').classList.add('over');
});
$('field-drop').addEventListener('dragleave', () => $('field-drop').classList.remove('over'));
$('field-drop').addEventListener('drop', onDrop);
onSourceChoice();
loadMaps().then(onMapChoice);
