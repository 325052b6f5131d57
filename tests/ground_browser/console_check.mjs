// Drives the sm-ground web console in headless chromium (playwright-core + the system chromium) and
// checks it end to end against a running sm-ground:
//   node tests/ground_browser/console_check.mjs --url http://127.0.0.1:PORT --token TOKEN \
//        [--chromium /usr/bin/chromium] [--timeout-s 60] [--shots DIR] --scenario abort
// Each check is printed as one JSON line {"check":...,"ok":...}; the last line is {"summary":{...}}.
// Exit status: 0 when every check passed, 1 when one failed, 2 on bad usage or no browser.
import {chromium} from 'playwright-core';
import fs from 'node:fs';
import path from 'node:path';

const USAGE = 'usage: console_check.mjs --url URL --token TOKEN [--chromium PATH] [--timeout-s N] [--shots DIR] --scenario abort';
const TERMINAL_STATES = ['SUCCEEDED', 'FAILED', 'ABORTED'];
const COMMAND_CONTROLS = ['cmd-abort', 'cmd-noop', 'cmd-set-param', 'cmd-approve', 'cmd-deny', 'cmd-estop'];
const LAB_CONTROLS = ['cmd-approve', 'cmd-deny', 'cmd-estop'];

function parseArgs(argv) {
  const opts = {chromium: '/usr/bin/chromium', timeoutS: 60, scenario: 'abort', shots: ''};
  const names = {'--url': 'url', '--token': 'token', '--chromium': 'chromium', '--timeout-s': 'timeoutS',
                 '--scenario': 'scenario', '--shots': 'shots'};
  for (let i = 0; i < argv.length; i += 2) {
    const key = names[argv[i]];
    if (!key || argv[i + 1] === undefined) throw new Error(`unknown or incomplete argument ${argv[i]}`);
    opts[key] = argv[i + 1];
  }
  opts.timeoutS = Number(opts.timeoutS);
  if (!opts.url || !opts.token) throw new Error('--url and --token are required');
  if (!Number.isFinite(opts.timeoutS) || opts.timeoutS <= 0) throw new Error('--timeout-s must be a positive number');
  if (opts.scenario !== 'abort') throw new Error(`unknown scenario ${opts.scenario} (known: abort)`);
  opts.url = opts.url.replace(/\/+$/, '');
  return opts;
}

const sleep = ms => new Promise(resolve => setTimeout(resolve, ms));

// ---------------------------------------------------------------------------------------------------
// Check bookkeeping: one JSON line per check, a screenshot of the page when a check fails.

class Checks {
  constructor() { this.results = []; this.page = null; }

  async run(name, fn) {
    const started = Date.now();
    try {
      const details = (await fn()) || {};
      this.print({check: name, ok: true, ms: Date.now() - started, ...details});
      return details;
    } catch (err) {
      const screenshot = await this.screenshot(name);
      this.print({check: name, ok: false, ms: Date.now() - started, error: String(err && err.message || err).split('\n')[0],
                  ...(err.details || {}), screenshot});
      return null;
    }
  }

  print(line) {
    this.results.push(line);
    console.log(JSON.stringify(line));
  }

  async screenshot(name) {
    if (!this.page) return null;
    const file = path.join('/tmp', `console_check-${name}-${process.pid}.png`);
    try { await this.page.screenshot({path: file, fullPage: true, timeout: 10000}); return file; } catch (e) { return null; }
  }

  get failed() { return this.results.filter(r => !r.ok).map(r => r.check); }
}

function fail(message, details) {
  const err = new Error(message);
  err.details = details;
  throw err;
}

async function saveShot(opts, page, name) {
  if (!opts.shots) return;
  fs.mkdirSync(opts.shots, {recursive: true});
  await page.screenshot({path: path.join(opts.shots, `${name}.png`), fullPage: true}).catch(() => {});
}

// ---------------------------------------------------------------------------------------------------
// In-page probes (run with page.evaluate / page.waitForFunction)

async function postCommand(page, authorization) {
  return page.evaluate(async auth => {
    const headers = {'Content-Type': 'application/json'};
    if (auth) headers.Authorization = auth;
    const response = await fetch('/api/command', {method: 'POST', headers,
      body: JSON.stringify({target: 'agent', name: 'noop', args: {}})});
    return {status: response.status, body: await response.text()};
  }, authorization);
}

function componentRows(page) {
  return page.$$eval('#components tr[data-component]', rows => rows.map(r => ({
    name: r.dataset.component,
    age: Number(r.querySelector('.hb-age')?.dataset.age),
    uptime: r.querySelector('.uptime')?.textContent || '',
    beats: Number(r.dataset.beats || 0),
    silent: r.classList.contains('silent'),
  })));
}

function stepInfo(page) {
  return page.evaluate(() => {
    const rows = Array.from(document.querySelectorAll('#steps tr[data-step]'));
    const steps = rows.map(r => Number(r.dataset.step)).filter(Number.isFinite);
    return {count: rows.length, max: steps.length ? Math.max(...steps) : 0,
            state: document.querySelector('#episode-state')?.textContent || ''};
  });
}

// ---------------------------------------------------------------------------------------------------
// Scenario "abort"

async function checkReadOnly(checks, opts, page) {
  const wait = opts.timeoutS * 1000;
  await page.goto(`${opts.url}/#page=episode`, {timeout: wait});
  await page.locator('#readonly-badge').waitFor({state: 'visible', timeout: wait});
  const badge = (await page.locator('#readonly-badge').textContent()).trim();
  if (badge !== 'read-only: no token') fail(`#readonly-badge says "${badge}"`);
  const enabled = await page.$$eval(COMMAND_CONTROLS.map(id => `#${id}`).join(','), nodes => nodes.filter(n => !n.disabled).map(n => n.id));
  if (enabled.length) fail(`command controls enabled without a token: ${enabled.join(' ')}`);
  const noAuth = await postCommand(page, null);
  const wrongAuth = await postCommand(page, `Bearer not-${opts.token}-wrong`);
  const details = {badge, command_controls_disabled: true, post_without_token: noAuth.status, post_wrong_token: wrongAuth.status,
                   body_without_token: noAuth.body.slice(0, 200)};
  if (noAuth.status !== 401 || wrongAuth.status !== 401) fail('a command without the right token did not get 401', details);
  await saveShot(opts, page, 'readonly');
  return details;
}

async function checkSystemLive(checks, opts, page) {
  const wait = opts.timeoutS * 1000;
  await page.goto(`${opts.url}/#token=${encodeURIComponent(opts.token)}&page=system`, {timeout: wait});
  await page.waitForFunction(() => Array.from(document.querySelectorAll('#components tr[data-component] .hb-age'))
    .some(cell => Number(cell.dataset.age) < 3), null, {timeout: wait});
  const badgeHidden = await page.locator('#readonly-badge').isHidden();
  const abortEnabled = await page.locator('#cmd-abort').isEnabled();
  const before = await componentRows(page);
  const details = {components: before.map(r => r.name), fresh: before.filter(r => r.age < 3).map(r => r.name),
                   silent: before.filter(r => r.silent).map(r => r.name), readonly_badge_hidden: badgeHidden,
                   cmd_abort_enabled: abortEnabled,
                   token_in_address_bar: page.url().includes(opts.token)};
  if (!badgeHidden || !abortEnabled) fail('with a token the page is still read-only', details);
  // the operator's controls: approve/deny only while a motion waits (none does here), the e-stop always
  const lab = await page.$$eval(LAB_CONTROLS.map(id => `#${id}`).join(','), nodes => nodes.map(n => ({id: n.id, disabled: n.disabled})));
  const byId = Object.fromEntries(lab.map(b => [b.id, b]));
  details.pending_motion = await page.locator('#pending-motion').textContent();
  if (lab.length !== LAB_CONTROLS.length || !byId['cmd-approve'].disabled || !byId['cmd-deny'].disabled || byId['cmd-estop'].disabled) {
    fail('with no motion waiting, approve/deny must be disabled and the e-stop enabled', {...details, lab});
  }
  await sleep(2500);
  const after = await componentRows(page);
  const changed = after.filter(a => {
    const b = before.find(r => r.name === a.name);
    return b && (a.uptime !== b.uptime || a.beats > b.beats);
  }).map(r => r.name);
  details.changed_after_2_5s = changed;
  if (!changed.length) fail('no component row changed in 2.5 s (heartbeats not applied live)', details);
  await saveShot(opts, page, 'system');
  return details;
}

async function checkEpisodeLive(checks, opts, page) {
  const wait = opts.timeoutS * 1000;
  await page.click('#tabs a[data-page="episode"]');
  await page.locator('#page-episode').waitFor({state: 'visible', timeout: wait});
  const cameraHandle = await page.waitForFunction(() => {
    const img = document.querySelector('#camera');
    return img && img.naturalWidth > 0 ? {width: img.naturalWidth, height: img.naturalHeight, src: img.getAttribute('src')} : null;
  }, null, {timeout: wait});
  const camera = await cameraHandle.jsonValue();
  await page.waitForFunction(() => document.querySelectorAll('#steps tr[data-step]').length >= 1, null, {timeout: wait});
  const first = await stepInfo(page);
  let grew = false, ended = false;
  try {
    await page.waitForFunction(([max, terminal]) => {
      const steps = Array.from(document.querySelectorAll('#steps tr[data-step]')).map(r => Number(r.dataset.step));
      const stateText = document.querySelector('#episode-state')?.textContent || '';
      return Math.max(0, ...steps) > max || terminal.includes(stateText);
    }, [first.max, TERMINAL_STATES], {timeout: wait});
  } catch (e) { /* reported below */ }
  const last = await stepInfo(page);
  grew = last.max > first.max;
  ended = TERMINAL_STATES.includes(last.state);
  const details = {camera, steps_seen: first.count, first_max_step: first.max, last_max_step: last.max,
                   steps_grew: grew, episode_state: last.state};
  if (!grew && !ended) fail('steps did not grow and the episode did not end', details);
  await saveShot(opts, page, 'episode');
  return details;
}

async function checkAbort(checks, opts, page) {
  const wait = opts.timeoutS * 1000;
  const known = await page.$$eval('#commands tr[data-correlation]', rows => rows.map(r => r.dataset.correlation));
  const stateBefore = (await stepInfo(page)).state;
  const clicked = Date.now();
  await page.click('#cmd-abort', {timeout: wait});
  const handle = await page.waitForFunction(knownIds => {
    const rows = Array.from(document.querySelectorAll('#commands tr[data-correlation]'))
      .filter(r => !knownIds.includes(r.dataset.correlation) && r.querySelector('.name')?.textContent === 'abort_episode');
    const done = rows.find(r => r.dataset.status !== 'pending');
    if (!done) return null;
    const text = sel => done.querySelector(sel)?.textContent || '';
    return {correlation_id: done.dataset.correlation, status: done.dataset.status, responder: text('.responder'),
            message: text('.msg'), rtt_ms: Number(text('.rtt')) || null};
  }, known, {timeout: wait});
  const ack = await handle.jsonValue();
  const details = {...ack, click_to_ack_ms: Date.now() - clicked, state_before_abort: stateBefore};
  if (ack.status !== 'accepted') fail(`abort_episode was ${ack.status}: ${ack.message}`, details);
  return details;
}

async function checkAborted(checks, opts, page, stateBefore) {
  const wait = opts.timeoutS * 1000;
  if (TERMINAL_STATES.includes(stateBefore)) fail(`the episode had already ended (${stateBefore}) before the abort`);
  const started = Date.now();
  try {
    await page.waitForFunction(() => document.querySelector('#episode-state')?.textContent === 'ABORTED', null, {timeout: wait});
  } catch (e) {
    fail('#episode-state did not become ABORTED', {episode_state: (await stepInfo(page)).state});
  }
  const verdict = await page.$eval('#verdict', v => v.innerText.replace(/\s+/g, ' ').trim().slice(0, 200));
  await saveShot(opts, page, 'episode-aborted');
  return {episode_state: 'ABORTED', wait_ms: Date.now() - started, verdict};
}

async function scenarioAbort(checks, opts, browser) {
  const context = await browser.newContext({viewport: {width: 1600, height: 1000}});
  context.setDefaultTimeout(opts.timeoutS * 1000);
  context.setDefaultNavigationTimeout(opts.timeoutS * 1000);
  const errors = [];
  const readOnlyPage = await context.newPage();
  readOnlyPage.on('pageerror', e => errors.push(String(e.message)));
  checks.page = readOnlyPage;
  await checks.run('readonly_without_token', () => checkReadOnly(checks, opts, readOnlyPage));
  await readOnlyPage.close();

  const page = await context.newPage();
  page.on('pageerror', e => errors.push(String(e.message)));
  checks.page = page;
  const system = await checks.run('system_live', () => checkSystemLive(checks, opts, page));
  const episode = await checks.run('episode_live', () => checkEpisodeLive(checks, opts, page));
  const abort = await checks.run('abort_accepted', () => checkAbort(checks, opts, page));
  const aborted = abort ? await checks.run('episode_aborted', () => checkAborted(checks, opts, page, abort.state_before_abort))
                        : (checks.print({check: 'episode_aborted', ok: false, error: 'skipped: the abort was not accepted'}), null);
  await checks.run('no_page_errors', async () => {
    if (errors.length) fail(`${errors.length} uncaught page error(s): ${errors[0]}`, {errors: errors.slice(0, 5)});
    return {errors: 0};
  });
  await context.close();
  return {components: system?.components || [], steps_seen: episode?.steps_seen ?? null, steps_grew: episode?.steps_grew ?? null,
          abort_round_trip_ms: abort?.rtt_ms ?? null, abort_click_to_ack_ms: abort?.click_to_ack_ms ?? null,
          final_state: aborted?.episode_state ?? null};
}

// ---------------------------------------------------------------------------------------------------

async function main() {
  let opts;
  try { opts = parseArgs(process.argv.slice(2)); } catch (e) {
    console.error(`console_check: ${e.message}\n${USAGE}`);
    return 2;
  }
  // A hard bound on the whole run, whatever hangs.
  const watchdog = setTimeout(() => {
    console.log(JSON.stringify({check: 'watchdog', ok: false, error: 'the whole run took too long'}));
    process.exit(1);
  }, (opts.timeoutS * 8 + 60) * 1000);
  watchdog.unref();

  let browser;
  try {
    browser = await chromium.launch({executablePath: opts.chromium, headless: true, timeout: opts.timeoutS * 1000,
                                     args: ['--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage']});
  } catch (e) {
    console.log(JSON.stringify({check: 'launch_browser', ok: false, error: String(e.message).split('\n')[0], chromium: opts.chromium}));
    return 2;
  }
  const version = browser.version();
  const checks = new Checks();
  let facts = {};
  try {
    facts = await scenarioAbort(checks, opts, browser);
  } catch (e) {
    checks.print({check: 'scenario', ok: false, error: String(e.message).split('\n')[0]});
  } finally {
    await browser.close().catch(() => {});
  }
  const failed = checks.failed;
  console.log(JSON.stringify({summary: {scenario: opts.scenario, url: opts.url, browser: version,
    checks: checks.results.length, passed: checks.results.length - failed.length, failed, ok: failed.length === 0, ...facts}}));
  return failed.length === 0 ? 0 : 1;
}

process.exitCode = await main();
