// SpaceMind ground console: the browser side of sm-ground (API: GET /api/state, /api/stream (SSE),
// /api/frame, /api/campaign; POST /api/command with the console token). Plain ES2020, no framework.
// Data from the server is only ever put into the page as text (textContent), never as markup.
'use strict';
(() => {

// ---------------------------------------------------------------------------------------------------
// Constants and state

const TOKEN_KEY = 'sm-ground-token';
const PAGES = ['system', 'events', 'episode', 'campaign'];
const SEVERITIES = ['DEBUG', 'INFO', 'WARNING', 'ERROR', 'FATAL'];
const STREAM_EVENTS = ['heartbeat', 'event', 'episode', 'step', 'verdict', 'mutation', 'ledger',
                       'frame', 'lidar', 'command', 'reset', 'operator', 'link'];
const MAX_EVENTS = 500;
const MAX_STEPS = 1000;
const MAX_COMMANDS = 200;
const MAX_QUEUE = 5000;
const SILENT_AFTER_S = 3;
const FRAME_MIN_INTERVAL_MS = 200;   // camera refresh at most 5 Hz
const AGE_TICK_MS = 500;
const TRUTH_POLL_MS = 1000;
const CAMPAIGN_POLL_MS = 5000;
const RING_STEP_M = 5;

const state = {
  token: '',
  page: 'system',
  ground: null,
  components: new Map(),   // name -> {data, recvAt (performance.now() when received)}
  eventKeys: new Set(),
  episode: null,           // the episode header (everything except steps and mutations)
  steps: new Map(),        // step number -> step
  mutations: [],
  ledger: null,
  frame: null,
  lidar: null,
  commands: new Map(),     // correlation id (string) -> command, plus "local-N" while a POST is in flight
  syncing: false,
  syncAgain: false,
  queue: [],               // stream events received while a snapshot is being fetched
  localSeq: 0,
  operator: null,          // motions waiting for approval, the e-stop, an episode waiting for a verdict
};

// ---------------------------------------------------------------------------------------------------
// Small helpers

const $ = (sel, root = document) => root.querySelector(sel);
const $$ = (sel, root = document) => Array.from(root.querySelectorAll(sel));
const sleep = ms => new Promise(resolve => setTimeout(resolve, ms));
const isNum = v => typeof v === 'number' && Number.isFinite(v);
const fmtNum = (v, digits = 1) => (isNum(v) ? v.toFixed(digits) : '—');
const fmtTime = ns => (isNum(ns) && ns > 0 ? new Date(ns / 1e6).toISOString().slice(11, 23) : '');

function compactJson(v) {
  if (v === undefined) return '';
  try { return JSON.stringify(v); } catch (e) { return String(v); }
}

function el(tag, props = {}, children = []) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(props)) {
    if (value === null || value === undefined) continue;
    if (key === 'text') node.textContent = value;
    else if (key === 'class') node.className = value;
    else if (key === 'data') Object.assign(node.dataset, value);
    else node.setAttribute(key, value);
  }
  for (const child of [].concat(children)) if (child !== null && child !== undefined) node.append(child);
  return node;
}

function td(text, cls, title) {
  return el('td', {text: text === null || text === undefined ? '' : String(text), class: cls, title});
}

function setText(sel, text) {
  const node = typeof sel === 'string' ? $(sel) : sel;
  if (node) node.textContent = text === null || text === undefined ? '' : String(text);
}

function kvLine(container, pairs) {
  container.replaceChildren(...pairs.filter(([, v]) => v !== undefined && v !== null && v !== '')
    .map(([k, v]) => el('span', {class: 'kv'}, [el('span', {class: 'k', text: k}), el('span', {class: 'v', text: String(v)})])));
}

async function getJson(url) {
  const response = await fetch(url, {cache: 'no-store'});
  if (!response.ok) throw new Error(`${url}: HTTP ${response.status}`);
  return response.json();
}

function severityIndex(sev) {
  const i = SEVERITIES.indexOf(String(sev || '').toUpperCase());
  return i < 0 ? 1 : i;
}

// ---------------------------------------------------------------------------------------------------
// Token and routing. The fragment is "#token=T&page=P" (both optional) or a bare "#P". A token read
// from the fragment goes to sessionStorage and is removed from the address bar.

function loadToken() {
  try { return sessionStorage.getItem(TOKEN_KEY) || ''; } catch (e) { return ''; }
}

function setToken(token) {
  state.token = (token || '').trim();
  try {
    if (state.token) sessionStorage.setItem(TOKEN_KEY, state.token);
    else sessionStorage.removeItem(TOKEN_KEY);
  } catch (e) { /* storage unavailable: keep the token in memory only */ }
  updateCommandControls();
}

function parseHash() {
  const raw = location.hash.replace(/^#/, '');
  if (raw && !raw.includes('=')) return {page: raw, token: null};
  const params = new URLSearchParams(raw);
  return {page: params.get('page') || '', token: params.get('token')};
}

function onHashChange() {
  const hash = parseHash();
  const page = PAGES.includes(hash.page) ? hash.page : state.page;
  if (hash.token !== null) {
    setToken(hash.token);
    history.replaceState(null, '', `${location.pathname}${location.search}#page=${page}`);
  }
  showPage(page);
}

function showPage(page) {
  state.page = page;
  for (const p of PAGES) $(`#page-${p}`).hidden = p !== page;
  for (const a of $$('#tabs a')) a.classList.toggle('active', a.dataset.page === page);
  const slot = $(`#page-${page} .command-slot`);
  const panel = $('#command-panel');
  panel.hidden = !slot;
  if (slot) slot.append(panel);
  if (page === 'campaign') startCampaignPolling(); else stopCampaignPolling();
  if (page === 'episode') { resizePlots(); scheduleLidarDraw(); }
}

// ---------------------------------------------------------------------------------------------------
// Synchronisation: a snapshot from /api/state, then stream events applied incrementally. Stream
// events that arrive while a snapshot is being fetched are queued and applied after it.

async function resync() {
  if (state.syncing) { state.syncAgain = true; return; }
  state.syncing = true;
  do {
    state.syncAgain = false;
    try {
      applySnapshot(await getJson('/api/state'));
    } catch (e) {
      console.warn('sm-ground console: state fetch failed', e);
      await sleep(2000);
      state.syncAgain = true;
    }
  } while (state.syncAgain);
  state.syncing = false;
  for (const [type, data] of state.queue.splice(0)) applyStreamEvent(type, data);
}

function connectStream() {
  const source = new EventSource('/api/stream');
  source.onopen = () => { setConn(true); resync(); };
  source.onerror = () => {
    setConn(false);
    if (source.readyState === EventSource.CLOSED) setTimeout(connectStream, 3000);
  };
  for (const type of STREAM_EVENTS) source.addEventListener(type, ev => onStreamMessage(type, ev.data));
}

function setConn(live) {
  const conn = $('#conn');
  conn.textContent = live ? 'live' : 'reconnecting';
  conn.dataset.state = live ? 'live' : 'down';
}

function onStreamMessage(type, raw) {
  let data;
  try { data = JSON.parse(raw); } catch (e) { return; }
  if (type === 'reset') { state.queue.length = 0; resync(); return; }
  if (state.syncing) {
    state.queue.push([type, data]);
    if (state.queue.length > MAX_QUEUE) state.queue.shift();
    return;
  }
  applyStreamEvent(type, data);
}

const STREAM_HANDLERS = {
  heartbeat: data => upsertComponent(data),
  event: data => addEvent(data),
  episode: data => onEpisodeHeader(data),
  step: data => onStep(data),
  verdict: data => onVerdict(data),
  mutation: data => onMutation(data),
  ledger: data => { state.ledger = data; renderLedger(); },
  frame: data => { state.frame = data; onFrame(); },
  lidar: data => { state.lidar = data; scheduleLidarDraw(); },
  command: data => upsertCommand(data),
  operator: data => { state.operator = data; renderOperator(); },
  link: data => { state.link = data; renderLink(); },
};

function applyStreamEvent(type, data) {
  const handler = STREAM_HANDLERS[type];
  if (!handler || !data) return;
  try { handler(data); } catch (e) { console.error(`sm-ground console: ${type} event`, e); }
}

function applySnapshot(snap) {
  state.ground = snap.ground || null;
  renderGround();
  applyComponents(snap.components || []);
  applyEvents(snap.events || []);
  applyEpisode(snap.episode || null);
  state.ledger = snap.ledger || null;
  renderLedger();
  state.frame = snap.frame || null;
  onFrame();
  state.lidar = snap.lidar || null;
  scheduleLidarDraw();
  applyCommands(snap.commands || []);
  state.operator = snap.operator || null;
  renderOperator();
  state.link = snap.link || null;
  renderLink();
}

// The link to the vehicle, as sm-ground sees it: down while no component's heartbeat comes (a gap
// open since its last one), and each gap with what came late once the link was back.
function renderLink() {
  const link = state.link || {state: 'unknown', gaps: []};
  const badge = $('#link-badge');
  const gaps = link.gaps || [];
  const open = link.state === 'down' && gaps.length ? gaps[gaps.length - 1] : null;
  badge.hidden = !open;
  if (open) badge.textContent = `vehicle link down since ${new Date(open.from_ns / 1e6).toISOString().slice(11, 19)} UTC`;
  const rows = gaps.map(g => {
    const from = new Date(g.from_ns / 1e6).toISOString().slice(11, 19);
    const late = Object.entries(g.caught_up || {}).map(([t, n]) => `${t} ${n}`).join(', ');
    return g.to_ns === null ? `${from} (open)` : `${from} ${g.duration_s.toFixed(1)} s${late ? ` (late: ${late})` : ''}`;
  });
  setText('#link-gaps', rows.length ? `link gaps: ${rows.join(' · ')}` : 'link gaps: none');
}

// ---------------------------------------------------------------------------------------------------
// Top bar: ground info, clock, episode mini status

function renderGround() {
  const g = state.ground || {};
  kvLine($('#ground-info'), [
    ['DDS domain', g.domain], ['vendor', g.vendor], ['recording', g.recording || 'off'],
    ['campaign db', g.campaign ? 'yes' : 'no'], ['commands', g.commands_enabled === false ? 'disabled' : 'enabled'],
  ]);
  updateCommandControls();
}

function tickClock() {
  setText('#clock', new Date().toISOString().slice(11, 19) + ' UTC');
}

function renderEpisodeMini() {
  const ep = state.episode;
  const mini = $('#ep-mini');
  mini.textContent = ep ? `${ep.episode_id || '?'} · ${ep.state || '?'} · step ${ep.step ?? 0}` : 'no episode';
  mini.dataset.state = ep ? ep.state || '' : '';
}

// ---------------------------------------------------------------------------------------------------
// System page: components

function applyComponents(list) {
  state.components.clear();
  $('#components tbody').replaceChildren();
  for (const c of list) upsertComponent(c);
}

function upsertComponent(c) {
  if (!c || !c.name) return;
  state.components.set(c.name, {data: c, recvAt: performance.now()});
  let row = componentRow(c.name);
  if (!row) row = insertComponentRow(c.name);
  fillComponentRow(row, c);
  row.dataset.beats = String((Number(row.dataset.beats) || 0) + 1);   // heartbeats received (tests use it)
  tickAges();
  renderComponentNames();
}

function componentRow(name) {
  return $$('#components tbody tr').find(tr => tr.dataset.component === name) || null;
}

function insertComponentRow(name) {
  const row = el('tr', {data: {component: name}});
  const tbody = $('#components tbody');
  const after = $$('tr', tbody).find(tr => tr.dataset.component > name);
  tbody.insertBefore(row, after || null);
  return row;
}

function fillComponentRow(row, c) {
  const counters = Object.entries(c.counters || {}).map(([k, v]) => `${k}=${v}`)
    .concat(Object.entries(c.telemetry || {}).map(([k, t]) => `${k}=${fmtNum(t.value)}${t.unit ? ' ' + t.unit : ''}`))
    .join(' ');
  row.replaceChildren(
    td(c.name, 'name'), td(c.type, 'dim'), td(c.process), td(c.pid, 'num'),
    td(c.state, `comp-state state-${String(c.state || '').toUpperCase()}`),
    td('', 'num hb-age'), td(fmtNum(c.uptime_s), 'num uptime'), td(c.restarts, 'num'),
    td(c.commands_accepted, 'num'), td(c.commands_rejected, 'num'), td(c.events_emitted, 'num'),
    td(c.errors, c.errors > 0 ? 'num bad' : 'num'), td(counters, 'counters mono'));
}

// The heartbeat age shown grows on the client from the receive time of the last heartbeat.
function componentAge(rec) {
  const base = isNum(rec.data.heartbeat_age_s) ? rec.data.heartbeat_age_s : 0;
  return base + (performance.now() - rec.recvAt) / 1000;
}

function tickAges() {
  let silentCount = 0;
  for (const row of $$('#components tbody tr')) {
    const rec = state.components.get(row.dataset.component);
    if (!rec) continue;
    const age = componentAge(rec);
    const silent = rec.data.silent === true || age > SILENT_AFTER_S;
    const cell = $('.hb-age', row);
    cell.dataset.age = age.toFixed(2);
    cell.textContent = silent ? `SILENT ${age.toFixed(1)}` : age.toFixed(1);
    row.classList.toggle('silent', silent);
    if (silent) silentCount++;
  }
  const n = state.components.size;
  setText('#components-summary', `${n} component${n === 1 ? '' : 's'}${silentCount ? `, ${silentCount} SILENT` : ''}`);
}

function renderComponentNames() {
  const names = ['*', ...Array.from(state.components.keys()).sort()];
  $('#component-names').replaceChildren(...names.map(n => el('option', {value: n})));
}

// ---------------------------------------------------------------------------------------------------
// Events page

function eventKey(e) {
  return `${e.stamp_ns}|${e.source}|${e.id}|${e.subject}|${e.message}`;
}

function applyEvents(list) {
  state.eventKeys.clear();
  $('#events tbody').replaceChildren();
  for (const e of list.slice(-MAX_EVENTS)) addEvent(e);
}

function addEvent(e) {
  const key = eventKey(e);
  if (state.eventKeys.has(key)) return;
  state.eventKeys.add(key);
  const sev = String(e.severity || 'INFO').toUpperCase();
  const row = el('tr', {class: `sev-${sev}`, data: {severity: sev}}, [
    td(fmtTime(e.stamp_ns), 'mono'), td(sev, 'sev'), td(e.source), td(e.id, 'mono'),
    td(e.subject), td(e.message, 'msg'),
  ]);
  row.dataset.key = key;
  row.hidden = severityIndex(sev) < severityIndex($('#severity-filter').value);
  const tbody = $('#events tbody');
  tbody.prepend(row);
  while (tbody.rows.length > MAX_EVENTS) {
    const last = tbody.lastElementChild;
    state.eventKeys.delete(last.dataset.key);
    last.remove();
  }
  renderEventsSummary();
}

function applySeverityFilter() {
  const min = severityIndex($('#severity-filter').value);
  for (const row of $$('#events tbody tr')) row.hidden = severityIndex(row.dataset.severity) < min;
  renderEventsSummary();
}

function renderEventsSummary() {
  const rows = $$('#events tbody tr');
  const shown = rows.filter(r => !r.hidden).length;
  setText('#events-summary', `${rows.length} kept, ${shown} shown, newest first`);
}

// ---------------------------------------------------------------------------------------------------
// Episode page: header, steps, verdict, route, mutations, ledger

function applyEpisode(ep) {
  state.steps.clear();
  state.mutations = [];
  $('#steps tbody').replaceChildren();
  if (!ep) { state.episode = null; renderEpisode(); return; }
  const {steps, mutations, ...header} = ep;
  state.episode = header;
  for (const s of steps || []) state.steps.set(s.step, s);
  state.mutations = mutations || [];
  renderAllSteps();
  renderEpisode();
}

function onEpisodeHeader(ep) {
  const current = state.episode;
  if (current && ep.episode_id && ep.episode_id !== current.episode_id) {
    state.steps.clear();
    state.mutations = [];
    $('#steps tbody').replaceChildren();
    renderAllSteps();
    state.episode = null;
  }
  const {steps, mutations, ...header} = ep;
  state.episode = {...(state.episode || {}), ...header};
  renderEpisode();
}

function belongsToEpisode(data) {
  if (!state.episode || (data.episode_id && data.episode_id !== state.episode.episode_id)) {
    resync();   // an episode this page does not know yet: take a fresh snapshot
    return false;
  }
  return true;
}

function onStep(data) {
  if (!belongsToEpisode(data)) return;
  const {episode_id, ...step} = data;
  state.steps.set(step.step, step);
  upsertStepRow(step);
  if (isNum(step.step) && step.step > (state.episode.step || 0)) state.episode.step = step.step;
  renderEpisodeHeader();
  schedulePlotUpdate();
}

function onVerdict(data) {
  if (!belongsToEpisode(data)) return;
  const {episode_id, ...verdict} = data;
  state.episode.verdict = verdict;
  renderVerdict();
}

function onMutation(data) {
  if (!belongsToEpisode(data)) return;
  const {episode_id, ...mutation} = data;
  state.mutations.push(mutation);
  renderMutations();
}

function renderEpisode() {
  renderEpisodeHeader();
  renderRoute();
  renderVerdict();
  renderMutations();
  schedulePlotUpdate();
}

function renderEpisodeHeader() {
  const ep = state.episode;
  $('#ep-none').hidden = !!ep;
  setText('#ep-id', ep?.episode_id);
  setText('#ep-task', ep?.task);
  setText('#ep-satellite', ep?.satellite);
  setText('#ep-mode', ep?.mode);
  setText('#ep-condition', ep?.condition || (ep ? '—' : ''));
  setText('#ep-step', ep ? ep.step ?? 0 : '');
  setText('#ep-failure', ep?.failure);
  const pill = $('#episode-state');
  pill.textContent = ep?.state || '';
  pill.dataset.state = ep?.state || '';
  const summary = ep && ep.summary && typeof ep.summary === 'object' ? ep.summary : {};
  kvLine($('#ep-summary'), Object.entries(summary).map(([k, v]) => [k, typeof v === 'object' ? compactJson(v) : v]));
  renderEpisodeMini();
  setText('#steps-summary', `${state.steps.size} step${state.steps.size === 1 ? '' : 's'}` +
    (state.steps.size > MAX_STEPS ? `, last ${MAX_STEPS} shown` : '') + ', newest first');
}

function renderLedger() {
  const l = state.ledger;
  if (!l) { setText('#ledger', '—'); return; }
  const budget = isNum(l.budget) && l.budget > 0 ? ` / ${fmtNum(l.budget, 2)}` : '';
  setText('#ledger', `${fmtNum(l.used, 2)}${budget} ${l.unit || ''} · ${l.motions ?? 0} motions`);
}

function stepRow(step) {
  const reasoning = String(step.reasoning || '');
  const excerpt = reasoning.length > 160 ? `${reasoning.slice(0, 160)}…` : reasoning;
  const dv = isNum(step.delta_v_used) ? `${fmtNum(step.delta_v_used, 2)} ${step.delta_v_unit || ''}` : '—';
  return el('tr', {data: {step: step.step}, class: step.tool_ok === false ? 'tool-failed' : null}, [
    td(step.step, 'num'), td(step.tool, 'mono tool'), td(compactJson(step.arguments), 'mono args'),
    td(step.result, 'result'), td(excerpt, 'reasoning', reasoning),
    td(fmtNum(step.range_m, 2), 'num'), td(dv, 'num'), td(fmtNum(step.model_latency_s, 2), 'num'),
    td(step.tool_ok === false ? 'FAIL' : 'ok', step.tool_ok === false ? 'bad' : 'good'),
  ]);
}

// Steps are listed newest first, like the event log, so the latest step is always in view.
const stepRows = new Map();   // step number -> its <tr>

function upsertStepRow(step) {
  const tbody = $('#steps tbody');
  const row = stepRow(step);
  const existing = stepRows.get(step.step);
  const top = tbody.firstElementChild;
  if (existing) existing.replaceWith(row);
  else if (!top || Number(top.dataset.step) < step.step) tbody.prepend(row);
  else tbody.insertBefore(row, $$('tr', tbody).find(tr => Number(tr.dataset.step) < step.step) || null);
  stepRows.set(step.step, row);
  while (tbody.rows.length > MAX_STEPS) {
    stepRows.delete(Number(tbody.lastElementChild.dataset.step));
    tbody.lastElementChild.remove();
  }
}

function sortedSteps() {
  return Array.from(state.steps.values()).sort((a, b) => a.step - b.step);
}

function renderAllSteps() {
  const rows = sortedSteps().slice(-MAX_STEPS).reverse().map(stepRow);
  stepRows.clear();
  for (const row of rows) stepRows.set(Number(row.dataset.step), row);
  $('#steps tbody').replaceChildren(...rows);
}

function skillChips(names, cls, label) {
  return (names || []).map(n => el('span', {class: `chip ${cls}`}, label ? [el('b', {text: label}), ` ${n}`] : n));
}

function renderRoute() {
  const box = $('#route');
  const r = state.episode?.route;
  if (!r) { box.replaceChildren(el('div', {class: 'note', text: 'no route yet'})); return; }
  const line = (label, chips) => el('div', {class: 'route-line'},
    [el('span', {class: 'lbl', text: label}), ...(chips.length ? chips : [el('span', {class: 'dim', text: '—'})])]);
  box.replaceChildren(...[
    line('task skill', r.task_skill ? skillChips([r.task_skill], 'task') : []),
    line('helpers', skillChips(r.helper_skills, 'helper')),
    line('mode skills', skillChips(r.mode_skills, 'mode')),
    line('learned', skillChips(r.learned_skills, 'learned', 'learned')),
    r.tool_profile ? line('tools', [el('span', {class: 'chip', text: r.tool_profile})]) : null,
    el('div', {class: 'route-reason', text: `${r.reason || ''}${r.fallback_used ? ' (fallback route used)' : ''}`}),
    r.error ? el('div', {class: 'bad small', text: `routing error: ${r.error}`}) : null,
  ].filter(Boolean));
}

function renderVerdict() {
  const box = $('#verdict');
  const v = state.episode?.verdict;
  if (!v) { box.replaceChildren(el('div', {class: 'note', text: 'no verdict yet'})); return; }
  box.dataset.success = v.success ? 'true' : 'false';
  const head = el('div', {class: `verdict-head ${v.success ? 'good' : 'bad'}`,
                         text: v.success ? 'SUCCESS' : `FAILURE: ${v.failure || 'unknown'}`});
  const rows = [
    ['detail', v.detail], ['steps', v.steps],
    ['final surface distance', isNum(v.final_surface_distance_m) ? `${fmtNum(v.final_surface_distance_m, 2)} m` : '—'],
    ['delta-v used', isNum(v.delta_v_used) ? `${fmtNum(v.delta_v_used, 2)} ${v.delta_v_unit || ''}` : '—'],
  ];
  if (isNum(v.inspection_score)) rows.push(['inspection score', fmtNum(v.inspection_score, 3)]);
  box.replaceChildren(head, el('dl', {class: 'kv-grid'},
    rows.flatMap(([k, val]) => [el('dt', {text: k}), el('dd', {text: val ?? ''})])));
}

function renderMutations() {
  const list = $('#mutations');
  if (!state.mutations.length) { list.replaceChildren(el('li', {class: 'note', text: 'no skill mutations'})); return; }
  list.replaceChildren(...state.mutations.map(m => el('li', {class: m.applied ? 'applied' : 'not-applied'}, [
    el('span', {class: 'chip', text: m.action || '?'}),
    el('b', {text: ` ${m.skill_name || '?'} v${m.version ?? '?'}`}),
    m.parent ? el('span', {class: 'dim', text: ` from ${m.parent}`}) : null,
    el('span', {class: m.gate_result === 'passed' ? 'good' : 'warn-text', text: ` gate ${m.gate_result || '?'}`}),
    el('span', {class: 'dim', text: m.applied ? ' · applied' : ' · not applied'}),
    m.reason ? el('div', {class: 'dim small', text: m.reason}) : null,
  ])));
}

// ---------------------------------------------------------------------------------------------------
// Camera frame: reloaded from /api/frame?seq=N, at most 5 times a second (the latest seq wins)

const camera = {timer: null, lastLoad: 0, wantedSeq: null, shownSeq: null};

function onFrame() {
  const f = state.frame;
  setText('#frame-info', f ? `#${f.seq} ${f.width}×${f.height} ${f.encoding || ''} ${f.name || ''}` : '');
  if (!f) { $('#camera-none').hidden = false; return; }
  camera.wantedSeq = f.seq;
  if (camera.timer) return;
  const wait = Math.max(0, camera.lastLoad + FRAME_MIN_INTERVAL_MS - performance.now());
  camera.timer = setTimeout(loadFrame, wait);
}

function loadFrame() {
  camera.timer = null;
  if (camera.wantedSeq === camera.shownSeq) return;
  camera.lastLoad = performance.now();
  camera.shownSeq = camera.wantedSeq;
  $('#camera').src = `/api/frame?seq=${encodeURIComponent(camera.wantedSeq)}`;
}

function onCameraLoad(ok) {
  $('#camera-none').hidden = ok;
  $('#camera').classList.toggle('broken', !ok);
}

// ---------------------------------------------------------------------------------------------------
// LiDAR top view: x forward (up the canvas), y right; rings every 5 m; scaled to the farthest point

let lidarPending = false;

function scheduleLidarDraw() {
  if (lidarPending) return;
  lidarPending = true;
  requestAnimationFrame(() => { lidarPending = false; drawLidar(); });
}

function sizeCanvas(canvas) {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
  }
  const ctx = canvas.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  return {ctx, w, h};
}

function lidarPoints() {
  const pts = state.lidar && Array.isArray(state.lidar.points) ? state.lidar.points : [];
  return pts.filter(p => Array.isArray(p) && isNum(p[0]) && isNum(p[1]));
}

function drawLidar() {
  const canvas = $('#lidar');
  if (!canvas.clientWidth) return;   // page hidden
  const {ctx, w, h} = sizeCanvas(canvas);
  const pts = lidarPoints();
  const farthest = pts.reduce((m, [x, y]) => Math.max(m, Math.hypot(x, y)), 0);
  const maxRange = Math.max(RING_STEP_M, Math.ceil(farthest / RING_STEP_M) * RING_STEP_M);
  const cx = w / 2, cy = h / 2;
  const scale = (Math.min(w, h) / 2 - 14) / maxRange;
  ctx.fillStyle = '#05080c';
  ctx.fillRect(0, 0, w, h);
  drawRings(ctx, cx, cy, scale, maxRange);
  drawPoints(ctx, pts, cx, cy, scale);
  drawOwnship(ctx, cx, cy);
  const total = state.lidar && isNum(state.lidar.total_points) && state.lidar.total_points > pts.length
    ? ` of ${state.lidar.total_points}` : '';
  setText('#lidar-info', state.lidar ? `${pts.length}${total} pts, rings ${RING_STEP_M} m, ${maxRange} m max` : 'no scan yet');
}

function drawRings(ctx, cx, cy, scale, maxRange) {
  const rings = maxRange / RING_STEP_M;
  const labelEvery = Math.max(1, Math.ceil(rings / 5));
  ctx.lineWidth = 1;
  ctx.font = '10px ui-monospace, "DejaVu Sans Mono", monospace';
  ctx.fillStyle = '#5f7486';
  for (let i = 1; i <= rings; i++) {
    const r = i * RING_STEP_M * scale;
    ctx.strokeStyle = i % labelEvery === 0 ? '#2a3a4a' : '#18222d';
    ctx.beginPath();
    ctx.arc(cx, cy, r, 0, 2 * Math.PI);
    ctx.stroke();
    if (i % labelEvery === 0) ctx.fillText(`${i * RING_STEP_M} m`, cx + 3, cy - r + 11);
  }
  ctx.strokeStyle = '#1f2c38';
  ctx.beginPath();
  ctx.moveTo(cx, cy - maxRange * scale); ctx.lineTo(cx, cy + maxRange * scale);
  ctx.moveTo(cx - maxRange * scale, cy); ctx.lineTo(cx + maxRange * scale, cy);
  ctx.stroke();
  ctx.fillText('+x fwd', cx + 4, 12);
  ctx.fillText('+y', cx + maxRange * scale - 16, cy - 4);
}

function drawPoints(ctx, pts, cx, cy, scale) {
  ctx.fillStyle = '#4fd1ff';
  for (const [x, y] of pts) ctx.fillRect(cx + y * scale - 1.5, cy - x * scale - 1.5, 3, 3);
}

function drawOwnship(ctx, cx, cy) {
  ctx.fillStyle = '#ffb74d';
  ctx.beginPath();
  ctx.moveTo(cx, cy - 7); ctx.lineTo(cx - 5, cy + 5); ctx.lineTo(cx + 5, cy + 5);
  ctx.closePath();
  ctx.fill();
}

// ---------------------------------------------------------------------------------------------------
// Plots (uPlot): range per step, delta-v per step, campaign success rate per group

const plots = {distance: null, dv: null, dvUnit: null, campaign: null, campaignGroups: [], pending: false};
const AXIS_STYLE = {stroke: '#8ea3b5', grid: {stroke: '#1c2733', width: 1}, ticks: {stroke: '#2a3a4a', width: 1},
                    font: '11px system-ui, sans-serif', labelFont: '11px system-ui, sans-serif'};
const PLOT_HEIGHT = 180;

function havePlotLib() { return typeof window.uPlot === 'function'; }

function plotWidth(container) { return Math.max(200, container.clientWidth - 4); }

function linePlot(container, yLabel, color) {
  const opts = {
    width: plotWidth(container), height: PLOT_HEIGHT,
    scales: {x: {time: false}},
    legend: {show: false},
    cursor: {points: {size: 6}},
    series: [{label: 'step'}, {label: yLabel, stroke: color, width: 1.5, spanGaps: false,
                               points: {show: true, size: 4, fill: color}}],
    axes: [{...AXIS_STYLE, label: 'step'}, {...AXIS_STYLE, label: yLabel, size: 56}],
  };
  return new uPlot(opts, [[], []], container);
}

function dvUnit() {
  const withUnit = sortedSteps().find(s => s.delta_v_unit);
  return (withUnit && withUnit.delta_v_unit) || (state.ledger && state.ledger.unit) || 'm/s';
}

function ensureEpisodePlots() {
  if (!havePlotLib()) return false;
  const unit = dvUnit();
  if (!plots.distance) plots.distance = linePlot($('#plot-distance'), 'range (m)', '#4fd1ff');
  if (!plots.dv || plots.dvUnit !== unit) {
    if (plots.dv) plots.dv.destroy();
    plots.dv = linePlot($('#plot-dv'), `delta-v used (${unit})`, '#ffb74d');
    plots.dvUnit = unit;
  }
  return true;
}

function schedulePlotUpdate() {
  if (plots.pending) return;
  plots.pending = true;
  setTimeout(() => { plots.pending = false; updateEpisodePlots(); }, 250);
}

function updateEpisodePlots() {
  if (!ensureEpisodePlots()) return;
  const steps = sortedSteps();
  const x = steps.map(s => s.step);
  plots.distance.setData([x, steps.map(s => (isNum(s.range_m) ? s.range_m : null))]);
  plots.dv.setData([x, steps.map(s => (isNum(s.delta_v_used) ? s.delta_v_used : null))]);
}

function resizePlots() {
  const pairs = [[plots.distance, '#plot-distance'], [plots.dv, '#plot-dv'], [plots.campaign, '#plot-campaign']];
  for (const [plot, sel] of pairs) {
    const container = $(sel);
    if (plot && container.clientWidth) plot.setSize({width: plotWidth(container), height: PLOT_HEIGHT});
  }
}

function campaignPlot(container) {
  const groupName = i => (plots.campaignGroups[i] ? plots.campaignGroups[i].group : '');
  const opts = {
    width: plotWidth(container), height: PLOT_HEIGHT + 60,
    padding: [10, 60, 0, 0],
    legend: {show: false},
    scales: {x: {time: false, range: () => [-0.5, Math.max(0.5, plots.campaignGroups.length - 0.5)]},
             y: {range: [0, 100]}},
    series: [{label: 'group', value: (u, i) => groupName(i)},
             {label: 'success %', stroke: '#66bb6a', fill: 'rgba(102,187,106,0.35)', width: 1,
              paths: uPlot.paths.bars({size: [0.6, 60]}), points: {show: false}}],
    axes: [{...AXIS_STYLE, splits: () => plots.campaignGroups.map((g, i) => i),
            values: (u, splits) => splits.map(groupName), rotate: -30, size: 90, gap: 4},
           {...AXIS_STYLE, label: 'success %', size: 50}],
  };
  return new uPlot(opts, [[], []], container);
}

function updateCampaignPlot(groups) {
  if (!havePlotLib()) return;
  plots.campaignGroups = groups;
  if (!plots.campaign) plots.campaign = campaignPlot($('#plot-campaign'));
  plots.campaign.setData([groups.map((g, i) => i), groups.map(g => (isNum(g.success_rate) ? g.success_rate * 100 : null))]);
}

// ---------------------------------------------------------------------------------------------------
// Truth (referee only): polled from /api/state?truth=1 while the toggle is on

let truthTimer = null;

function onTruthToggle() {
  const on = $('#show-truth').checked;
  $('#truth').hidden = !on;
  clearInterval(truthTimer);
  truthTimer = null;
  if (on) { pollTruth(); truthTimer = setInterval(pollTruth, TRUTH_POLL_MS); }
}

async function pollTruth() {
  try {
    const snap = await getJson('/api/state?truth=1');
    renderTruth(snap.truth);
  } catch (e) {
    setText('#truth-body', `truth unavailable: ${e.message}`);
  }
}

function renderTruth(truth) {
  const body = $('#truth-body');
  if (!truth) { body.replaceChildren(el('div', {class: 'note', text: 'no truth available'})); return; }
  const units = {distance_m: 'm', surface_distance_m: 'm', azimuth_deg: '°', elevation_deg: '°'};
  const rows = Object.entries(truth).filter(([k]) => k !== 'label').map(([k, v]) =>
    [k, k === 'stamp_ns' ? fmtTime(v) : isNum(v) ? `${Number.isInteger(v) ? v : v.toFixed(3)}${units[k] ? ' ' + units[k] : ''}` : compactJson(v)]);
  body.replaceChildren(el('dl', {class: 'kv-grid'}, rows.flatMap(([k, v]) => [el('dt', {text: k}), el('dd', {text: v})])));
}

// ---------------------------------------------------------------------------------------------------
// Commands: POST /api/command with the token; the ack arrives as a "command" stream event

function commandsAllowed() {
  return !!state.token && !(state.ground && state.ground.commands_enabled === false);
}

function updateCommandControls() {
  const allowed = commandsAllowed();
  for (const id of ['#cmd-abort', '#cmd-noop', '#cmd-set-param', '#param-target', '#param-name', '#param-value',
                    '#cmd-estop', '#cmd-reset-estop', '#deny-reason', '#cmd-verdict']) {
    $(id).disabled = !allowed;
  }
  renderOperator();
  $('#readonly-badge').hidden = !!state.token;
  $('#cmd-disabled-badge').hidden = !(state.ground && state.ground.commands_enabled === false);
  $('#token-input').placeholder = state.token ? 'token set (paste to replace)' : 'console token';
}

// The operator in the loop: the motion control holds for approval, the e-stop, the verdict form
function pendingMotion() {
  const p = state.operator && state.operator.pending;
  return p && p.length ? p[p.length - 1] : null;
}

function renderOperator() {
  const op = state.operator || {};
  const m = pendingMotion();
  setText($('#pending-motion'), m ? `motion ${m.command_id} waits for approval: ${m.summary} (up to ${fmtNum(m.timeout_s, 0)} s)`
                                  : 'no motion waits for approval');
  $('#pending-motion').classList.toggle('warn-text', !!m);
  const allowed = commandsAllowed();
  $('#cmd-approve').disabled = !allowed || !m;
  $('#cmd-deny').disabled = !allowed || !m;
  const e = op.estop;
  setText($('#estop-state'), !e ? 'e-stop: no control seen' : e.engaged ? `E-STOP ENGAGED: ${e.reason}` : 'e-stop: released');
  $('#estop-state').classList.toggle('bad', !!(e && e.engaged));
  const form = $('#verdict-form');
  form.hidden = !op.awaiting_verdict;
  setText($('#verdict-episode'), op.awaiting_verdict ? `verdict for ${op.awaiting_verdict}:` : '');
}

function onVerdictSubmit(ev) {
  ev.preventDefault();
  const op = state.operator || {};
  if (!op.awaiting_verdict) return;
  const success = $('#verdict-outcome').value === 'success';
  const args = {episode_id: op.awaiting_verdict, success};
  if (!success) {
    const failure = $('#verdict-failure').value.trim();
    if (!failure) { flashInvalid('#verdict-failure'); return; }
    args.failure = failure;
  }
  for (const [sel, key] of [['#verdict-distance', 'distance_m'], ['#verdict-score', 'score']]) {
    const text = $(sel).value.trim();
    if (!text) continue;
    const v = Number(text);
    if (!Number.isFinite(v) || v < 0) { flashInvalid(sel); return; }
    args[key] = v;
  }
  const notes = $('#verdict-notes').value.trim();
  if (notes) args.notes = notes;
  sendCommand('referee', 'operator_verdict', args);
}

function parseParamValue(text) {
  try { return JSON.parse(text); } catch (e) { return text; }
}

function onSetParam(ev) {
  ev.preventDefault();
  const target = $('#param-target').value.trim();
  const name = $('#param-name').value.trim();
  if (!target || !name) { flashInvalid(!target ? '#param-target' : '#param-name'); return; }
  sendCommand(target, 'set_param', {name, value: parseParamValue($('#param-value').value)});
}

function flashInvalid(sel) {
  const node = $(sel);
  node.classList.add('invalid');
  node.focus();
  setTimeout(() => node.classList.remove('invalid'), 1200);
}

async function sendCommand(target, name, args) {
  const localId = `local-${++state.localSeq}`;
  const started = performance.now();
  upsertCommand({correlation_id: localId, target, name, args, origin: 'this console', status: 'pending',
                 sent_ns: Date.now() * 1e6, message: 'sending…', local: true});
  let response, body = {};
  try {
    response = await fetch('/api/command', {
      method: 'POST',
      headers: {'Authorization': 'Bearer ' + state.token, 'Content-Type': 'application/json'},
      body: JSON.stringify({target, name, args}),
    });
    body = await response.json().catch(() => ({}));
  } catch (e) {
    refuseLocal(localId, `network error: ${e.message}`, started);
    return;
  }
  if (response.status === 202 && body.correlation_id !== undefined) adoptCorrelation(localId, String(body.correlation_id), started);
  else refuseLocal(localId, body.error || `HTTP ${response.status}`, started, response.status);
}

function refuseLocal(localId, message, started, httpStatus) {
  const cmd = state.commands.get(localId);
  if (!cmd) return;
  Object.assign(cmd, {status: 'refused', responder: httpStatus ? `sm-ground (HTTP ${httpStatus})` : 'browser',
                      message, client_rtt_ms: performance.now() - started});
  renderCommandRow(cmd);
}

// The POST answered 202 with the correlation id: the row takes that id, unless the stream was faster
// and a row for it already exists, in which case the local row goes.
function adoptCorrelation(localId, id, started) {
  const local = state.commands.get(localId);
  state.commands.delete(localId);
  const row = commandRowFor(localId);
  const known = state.commands.get(id);
  if (known) {
    if (row) row.remove();
    known.client_started = started;
    return;
  }
  Object.assign(local, {correlation_id: id, message: 'sent, waiting for the ack', local: false, client_started: started});
  state.commands.set(id, local);
  if (row) row.dataset.correlation = id;
  renderCommandRow(local);
}

function applyCommands(list) {
  const locals = Array.from(state.commands.values()).filter(c => c.local);
  state.commands.clear();
  $('#commands tbody').replaceChildren();
  for (const c of list) upsertCommand(c);
  for (const c of locals) upsertCommand(c);
}

function upsertCommand(c) {
  if (!c || c.correlation_id === undefined || c.correlation_id === null) return;
  const id = String(c.correlation_id);
  const prev = state.commands.get(id);
  const merged = {...(prev || {}), ...c, correlation_id: id};
  if (prev && prev.client_started && merged.status !== 'pending' && !merged.client_rtt_ms) {
    merged.client_rtt_ms = performance.now() - prev.client_started;
  }
  state.commands.set(id, merged);
  renderCommandRow(merged);
}

function commandRowFor(id) {
  return $$('#commands tbody tr').find(tr => tr.dataset.correlation === id) || null;
}

function roundTripMs(c) {
  if (isNum(c.round_trip_ms) && c.status !== 'pending') return c.round_trip_ms;
  if (isNum(c.ack_ns) && isNum(c.sent_ns) && c.ack_ns >= c.sent_ns) return (c.ack_ns - c.sent_ns) / 1e6;
  if (isNum(c.client_rtt_ms) && c.status !== 'pending') return c.client_rtt_ms;
  return null;
}

// With several responders (a command to "*"), the last one is shown, the others counted, all in the title.
function responderCell(c) {
  const acks = Array.isArray(c.acks) ? c.acks : [];
  const cell = el('td', {title: acks.map(a => `${a.responder}: ${a.accepted ? 'accepted' : 'refused'} ${a.message || ''}`).join('\n') || null},
    [el('span', {class: 'responder', text: c.responder || ''}),
     acks.length > 1 ? el('span', {class: 'dim', text: ` +${acks.length - 1} more`}) : null]);
  if (c.message) cell.append(el('div', {class: 'msg', text: c.message}));
  return cell;
}

function renderCommandRow(c) {
  const status = ['pending', 'accepted', 'refused', 'timeout'].includes(c.status) ? c.status : 'pending';
  const rtt = roundTripMs(c);
  const stacked = (cls, main, mainCls, sub, subCls) => el('td', {class: cls},
    [el('span', {class: mainCls, text: main ?? ''}), sub ? el('div', {class: subCls, text: sub}) : null]);
  const cells = [
    stacked('num', c.local ? '…' : c.correlation_id, 'id', fmtTime(c.sent_ns).slice(0, 8), 'sent'),
    stacked('', c.target, 'mono target', c.origin, 'origin'),
    stacked('', c.name, 'mono name', compactJson(c.args), 'args mono'),
    td(status.toUpperCase(), `cmd-status status-${status}`),
    responderCell(c),
    td(rtt === null ? '' : rtt.toFixed(1), 'num rtt'),
  ];
  let row = commandRowFor(c.correlation_id);
  if (!row) {
    row = el('tr');
    const tbody = $('#commands tbody');
    tbody.prepend(row);
    while (tbody.rows.length > MAX_COMMANDS) tbody.lastElementChild.remove();
  }
  row.dataset.correlation = c.correlation_id;
  row.dataset.status = status;
  row.replaceChildren(...cells);
}

// ---------------------------------------------------------------------------------------------------
// Campaign page: polled from /api/campaign while shown

let campaignTimer = null;

function startCampaignPolling() {
  if (campaignTimer) return;
  refreshCampaign();
  campaignTimer = setInterval(refreshCampaign, CAMPAIGN_POLL_MS);
}

function stopCampaignPolling() {
  clearInterval(campaignTimer);
  campaignTimer = null;
}

async function refreshCampaign() {
  let campaign = null, problem = '';
  try {
    const response = await fetch('/api/campaign', {cache: 'no-store'});
    campaign = await response.json().catch(() => null);
    if (!response.ok) problem = (campaign && campaign.error) || `HTTP ${response.status}`;
  } catch (e) {
    problem = e.message;
  }
  if (!problem) { renderCampaign(campaign); return; }
  $('#campaign-body').hidden = true;
  $('#campaign-note').hidden = false;
  setText('#campaign-note', `campaign database unreadable: ${problem}`);
}

function renderCampaign(c) {
  const available = !!(c && c.available);
  $('#campaign-note').hidden = available;
  $('#campaign-body').hidden = !available;
  if (!available) { setText('#campaign-note', 'no campaign database (start sm-ground with --campaign DIR)'); return; }
  setText('#campaign-name', c.name);
  renderCampaignProgress(c.done || 0, c.total || 0);
  kvLine($('#campaign-stats'), [
    ['success rate', isNum(c.success_rate) ? `${(c.success_rate * 100).toFixed(1)} %` : '—'],
    ['succeeded', c.succeeded], ['failed', c.failed], ['aborted', c.aborted],
  ]);
  const groups = c.groups || [];
  $('#campaign-groups tbody').replaceChildren(...groups.map(campaignGroupRow));
  $('#campaign-recent tbody').replaceChildren(...(c.recent || []).map(campaignRecentRow));
  updateCampaignPlot(groups);
}

function renderCampaignProgress(done, total) {
  const bar = $('#campaign-progress');
  const pct = total > 0 ? Math.min(100, (done / total) * 100) : 0;
  bar.setAttribute('aria-valuenow', done);
  bar.setAttribute('aria-valuemax', total);
  bar.dataset.done = done;
  bar.dataset.total = total;
  $('.fill', bar).style.width = `${pct}%`;
  setText($('.text', bar), `${done} / ${total} episodes (${pct.toFixed(0)} %)`);
}

function campaignGroupRow(g) {
  return el('tr', {data: {group: g.group}}, [
    td(g.group, 'mono'), td(g.episodes, 'num'), td(g.done, 'num'),
    td(isNum(g.success_rate) ? `${(g.success_rate * 100).toFixed(0)} %` : '—', 'num'),
    td(fmtNum(g.mean_steps), 'num'), td(fmtNum(g.mean_delta_v, 2), 'num'),
  ]);
}

function campaignRecentRow(r) {
  const outcome = String(r.outcome || '');
  return el('tr', {}, [
    td(r.episode_id, 'mono'), td(r.group, 'mono'),
    td(outcome, outcome === 'success' ? 'good' : outcome === 'failed' ? 'bad' : 'warn-text'),
    td(r.steps, 'num'), td(fmtNum(r.delta_v, 2), 'num'),
  ]);
}

// ---------------------------------------------------------------------------------------------------
// Wiring

function bindControls() {
  window.addEventListener('hashchange', onHashChange);
  $('#severity-filter').addEventListener('change', applySeverityFilter);
  $('#show-truth').addEventListener('change', onTruthToggle);
  $('#cmd-abort').addEventListener('click', () => sendCommand('agent', 'abort_episode', {}));
  $('#cmd-noop').addEventListener('click', () => sendCommand('*', 'noop', {}));
  $('#param-form').addEventListener('submit', onSetParam);
  $('#cmd-approve').addEventListener('click', () => {
    const m = pendingMotion();
    if (m) sendCommand('control', 'approve_motion', {command_id: m.command_id});
  });
  $('#cmd-deny').addEventListener('click', () => {
    const m = pendingMotion();
    const reason = $('#deny-reason').value.trim();
    if (!m) return;
    if (!reason) { flashInvalid('#deny-reason'); return; }
    sendCommand('control', 'deny_motion', {command_id: m.command_id, reason});
  });
  $('#cmd-estop').addEventListener('click', () => sendCommand('control', 'estop', {reason: 'operator e-stop (console)'}));
  $('#cmd-reset-estop').addEventListener('click', () => sendCommand('control', 'reset_estop', {}));
  $('#verdict-form').addEventListener('submit', onVerdictSubmit);
  $('#token-form').addEventListener('submit', ev => {
    ev.preventDefault();
    setToken($('#token-input').value);
    $('#token-input').value = '';
  });
  $('#camera').addEventListener('load', () => onCameraLoad(true));
  $('#camera').addEventListener('error', () => onCameraLoad(false));
  if (window.ResizeObserver) {
    const observer = new ResizeObserver(() => { resizePlots(); scheduleLidarDraw(); });
    for (const sel of ['#plot-distance', '#plot-dv', '#plot-campaign', '#lidar']) observer.observe($(sel));
  }
}

function start() {
  state.token = loadToken();
  bindControls();
  updateCommandControls();
  onHashChange();
  renderEpisode();
  renderLedger();
  tickClock();
  setInterval(tickAges, AGE_TICK_MS);
  setInterval(tickClock, 1000);
  resync();
  connectStream();
}

start();
})();
