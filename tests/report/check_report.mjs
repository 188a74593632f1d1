#!/usr/bin/env node
// Browser test of formation's report.html: opens each page from a file:// URL in headless Chromium
// (Debian's /usr/bin/chromium) through playwright-core, and checks that
//   - the page loads with no console error, no page error and no request that leaves the file;
//   - every figure the kind of report must have is drawn, with the expected number of series, each with
//     data; the figures a plan cannot have are absent;
//   - axes carry units, x-y plots have equal aspect, legends and fonts are readable;
//   - the playback moves the robots (slider and play/pause) and updates the current distance errors;
//   - the scenario (and for a run the summary) tables are filled, with "—" rather than null/NaN;
//   - for a large formation (data.swarm: more robots than the page has series for), that the figures draw
//     the robots that have series and the pairs among them, and that the playback draws every robot from
//     data.swarm as one trace that follows the swarm's frames (setIndex, slider). Such a page's time to
//     become ready is printed, not checked: the checks are of behaviour.
// It saves a PNG screenshot of every figure, and of the whole page, into the output directory.
//
// Usage: node tests/report/check_report.mjs [--out DIR] --kind run|plan FILE.html [[--kind K] FILE.html ...]
//   --kind applies to the files after it. DIR defaults to ./report-screenshots.
// Prints one line per check and "N passed, N failed"; exits 1 if any check failed, 2 on bad usage.

import {createRequire} from 'node:module';
import {existsSync, mkdirSync, mkdtempSync, rmSync, statSync} from 'node:fs';
import {tmpdir} from 'node:os';
import path from 'node:path';
import {fileURLToPath, pathToFileURL} from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const reportDir = path.resolve(here, '../../report');
const CHROMIUM = process.env.FORMATION_CHROMIUM || '/usr/bin/chromium';
const CHROMIUM_ARGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
                       '--disable-background-networking', '--disable-component-update', '--disable-sync'];
const READY_TIMEOUT_MS = 120000;

// ---------------------------------------------------------------------------------------------------------
// Arguments.

function usage(message) {
  console.error('check_report: ' + message);
  console.error('usage: node check_report.mjs [--out DIR] --kind run|plan FILE.html [[--kind K] FILE.html ...]');
  process.exit(2);
}

const jobs = [];
let outDir = path.resolve('report-screenshots');
{
  const argv = process.argv.slice(2);
  let kind = null;
  for (let i = 0; i < argv.length; ++i) {
    const arg = argv[i];
    if (arg === '--out') {
      if (i + 1 >= argv.length) usage('--out needs a directory');
      outDir = path.resolve(argv[++i]);
    } else if (arg === '--kind') {
      kind = argv[++i];
      if (kind !== 'run' && kind !== 'plan') usage('--kind must be "run" or "plan", not ' + JSON.stringify(kind));
    } else if (arg.startsWith('--')) {
      usage('unknown option ' + arg);
    } else {
      if (!kind) usage('give --kind run|plan before ' + arg);
      jobs.push({file: path.resolve(arg), kind: kind});
    }
  }
  if (jobs.length === 0) usage('no report file given');
}

// ---------------------------------------------------------------------------------------------------------
// Checks and their tally.

let passed = 0;
let failed = 0;
function check(ok, name, detail) {
  if (ok) {
    passed += 1;
    console.log('ok - ' + name);
  } else {
    failed += 1;
    console.log('not ok - ' + name + (detail !== undefined ? ': ' + detail : ''));
  }
  return ok;
}
function finish(code) {
  console.log(passed + ' passed, ' + failed + ' failed');
  process.exit(code !== undefined ? code : (failed > 0 ? 1 : 0));
}
function fatal(message) {
  failed += 1;
  console.log('not ok - ' + message);
  finish(1);
}

// ---------------------------------------------------------------------------------------------------------
// Environment: Chromium from Debian's packages, playwright-core from report/node_modules.

const nodeMajor = Number(process.versions.node.split('.')[0]);
if (nodeMajor < 20) {
  fatal('Node.js ' + process.versions.node + ' is too old: playwright-core 1.66 (report/package-lock.json) needs ' +
        'Node.js >= 20');
}
if (!existsSync(CHROMIUM)) {
  fatal(CHROMIUM + ' is missing: the report\'s browser test needs Debian\'s chromium package ' +
        '(run scripts/install-deps.sh, or apt-get install -y chromium)');
}
let chromium;
try {
  const require = createRequire(path.join(reportDir, 'package.json'));
  ({chromium} = require('playwright-core'));
} catch (error) {
  fatal('cannot load playwright-core from ' + path.join(reportDir, 'node_modules') +
        ' (run scripts/install-deps.sh, which runs `npm ci --prefix report`): ' + error.message);
}
for (const job of jobs) {
  if (!existsSync(job.file)) fatal('report file ' + job.file + ' does not exist');
}
mkdirSync(outDir, {recursive: true});

// ---------------------------------------------------------------------------------------------------------
// What each kind of report must hold, computed from the data embedded in the page.

// The robots the figures draw: those with series (a large formation's first ones), else every robot.
function drawnRobots(data) {
  const all = data.robots || [];
  const withSeries = all.filter((r) => (data.series || {})[r]);
  return withSeries.length > 0 && withSeries.length < all.length ? withSeries : all;
}

// The pairs the figures draw: among the drawn robots, those with distance errors.
function drawnPairs(data) {
  const all = data.pairs || [];
  if (drawnRobots(data).length === (data.robots || []).length) return all;
  return all.filter((p) => Array.isArray((data.pair_errors || {})[p.a + '-' + p.b]));
}

// How many robots the figures with a row per robot draw at first: every drawn robot, or for a large
// formation the first 6.
const ROW_FIGURES = ['fig-estimate-errors', 'fig-velocities', 'fig-velocity-compare', 'fig-velocity-errors'];
function rowRobotCount(data) {
  const n = drawnRobots(data).length;
  return n < (data.robots || []).length ? Math.min(6, n) : n;
}

// The scenario's obstacles are one trace, its arena another, in the paths and the playback.
function obstacleTraceCount(data) {
  const scenario = data.scenario || {};
  const arena = scenario.arena || {};
  return ((scenario.obstacles || []).length > 0 ? 1 : 0) + (Array.isArray(arena.min) && Array.isArray(arena.max) ? 1 : 0);
}

function expectedFigures(data, kind, rows) {
  const n = drawnRobots(data).length;
  if (rows === undefined) rows = rowRobotCount(data);
  const pairs = drawnPairs(data).length;
  const anchors = (data.anchors || []).length > 0 ? 1 : 0;
  const run = kind === 'run';
  const estimates = run && drawnRobots(data).some((r) => ((data.series || {})[r] || {}).x_est) ? 1 : 0;
  // A pursuit law's look-ahead points: one marker trace.
  const lookahead = run && drawnRobots(data).some((r) => ((data.series || {})[r] || {}).x_look) ? 1 : 0;
  // Where the safety filters acted: one marker trace on the paths, one bar trace on the safety figure's time axis.
  const marks = run && data.safety && (data.safety.marks || []).length > 0 ? 1 : 0;
  const figures = {
    'fig-paths': n * (run ? 2 : 1) + 1 + 2 + anchors + obstacleTraceCount(data) + marks,
    // With the swarm: the drawn paths (one trace per colour of the page's 8), the leader's planned path and
    // one trace of every robot.
    'fig-playback': obstacleTraceCount(data) +
        (data.swarm ? Math.min(n, 8) + 1 + 1 + estimates + lookahead + anchors
                    : n + 1 + n + estimates + lookahead + anchors),
    'fig-playback-errors': pairs,
    'fig-pair-errors': pairs,
    'fig-velocities': rows * (run ? 6 : 3),
    'fig-angular': n * (run ? 2 : 1),
    'fig-velocity-compare': rows * 2 * (run ? 3 : 2),
    'fig-velocity-errors': rows * 2 * (run ? 2 : 1),
  };
  if (obstacleTraceCount(data) > 0) figures['fig-clearance'] = n * (run ? 2 : 1);
  // The least distance, contact, the filters' distance, and the interventions.
  if (run && data.safety && (data.safety.min_distance_m || []).some(Number.isFinite)) figures['fig-safety'] = 3 + marks;
  if (run) {
    Object.assign(figures, {
      'fig-estimates': 2 * n,
      'fig-estimate-errors': 2 * rows,
      'fig-step-linear': 3,
      'fig-step-angular': 3,
    });
  }
  return figures;
}
const RUN_ONLY = ['fig-estimates', 'fig-estimate-errors', 'fig-step-linear', 'fig-step-angular'];
const EQUAL_ASPECT = ['fig-paths', 'fig-playback', 'fig-estimates'];

// Everything the checks need from a drawn figure, read inside the page.
function inspectFigures() {
  const out = {};
  for (const [id, info] of Object.entries(window.formationReport.figures)) {
    const gd = document.getElementById(id);
    const full = gd._fullLayout || {};
    const axes = {};
    for (const key of Object.keys(full)) {
      if (!/^[xy]axis\d*$/.test(key)) continue;
      const a = full[key];
      const span = Array.isArray(a.range) ? Math.abs(a.range[1] - a.range[0]) : null;
      axes[key] = {title: (a.title && a.title.text) || '', visible: a.visible !== false, length: a._length,
                   span: span, scaleanchor: a.scaleanchor, scaleratio: a.scaleratio, showticklabels: a.showticklabels};
    }
    out[id] = {
      attr: gd.getAttribute('data-series-count'),
      seriesCount: info.seriesCount,
      traces: (gd.data || []).map((t) => {
        const finite = (a) => (Array.isArray(a) ? a.filter((v) => typeof v === 'number' && Number.isFinite(v)).length : 0);
        return {name: t.name, type: t.type, n: Array.isArray(t.x) ? t.x.length : 0, finiteX: finite(t.x), finiteY: finite(t.y)};
      }),
      axes: axes,
      fontSize: full.font ? full.font.size : null,
      showlegend: full.showlegend,
      legendItems: gd.querySelectorAll('.legend .traces').length,
      svgPaths: gd.querySelectorAll('.scatterlayer .trace path.js-line, .scatterlayer .trace path.js-fill').length,
      pointCount: info.pointCount,
      drawnPointCount: info.drawnPointCount,
      hasError: !!gd.querySelector('.error'),
    };
  }
  return out;
}

function robotPositions() {
  const gd = document.getElementById('fig-playback');
  return window.formationReport.playback.robotTraces.map((i) => [gd.data[i].x.slice(), gd.data[i].y.slice()]);
}

function readTable(id) {
  const t = document.getElementById(id);
  return t ? [...t.querySelectorAll('tbody tr')].map((r) => [...r.cells].map((c) => c.textContent)) : null;
}

// ---------------------------------------------------------------------------------------------------------
// One report.

async function checkReport(context, job, index) {
  const name = path.basename(path.dirname(job.file)) + '/' + path.basename(job.file);
  const label = job.kind + ' ' + name;
  const stem = String(index + 1).padStart(2, '0') + '-' + job.kind + '-' + name.replace('/', '-').replace(/\.html$/, '');
  const page = await context.newPage();
  const consoleErrors = [];
  const foreignRequests = [];
  page.on('console', (msg) => { if (msg.type() === 'error') consoleErrors.push(msg.text()); });
  page.on('pageerror', (error) => consoleErrors.push('page error: ' + error.message));
  page.on('request', (request) => {
    const url = request.url();
    if (!/^(file|data|blob|about):/.test(url)) foreignRequests.push(url);
  });

  const started = Date.now();
  await page.goto(pathToFileURL(job.file).href, {waitUntil: 'load', timeout: READY_TIMEOUT_MS});
  try {
    await page.waitForFunction(() => window.formationReport && window.formationReport.ready === true, null,
                               {timeout: READY_TIMEOUT_MS});
  } catch (error) {
    check(false, label + ': the report finished drawing', error.message.split('\n')[0] + '; console: ' + consoleErrors.join(' | '));
    // A full-page screenshot of a 1000-robot page takes tens of seconds on a busy machine.
  await page.screenshot({path: path.join(outDir, stem + '-page.png'), fullPage: true, timeout: READY_TIMEOUT_MS});
    await page.close();
    return;
  }
  const seconds = (Date.now() - started) / 1000;
  const size = statSync(job.file).size;
  const data = await page.evaluate(() => JSON.parse(document.getElementById('formation-data').textContent));
  const opened = 'opens and draws in ' + seconds.toFixed(1) + ' s (' + (size / 1e6).toFixed(1) + ' MB)';
  if (data.swarm) {
    const timings = await page.evaluate(() => window.formationReport.timings);
    console.log('# ' + label + ': ' + (data.robots || []).length + ' robots, ' + opened + '; ms per figure: ' +
                JSON.stringify(timings));
  } else {
    check(seconds < 30, label + ': ' + opened);
  }

  const reportErrors = await page.evaluate(() => window.formationReport.errors.slice());
  check(data.kind === job.kind, label + ': the data say kind "' + job.kind + '"', 'found ' + JSON.stringify(data.kind));
  check(reportErrors.length === 0, label + ': every figure drawn without error', reportErrors.join(' | '));
  if (job.kind === 'run') {
    const overview = await page.evaluate(readTable, 'table-overview');
    const law = (overview || []).find((row) => row[0] === 'tracking law');
    const words = {kanayama: 'Kanayama', pure_pursuit: 'pure pursuit', regulated_pure_pursuit: 'regulated pure pursuit',
                   open_loop: 'open loop'}[data.law];
    check(law !== undefined && words !== undefined && law[1].startsWith(words),
          label + ': the overview names the tracking law (' + data.law + ')', JSON.stringify(law));
  }

  // Figures: presence, series counts, data, axes, aspect, legends.
  const rowRobots = await page.evaluate(() => window.formationReport.rowRobots);
  const wantRows = drawnRobots(data).slice(0, rowRobotCount(data));
  check(JSON.stringify(rowRobots) === JSON.stringify(wantRows),
        label + ': the figures with a row per robot draw ' + (wantRows.length === (data.robots || []).length ? 'every robot'
          : 'the first ' + wantRows.length + ' of ' + (data.robots || []).length), JSON.stringify(rowRobots));
  const figures = await page.evaluate(inspectFigures);
  const expected = expectedFigures(data, job.kind);
  for (const [id, count] of Object.entries(expected)) {
    const f = figures[id];
    if (!check(!!f, label + ': ' + id + ' exists')) continue;
    check(f.traces.length === count && Number(f.attr) === count && f.seriesCount === count,
          label + ': ' + id + ' has ' + count + ' series',
          'drawn ' + f.traces.length + ', data-series-count ' + f.attr + ', registered ' + f.seriesCount);
    const empty = f.traces.filter((t) => t.n === 0 || t.finiteX === 0 || t.finiteY === 0).map((t) => t.name);
    check(empty.length === 0, label + ': ' + id + ' has data in every series', 'empty: ' + empty.join(', '));
    check(f.svgPaths > 0, label + ': ' + id + ' drew lines into its SVG', 'no drawn paths');
    if (f.pointCount > 100000) {
      check(f.drawnPointCount <= 0.9 * f.pointCount && f.traces.every((t) => t.n >= 2),
            label + ': ' + id + ' thins its ' + f.pointCount + ' points (drew ' + f.drawnPointCount + ')');
    }
    const axes = Object.entries(f.axes);
    const yWithoutUnits = axes.filter(([k, a]) => k.startsWith('y') && a.visible && !/\(.+\)/.test(a.title));
    check(yWithoutUnits.length === 0, label + ': ' + id + ' y axes carry units',
          yWithoutUnits.map(([k, a]) => k + ' "' + a.title + '"').join(', '));
    const xWithUnits = axes.filter(([k, a]) => k.startsWith('x') && /\(.+\)/.test(a.title));
    check(xWithUnits.length > 0, label + ': ' + id + ' x axis carries units',
          axes.filter(([k]) => k.startsWith('x')).map(([k, a]) => k + ' "' + a.title + '"').join(', '));
    check(f.fontSize >= 12, label + ': ' + id + ' font size ≥ 12 px', 'font size ' + f.fontSize);
    if (count > 1) {
      check(f.showlegend !== false && f.legendItems > 0, label + ': ' + id + ' shows a legend',
            'showlegend ' + f.showlegend + ', ' + f.legendItems + ' items');
    }
    if ((id === 'fig-paths' || id === 'fig-playback') && ((data.scenario || {}).obstacles || []).length > 0) {
      const name = 'obstacles (' + data.scenario.obstacles.length + ')';
      check(f.traces.some((t) => t.name === name), label + ': ' + id + ' draws the ' + name,
            f.traces.map((t) => t.name).join(', '));
    }
    if (EQUAL_ASPECT.includes(id)) {
      const x = f.axes.xaxis;
      const y = f.axes.yaxis;
      const ratio = (x.length / x.span) / (y.length / y.span);
      check(y.scaleanchor === 'x' && Math.abs(ratio - 1) < 0.02, label + ': ' + id + ' has equal aspect',
            'scaleanchor ' + y.scaleanchor + ', px/m x:y = ' + ratio.toFixed(3));
    }
    check(!f.hasError, label + ': ' + id + ' shows no error message');
  }
  if (job.kind === 'plan') {
    for (const id of RUN_ONLY) check(!figures[id], label + ': a plan has no ' + id);
    check(await page.locator('#summary').count() === 0, label + ': a plan has no summary');
  } else {
    const summaryTables = await page.locator('#summary table').count();
    check(summaryTables > 0, label + ': the summary is shown as tables', summaryTables + ' tables');
    for (const name of ['linear', 'angular']) {
      const rows = await page.evaluate(readTable, 'table-step-' + name);
      check(rows && rows.length === 4, label + ': the ' + name + ' step response has its metrics table',
            JSON.stringify(rows));
    }
  }
  const unexpected = Object.keys(figures).filter((id) => !(id in expected));
  check(unexpected.length === 0, label + ': no unexpected figure', unexpected.join(', '));
  if (wantRows.length < drawnRobots(data).length) await checkRowChooser(page, label, data, job.kind);

  // Tables.
  const scenarioRows = await page.evaluate(readTable, 'table-scenario');
  check(scenarioRows && scenarioRows.length > 0, label + ': the scenario table is filled',
        scenarioRows ? scenarioRows.length + ' rows' : 'missing');
  const badCells = await page.evaluate(() => [...document.querySelectorAll('table td')]
    .map((c) => c.textContent.trim()).filter((t) => /^(null|NaN|undefined|Infinity|-Infinity)$/.test(t)));
  check(badCells.length === 0, label + ': tables show "—", never null/NaN/undefined', badCells.join(', '));
  const planRows = await page.evaluate(readTable, 'table-plan-robots');
  check(planRows && planRows.length === (data.plan && data.plan.robots ? data.plan.robots.length : 0),
        label + ': the plan\'s robots table has one row per robot', JSON.stringify(planRows));
  const violations = (data.plan && data.plan.robots || []).reduce((n, r) => n + ((r.violations || []).length), 0);
  const violationRows = await page.evaluate(readTable, 'table-violations');
  check(violations === 0 ? violationRows === null : violationRows && violationRows.length === violations,
        label + ': every feasibility violation is listed', 'expected ' + violations + ', table ' + JSON.stringify(violationRows));

  // Screenshots of every figure before the playback moves.
  for (const id of Object.keys(figures)) {
    await page.locator('#' + id + '-figure').screenshot({path: path.join(outDir, stem + '-' + id + '.png')});
  }

  // The modebar's "download plot as PNG" works offline, under the page's content security policy.
  const png = await page.evaluate(async () => {
    try {
      return await Plotly.toImage(document.getElementById('fig-paths'), {format: 'png', scale: 2});
    } catch (error) {
      return 'error: ' + error.message;
    }
  });
  check(png.startsWith('data:image/png;base64,') && png.length > 10000, label + ': a figure exports to PNG',
        png.slice(0, 80));

  // Playback: the slider moves the robots and updates the formation's errors.
  const pb = page.locator('#playback');
  await pb.scrollIntoViewIfNeeded();
  const start = await page.evaluate(robotPositions);
  const startClock = await page.locator('#playback-time').textContent();
  const startErrors = await page.evaluate(readTable, 'playback-errors');
  const startRobots = await page.evaluate(readTable, 'playback-robots');
  const steps = await page.evaluate(() => Number(document.getElementById('playback-slider').max));
  await page.locator('#playback-slider').fill(String(Math.round(steps / 2)));
  await page.waitForTimeout(200);
  const middle = await page.evaluate(robotPositions);
  const middleClock = await page.locator('#playback-time').textContent();
  const middleErrors = await page.evaluate(readTable, 'playback-errors');
  check(JSON.stringify(middle) !== JSON.stringify(start) && middle.every((r) => r[0].length > 0),
        label + ': the slider moves the robots');
  check(middleClock !== startClock, label + ': the slider changes the clock', startClock + ' → ' + middleClock);
  {
    // The table's errors are the data's pair errors at the current time (shown with 4 significant digits).
    const time = await page.evaluate(() => window.formationReport.playback.time);
    const pe = data.pair_errors || {};
    const t = pe.t || [];
    let j = 0;
    for (let k = 1; k < t.length; ++k) if (Math.abs(t[k] - time) < Math.abs(t[j] - time)) j = k;
    const mismatches = drawnPairs(data).filter((p, k) => {
      const want = (pe[p.a + '-' + p.b] || [])[j];
      const row = middleErrors && middleErrors[k];
      if (!row || typeof want !== 'number') return true;
      const got = Number(row[3]);
      return !(Math.abs(got - want) <= 1e-3 * Math.abs(want) + 1e-9) ||
             !(Math.abs(Number(row[2]) - (p.desired_m + want)) <= 1e-3 * p.desired_m);
    });
    check(middleErrors && middleErrors.length === drawnPairs(data).length && mismatches.length === 0,
          label + ': the current distance errors are those at the slider\'s time',
          'table ' + JSON.stringify(middleErrors) + ' at t = ' + time + ', was ' + JSON.stringify(startErrors));
    const robotsStart = startRobots.map((r) => r.slice(1, 3).join());
    const robotsMiddle = (await page.evaluate(readTable, 'playback-robots')).map((r) => r.slice(1, 3).join());
    check(robotsMiddle.every((r, k) => r !== robotsStart[k]), label + ': the robots\' positions follow the slider',
          JSON.stringify(robotsStart) + ' → ' + JSON.stringify(robotsMiddle));
  }
  const cursor = await page.evaluate(() => {
    const s = document.getElementById('fig-playback-errors').layout.shapes || [];
    return s.length ? s[0].x0 : null;
  });
  const now = await page.evaluate(() => window.formationReport.playback.time);
  check(cursor !== null && Math.abs(cursor - now) < 1e-9, label + ': the error plot\'s cursor is at the current time',
        'cursor ' + cursor + ', time ' + now);
  await page.locator('#playback').screenshot({path: path.join(outDir, stem + '-playback-middle.png')});

  // Play, then pause.
  await page.locator('#playback-play').click();
  await page.waitForTimeout(800);
  const afterPlay = await page.evaluate(robotPositions);
  check(JSON.stringify(afterPlay) !== JSON.stringify(middle), label + ': play moves the robots');
  // Pressed in the same task as the look at the state: on a slow machine the playback may have reached the
  // end, which pauses it, and a press then would play it again.
  const paused = await page.evaluate(() => {
    if (window.formationReport.playback.playing) document.getElementById('playback-play').click();
    return !window.formationReport.playback.playing;
  });
  const atPause = await page.evaluate(robotPositions);
  await page.waitForTimeout(300);
  const afterPause = await page.evaluate(robotPositions);
  check(paused && JSON.stringify(atPause) === JSON.stringify(afterPause), label + ': pause stops the robots');

  if (data.swarm) await checkSwarm(page, label, stem, data);

  // A full-page screenshot of a 1000-robot page takes tens of seconds on a busy machine.
  await page.screenshot({path: path.join(outDir, stem + '-page.png'), fullPage: true, timeout: READY_TIMEOUT_MS});

  check(consoleErrors.length === 0, label + ': no console errors', consoleErrors.join(' | '));
  check(foreignRequests.length === 0, label + ': nothing fetched beyond the file', foreignRequests.join(', '));
  await page.close();
}

// A large formation's figures with a row per robot follow the robots chosen in the overview.
async function checkRowChooser(page, label, data, kind) {
  const drawn = drawnRobots(data);
  const chosen = [drawn[drawn.length - 1], drawn[Math.floor(drawn.length / 2)]];
  await page.locator('#row-robots').selectOption(chosen);
  const want = drawn.filter((r) => chosen.includes(r));
  const counts = expectedFigures(data, kind, want.length);
  const done = await page.waitForFunction(([ids, counts]) => ids.every((id) => {
    const gd = document.getElementById(id);
    return !gd || Number(gd.getAttribute('data-series-count')) === counts[id];
  }) && window.formationReport.errors.length === 0, [ROW_FIGURES, counts], {timeout: 60000}).then(() => true, () => false);
  const state = await page.evaluate((ids) => ({
    rows: window.formationReport.rowRobots,
    figures: ids.filter((id) => document.getElementById(id)).map((id) => {
      const gd = document.getElementById(id);
      return {id: id, traces: gd.data.length, labels: (gd.layout.annotations || []).map((a) => a.text).filter((t) => /^<b>/.test(t))};
    }),
  }), ROW_FIGURES);
  const bad = state.figures.filter((f) => f.traces !== counts[f.id] ||
                                    JSON.stringify(f.labels) !== JSON.stringify(want.map((r) => '<b>' + r + '</b>')));
  check(done && JSON.stringify(state.rows) === JSON.stringify(want) && bad.length === 0 && state.figures.length > 0,
        label + ': choosing ' + want.join(', ') + ' redraws the figures with a row per robot for them',
        JSON.stringify(state));
}

// A large formation's playback: every robot in one trace, at the swarm's frames.
async function checkSwarm(page, label, stem, data) {
  const swarm = data.swarm;
  const n = (data.robots || []).length;
  const frames = Array.isArray(swarm.t) ? swarm.t.length : 0;
  const rows = (key) => Array.isArray(swarm[key]) && swarm[key].length === frames &&
                        swarm[key].every((row) => Array.isArray(row) && row.length === n);
  check(frames >= 2 && frames <= 200 && rows('x') && rows('y') && rows('heading') && 3 * frames * n <= 2e6,
        label + ': the swarm holds ' + frames + ' frames of all ' + n + ' robots',
        'frames ' + frames + ', rows x ' + rows('x') + ' y ' + rows('y') + ' heading ' + rows('heading'));
  const steps = await page.evaluate(() => Number(document.getElementById('playback-slider').max));
  const api = await page.evaluate(() => window.formationReport.playback.frames);
  check(steps === frames - 1 && api === frames, label + ': the slider steps through the swarm\'s ' + frames + ' frames',
        'slider max ' + steps + ', playback.frames ' + api);

  const at = (k) => page.evaluate((k) => {
    const pb = window.formationReport.playback;
    pb.setIndex(k);
    const gd = document.getElementById('fig-playback');
    const t = gd.data[pb.swarmTrace] || {};
    return {index: pb.index, time: pb.time, swarmTrace: pb.swarmTrace, robotTraces: pb.robotTraces.slice(),
            x: Array.isArray(t.x) ? t.x.slice() : [], y: Array.isArray(t.y) ? t.y.slice() : [],
            clock: document.getElementById('playback-time').textContent};
  }, k);
  const same = (a, b) => a.length === b.length && a.every((v, i) => v === b[i]);
  const first = await at(0);
  check(first.swarmTrace >= 0 && same(first.robotTraces, [first.swarmTrace]),
        label + ': the playback draws the robots as one trace',
        'swarmTrace ' + first.swarmTrace + ', robotTraces ' + JSON.stringify(first.robotTraces));
  const finite = (a) => a.filter((v) => typeof v === 'number' && Number.isFinite(v)).length;
  check(first.x.length === n && finite(first.x) === n && finite(first.y) === n,
        label + ': the swarm trace holds ' + n + ' points at a frame', first.x.length + ' points, ' + finite(first.x) + ' finite');
  check(same(first.x, swarm.x[0]) && same(first.y, swarm.y[0]) && first.time === swarm.t[0],
        label + ': at frame 0 the swarm trace shows the swarm\'s first frame');
  const k = frames - 1;
  const last = await at(k);
  check(last.index === k && last.time === swarm.t[k] && same(last.x, swarm.x[k]) && same(last.y, swarm.y[k]),
        label + ': setIndex(' + k + ') moves the swarm trace to the swarm\'s last frame',
        'index ' + last.index + ', time ' + last.time + ' (want ' + swarm.t[k] + ')');
  const moved = first.x.filter((x, i) => Math.hypot(last.x[i] - x, last.y[i] - first.y[i]) > 1e-6).length;
  check(moved === n && first.clock !== last.clock, label + ': every robot of the swarm moved from the first to the last frame',
        moved + ' of ' + n + ' moved; clock ' + first.clock + ' → ' + last.clock);
  await page.locator('#playback').screenshot({path: path.join(outDir, stem + '-playback-swarm-end.png')});
  const middle = Math.round(k / 2);
  await page.locator('#playback-slider').fill(String(middle));
  const slid = await page.evaluate(() => {
    const pb = window.formationReport.playback;
    const t = document.getElementById('fig-playback').data[pb.swarmTrace];
    return {index: pb.index, x: t.x.slice()};
  });
  check(slid.index === middle && same(slid.x, swarm.x[middle]), label + ': the slider moves the swarm trace to its frame',
        'index ' + slid.index + ', want ' + middle);
}

// ---------------------------------------------------------------------------------------------------------

const userDataDir = mkdtempSync(path.join(tmpdir(), 'formation-report-chromium-'));
let context;
try {
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: CHROMIUM,
    headless: true,
    args: CHROMIUM_ARGS,
    viewport: {width: 1280, height: 900},
    deviceScaleFactor: 1,
    offline: true,
  });
} catch (error) {
  rmSync(userDataDir, {recursive: true, force: true});
  fatal('cannot start ' + CHROMIUM + ': ' + error.message.split('\n')[0]);
}
try {
  for (const [i, job] of jobs.entries()) {
    try {
      await checkReport(context, job, i);
    } catch (error) {
      check(false, job.kind + ' ' + path.basename(path.dirname(job.file)) + '/' + path.basename(job.file) + ': the checks ran to the end', error.stack || error.message);
    }
  }
} finally {
  await context.close();
  rmSync(userDataDir, {recursive: true, force: true});
}
console.log('screenshots in ' + outDir);
finish();
