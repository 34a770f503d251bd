// gaswarm's mission page: submit a mission, follow it live, draw the plan, download exports.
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

/** The CreateJobRequest the form describes. */
function missionFromForm() {
  const name = $('map-name').value;
  const map = name
    ? { name }
    : { rows: $('map-rows').value.split(/\r?\n/).map((row) => row.trim()).filter((row) => row !== '') };
  const mission = { map, uavs: Number($('uavs').value), planner: $('planner').value };
  const lat = numberIn('geo-lat');
  const lon = numberIn('geo-lon');
  const cellSize = numberIn('geo-cell');
  if (lat !== undefined || lon !== undefined || cellSize !== undefined) {
    const geo = { origin: { lat, lon }, cell_size_m: cellSize };
    const optional = { rotation_deg: 'geo-rotation', altitude_m: 'geo-alt', speed_m_s: 'geo-speed' };
    for (const [field, id] of Object.entries(optional)) {
      const value = numberIn(id);
      if (value !== undefined) geo[field] = value;
    }
    mission.geo = geo;
  }
  return mission;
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
  }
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
    links.push(['GeoJSON', `${base}/plan.geojson`]);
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
  current?.controller.abort();
  const response = await api('/v1/jobs', {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify(missionFromForm()),
  });
  if (!response.ok) {
    showError(await problemText(response));
    return;
  }
  const job = await response.json();
  $('epochs').textContent = '–';
  $('downloads').hidden = true;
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

$('mission').addEventListener('submit', submit);
$('cancel').addEventListener('click', cancel);
$('map-name').addEventListener('change', onMapChoice);
loadMaps().then(onMapChoice);
