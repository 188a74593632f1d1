// The formation report page: draws every figure from the JSON object embedded in the page.
//
// The data object (written by formation::report::render_report):
//   kind          "plan" | "run"
//   title         string
//   scenario      nested object of every scenario key and value (shown as a table)
//   plan          {path: {kind, coefficients, length_m}, profile: {kind, accel_time_s, cruise_end_s,
//                  duration_s, peak_speed_mps}, robots: [{name, offset: [x, y], max_speed_mps,
//                  max_wheel_speed_mps, feasible, violations: [{kind, first_time_s, value, limit}]}]}
//   start, goal   the leader's poses {x, y, heading} (m, rad)
//   anchors       [[x, y, z], ...] UWB anchors in m (may be empty)
//   (obstacles)   scenario.obstacles: [{circle: {x, y, radius}, name} | {polygon: [[x, y], ...], name}] and
//                 scenario.arena: {min: [x, y] | null, max: [x, y] | null}, drawn in the paths and the playback
//   robots        robot names, leader first
//   pairs         [{a, b, desired_m}]
//   series        {robot: {t, x_ref, y_ref, heading_ref, v_ref, omega_ref, v_left_ref, v_right_ref,
//                  v_paper, omega_paper, v_left_paper, v_right_paper,
//                  run only: x, y, heading, v, omega, v_left, v_right, x_est, y_est, heading_est,
//                  under a pursuit law x_look, y_look (the look-ahead point, null where none),
//                  with obstacles or an arena: clearance_ref, run only: clearance (m, footprint to obstacle)}}
//   law           (run) "kanayama" | "pure_pursuit" | "regulated_pure_pursuit" | "open_loop": what the robots ran
//   pair_errors   {t, "<a>-<b>": distance - desired (m)}
//   step_responses (run) {linear|angular: {unit, target, t, with_pid, without_pid,
//                  metrics: {with_pid|without_pid: {rise_time_s, overshoot_percent, settling_time_s,
//                  steady_state_error}}}}
//   summary       (run) nested metrics object (shown as tables)
//   swarm         only for more than 50 robots (series and pair_errors then hold the first 50 robots, in
//                 plan order, and the pairs among them): every robot's pose at a few frames,
//                 {t: [frame times (s)], x: [[robot0, robot1, ...] per frame] (m), y: [[...]] (m),
//                  heading: [[...]] (rad)}, frames × robots, at most 200 frames and 2·10⁶ numbers, the
//                 first and the last time included; true poses for a run, references for a plan, rounded
//                 to 1 mm and 1 mrad. The playback then draws every robot from it and steps through its
//                 frames, and the paths figure draws the whole formation at its snapshots.
// Any number may be null where it is undefined, and a metric the run never reached is left out
// (rise_time_s, settling_time_s, a fault's recovery_time_s, closest_approach of a single robot);
// tables show both as "—".
//
// For tests and scripting the page exposes window.formationReport:
//   {kind, ready, errors, figures: {id: {title, seriesCount, element, pointCount, drawnPointCount}},
//    tables: {id: element}, timings: {id: ms to draw}, rowRobots, setRowRobots(names) → Promise,
//    playback: {index, time, frames, setIndex(i), play(), pause(), playing, robotTraces, swarmTrace}}
// robotTraces are the playback's trace indices that draw robots: one per robot, or with `swarm` the single
// marker trace of every robot (also swarmTrace; -1 without `swarm`). rowRobots are the robots of the
// figures with a row of plots per robot: every robot with series, or for a large formation a chosen few
// (the first 6, then those given to setRowRobots or chosen in the overview). A figure of more than 100 000
// points has its lines thinned to about that many, keeping each stretch's lowest and highest point
// (pointCount: before, drawnPointCount: after).
// Each figure's graph div has the figure id, class "plot" and a data-series-count attribute.

(function () {
  'use strict';

  const report = {kind: null, ready: false, errors: [], figures: {}, tables: {}, playback: null, timings: {}};
  window.formationReport = report;

  // ---------------------------------------------------------------------------------------------
  // Style shared by every figure: sized for reading on screen and for pasting into a paper.

  const FONT = {family: '"Helvetica Neue", Helvetica, Arial, "Liberation Sans", sans-serif', size: 14,
                color: '#1a1a1a'};
  // Okabe-Ito palette: distinguishable with every common colour-vision deficiency.
  const ROBOT_COLORS = ['#0072B2', '#D55E00', '#009E73', '#CC79A7', '#E69F00', '#56B4E9', '#882255',
                        '#000000'];
  const METHOD = {
    exact: {color: '#1a1a1a', dash: 'solid', width: 2.2},
    paper: {color: '#E69F00', dash: 'solid', width: 1.6},
    actual: {color: '#0072B2', dash: 'solid', width: 1.3},
  };
  const WHEEL = {
    centre: {color: '#1a1a1a', name: 'centre v'},
    left: {color: '#0072B2', name: 'left wheel'},
    right: {color: '#D55E00', name: 'right wheel'},
  };
  const PLOT_CONFIG = {
    responsive: true,
    displaylogo: false,
    showSendToCloud: false,
    showEditInChartStudio: false,
    modeBarButtonsToRemove: ['sendChartToCloud', 'select2d', 'lasso2d'],
    toImageButtonOptions: {format: 'png', scale: 3},
  };
  const FORMATION_SNAPSHOTS = 10;

  function axis(title, extra) {
    return Object.assign({
      title: {text: title, standoff: 8},
      showline: true, linecolor: '#444', linewidth: 1, mirror: true,
      ticks: 'outside', ticklen: 5, tickcolor: '#444',
      gridcolor: '#e6e6e6', zeroline: false, automargin: true,
      exponentformat: 'power',  // 10⁻⁶, never SI prefixes such as "µ" or "f" next to a unit
    }, extra || {});
  }

  function baseLayout(extra) {
    if (extra && TIME_AXES.has(extra.xaxis)) {
      const bands = transitionBands();
      // After the figure's own shapes, which the playback addresses by index (its cursor is shapes[0]).
      if (bands.length) extra = Object.assign({}, extra, {shapes: (extra.shapes || []).concat(bands)});
    }
    return Object.assign({
      font: FONT,
      paper_bgcolor: '#ffffff', plot_bgcolor: '#ffffff',
      margin: {l: 70, r: 24, t: 24, b: 60},
      legend: {orientation: 'h', x: 0, xanchor: 'left', y: -0.16, yanchor: 'top',
               font: {size: 13}, bgcolor: 'rgba(255,255,255,0.85)'},
      hovermode: 'closest',
      hoverlabel: {font: {family: FONT.family, size: 13}},
    }, extra || {});
  }

  function plotWidth(id) { const node = document.getElementById(id); return node ? node.clientWidth : 1000; }

  function robotColor(index) { return ROBOT_COLORS[index % ROBOT_COLORS.length]; }

  // ---------------------------------------------------------------------------------------------
  // Small helpers.

  function el(tag, attrs, children) {
    const node = document.createElement(tag);
    for (const [key, value] of Object.entries(attrs || {})) {
      if (value === undefined || value === null) continue;
      if (key === 'text') node.textContent = value;
      else if (key === 'class') node.className = value;
      else node.setAttribute(key, value);
    }
    for (const child of [].concat(children || [])) {
      if (child === null || child === undefined) continue;
      node.appendChild(typeof child === 'string' ? document.createTextNode(child) : child);
    }
    return node;
  }

  function isNumber(v) { return typeof v === 'number' && Number.isFinite(v); }
  function isPlainObject(v) { return v !== null && typeof v === 'object' && !Array.isArray(v); }

  /** A number for a table: "—" for null/NaN, a compact form otherwise. */
  function fmt(v, digits) {
    if (v === null || v === undefined || (typeof v === 'number' && !Number.isFinite(v))) return '—';
    if (typeof v === 'boolean') return v ? 'yes' : 'no';
    if (typeof v !== 'number') return String(v);
    if (Number.isInteger(v) && Math.abs(v) < 1e9) return String(v);
    const a = Math.abs(v);
    if (a < 1e-12) return '0';  // round-off of a quantity that is zero
    if (a !== 0 && (a >= 1e6 || a < 1e-3)) return v.toExponential((digits || 4) - 1).replace(/\.?0+e/, 'e');
    return String(Number(v.toPrecision(digits || 4)));
  }

  function seriesOf(robot) { return (DATA.series && DATA.series[robot]) || {}; }
  function arr(s, key) { return Array.isArray(s[key]) ? s[key] : []; }
  function hasData(a) { return Array.isArray(a) && a.some(isNumber); }

  function diff(a, b) { return a.map((v, i) => (isNumber(v) && isNumber(b[i]) ? v - b[i] : null)); }
  function dist(ax, ay, bx, by) {
    return ax.map((v, i) => (isNumber(v) && isNumber(ay[i]) && isNumber(bx[i]) && isNumber(by[i])
      ? Math.hypot(v - bx[i], ay[i] - by[i]) : null));
  }

  /** Every `stride`-th sample (and the last), for marker plots that would otherwise draw thousands of dots. */
  function thin(a, maxPoints) {
    if (a.length <= maxPoints) return a;
    const stride = Math.ceil(a.length / maxPoints);
    const out = [];
    for (let i = 0; i < a.length; i += stride) out.push(a[i]);
    if ((a.length - 1) % stride !== 0) out.push(a[a.length - 1]);
    return out;
  }

  function nearestIndex(t, time) {
    let lo = 0;
    let hi = t.length - 1;
    if (hi < 0) return -1;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (t[mid] < time) lo = mid + 1; else hi = mid;
    }
    if (lo > 0 && Math.abs(t[lo - 1] - time) <= Math.abs(t[lo] - time)) return lo - 1;
    return lo;
  }

  function finiteRange(values) {
    let lo = Infinity;
    let hi = -Infinity;
    for (const list of values) for (const v of list) if (isNumber(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    return Number.isFinite(lo) ? [lo, hi] : [0, 1];
  }

  // The time axes made by timeAxis: baseLayout shades the formation's transitions behind their plots.
  const TIME_AXES = new WeakSet();

  /** The t axis of a time plot, spanning exactly the samples (annotations and shapes must not widen it). */
  function timeAxis(t, extra) {
    const r = finiteRange([t]);
    const made = axis('t (s)', Object.assign({range: r[1] > r[0] ? r : undefined}, extra || {}));
    TIME_AXES.add(made);
    return made;
  }

  /** A shaded band over each of the plan's transitions (formation.transitions, reshape: auto), behind the data. */
  function transitionBands() {
    const transitions = Array.isArray((DATA.plan || {}).transitions) ? DATA.plan.transitions : [];
    return transitions.filter((tr) => isNumber(tr.start_s) && isNumber(tr.end_s)).map((tr) => ({
      type: 'rect', xref: 'x', yref: 'paper', x0: tr.start_s, x1: tr.end_s, y0: 0, y1: 1, layer: 'below',
      fillcolor: 'rgba(255, 193, 7, 0.18)', line: {width: 0},
    }));
  }

  function quantile(sorted, q) {
    if (!sorted.length) return null;
    const pos = (sorted.length - 1) * q;
    const lo = Math.floor(pos);
    const hi = Math.ceil(pos);
    return sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo);
  }

  /**
   * A y range that shows `trusted` series whole and `noisy` ones without their rare spikes (the paper's
   * numerical differentiation produces huge ones where v ≈ 0): the 0.5-99.5 % quantiles of the noisy
   * values. Returns undefined (autorange) unless the spikes would squash the plot by more than 3×.
   */
  function robustRange(trusted, noisy) {
    const all = finiteRange(trusted.concat(noisy));
    const values = [];
    for (const list of noisy) for (const v of list) if (isNumber(v)) values.push(v);
    values.sort((a, b) => a - b);
    const core = finiteRange(trusted.concat([[quantile(values, 0.005), quantile(values, 0.995)].filter(isNumber)]));
    const span = Math.max(core[1] - core[0], 1e-9);
    if (all[1] - all[0] <= 3 * span) return undefined;
    return [core[0] - 0.08 * span, core[1] + 0.08 * span];
  }

  /**
   * A y range of at least ±`half` around 0 for errors that may be exactly zero up to round-off (a plan's
   * formation is rigid): a plot of 1e-14 m noise would look like a real error. Undefined (autorange) when
   * the errors are larger.
   */
  function errorRange(arrays, half) {
    const r = finiteRange(arrays);
    return Math.max(Math.abs(r[0]), Math.abs(r[1])) < half ? [-half, half] : undefined;
  }

  function pairKey(pair) { return pair.a + '-' + pair.b; }
  function pairLabel(pair) {
    return pair.a + '–' + pair.b + (isNumber(pair.desired_m) ? ' (d = ' + fmt(pair.desired_m) + ' m)' : '');
  }

  // ---------------------------------------------------------------------------------------------
  // Page structure: sections, figures and tables.

  const main = document.getElementById('report');
  const nav = document.getElementById('report-nav');
  const pending = [];  // figures to draw, in page order

  function section(id, title, intro) {
    const s = el('section', {id: id, class: 'report-section'}, [el('h2', {text: title})]);
    if (intro) s.appendChild(el('p', {class: 'intro', text: intro}));
    main.appendChild(s);
    nav.appendChild(el('a', {href: '#' + id, text: title}));
    return s;
  }

  /**
   * Adds a figure to `parent` and queues it for drawing. `build` returns {traces, layout}; it runs when the
   * figure is drawn, so that a failure in one figure is reported and does not stop the others.
   */
  function figure(parent, id, title, caption, build, options) {
    const plot = el('div', {id: id, class: 'plot' + (options && options.tall ? ' tall' : '')});
    const fig = el('figure', {id: id + '-figure', class: 'report-figure'}, [
      el('figcaption', {}, [el('span', {class: 'fig-title', text: title}),
                            caption ? el('span', {class: 'fig-caption', text: ' ' + caption}) : null]),
      plot,
    ]);
    parent.appendChild(fig);
    report.figures[id] = {title: title, seriesCount: 0, element: plot};
    pending.push({id: id, plot: plot, build: build});
    return plot;
  }

  function table(parent, id, headers, rows, options) {
    const t = el('table', {id: id, class: 'data-table' + (options && options.wide ? ' wide' : '')});
    if (options && options.caption) t.appendChild(el('caption', {text: options.caption}));
    if (headers) {
      t.appendChild(el('thead', {}, el('tr', {}, headers.map((h) => el('th', {scope: 'col', text: h})))));
    }
    const body = el('tbody');
    for (const row of rows) {
      body.appendChild(el('tr', {}, row.map((cell, i) => {
        const isHeader = options && options.rowHeaders && i === 0;
        const node = el(isHeader ? 'th' : 'td', isHeader ? {scope: 'row'} : {});
        if (cell instanceof Node) node.appendChild(cell);
        else {
          node.textContent = typeof cell === 'string' ? cell : fmt(cell);
          if (typeof cell === 'number' || cell === null) node.className = 'num';
        }
        return node;
      })));
    }
    t.appendChild(body);
    parent.appendChild(t);
    report.tables[id] = t;
    return t;
  }

  function message(parent, text, cls) { parent.appendChild(el('p', {class: cls || 'note', text: text})); }

  // ---------------------------------------------------------------------------------------------
  // Value tables (scenario, summary): nested objects become dotted keys; a record of flat records with
  // the same keys (e.g. one per robot) becomes a matrix.

  function scalarText(v) {
    if (Array.isArray(v)) {
      if (v.every((x) => x === null || typeof x !== 'object')) return '[' + v.map((x) => fmt(x)).join(', ') + ']';
      return JSON.stringify(v);
    }
    return fmt(v);
  }

  function flatten(value, prefix, out) {
    if (isPlainObject(value)) {
      const keys = Object.keys(value);
      if (keys.length === 0) out.push([prefix, '{}']);
      for (const key of keys) flatten(value[key], prefix ? prefix + '.' + key : key, out);
    } else if (Array.isArray(value) && value.some((x) => x !== null && typeof x === 'object')) {
      value.forEach((item, i) => flatten(item, prefix + '[' + i + ']', out));
      if (value.length === 0) out.push([prefix, '[]']);
    } else {
      out.push([prefix, scalarText(value)]);
    }
    return out;
  }

  function isMatrix(obj) {
    const rows = Object.values(obj);
    if (rows.length < 2 || !rows.every(isPlainObject)) return false;
    const keys = Object.keys(rows[0]).join('\u0000');
    return rows.every((r) => Object.keys(r).join('\u0000') === keys &&
                             Object.values(r).every((v) => !isPlainObject(v) && !Array.isArray(v)));
  }

  /** True for a list of more than `limit` flat records with the same keys (one per robot or pair, say). */
  function isLongRecordList(value, limit) {
    if (!Array.isArray(value) || value.length <= limit || !value.every(isPlainObject)) return false;
    const keys = Object.keys(value[0]).join('\u0000');
    return value.every((r) => Object.keys(r).join('\u0000') === keys &&
                              Object.values(r).every((v) => !isPlainObject(v) && !Array.isArray(v)));
  }

  function valueTables(parent, idPrefix, obj) {
    const scalars = {};
    const groups = [];
    const lists = [];
    for (const [key, value] of Object.entries(obj || {})) {
      if (isPlainObject(value)) groups.push([key, value]);
      else if (limited && isLongRecordList(value, robots.length)) lists.push([key, value]);
      else scalars[key] = value;
    }
    const made = [];
    if (Object.keys(scalars).length) {
      made.push(table(parent, idPrefix + '-general', ['key', 'value'], flatten(scalars, '', []),
                      {rowHeaders: true, caption: 'general'}));
    }
    for (const [key, value] of groups) {
      const id = idPrefix + '-' + key.replace(/[^A-Za-z0-9_-]/g, '_');
      if (isMatrix(value)) {
        const columns = Object.keys(Object.values(value)[0]);
        made.push(table(parent, id, [''].concat(columns),
                        Object.entries(value).map(([name, r]) => [name].concat(columns.map((c) => r[c]))),
                        {rowHeaders: true, caption: key}));
      } else {
        made.push(table(parent, id, ['key', 'value'], flatten(value, '', []), {rowHeaders: true, caption: key}));
      }
    }
    // A large formation's lists of records (per robot, per pair): the first ones as a matrix, one row each.
    for (const [key, value] of lists) {
      const columns = Object.keys(value[0]).filter((c) => c !== 'name');
      const rows = value.slice(0, robots.length).map((r, i) => ['name' in r ? String(r.name)
        : 'a' in r && 'b' in r ? r.a + '–' + r.b : String(i)].concat(columns.map((c) => r[c])));
      made.push(table(parent, idPrefix + '-' + key.replace(/[^A-Za-z0-9_-]/g, '_'), [''].concat(columns), rows,
                      {rowHeaders: true, caption: key + ' (the first ' + rows.length + ' of ' + value.length +
                                                  '; every one is in the summary file)'}));
    }
    return made;
  }

  // ---------------------------------------------------------------------------------------------
  // Read the data.

  let DATA;
  try {
    DATA = JSON.parse(document.getElementById('formation-data').textContent);
  } catch (error) {
    report.errors.push('cannot read the embedded data: ' + error.message);
    main.appendChild(el('p', {class: 'error', text: 'This report\'s data could not be read: ' + error.message}));
    console.error(error);
    return;
  }
  const isRun = DATA.kind === 'run';
  report.kind = DATA.kind;
  const allRobots = Array.isArray(DATA.robots) ? DATA.robots : Object.keys(DATA.series || {});
  const allPairs = Array.isArray(DATA.pairs) ? DATA.pairs : [];
  // A large formation's page holds the series of its first robots only (and the pairs among them): the
  // figures draw those, the playback and the formation snapshots every robot from `swarm`.
  const seriesRobots = isPlainObject(DATA.series) ? allRobots.filter((r) => isPlainObject(DATA.series[r])) : [];
  const limited = seriesRobots.length > 0 && seriesRobots.length < allRobots.length;
  const robots = limited ? seriesRobots : allRobots;
  const pairs = limited ? allPairs.filter((p) => Array.isArray((DATA.pair_errors || {})[pairKey(p)])) : allPairs;
  const swarm = swarmOf(DATA.swarm);
  // The robots of the figures with a row of plots per robot (ROW_FIGURES): every drawn robot, or for a large
  // formation a chosen few, at first the first ROW_ROBOTS (the overview's chooser, or setRowRobots, changes them).
  const ROW_FIGURES = ['fig-estimate-errors', 'fig-velocities', 'fig-velocity-compare', 'fig-velocity-errors'];
  const ROW_ROBOTS = 6;
  let rowRobots = limited ? robots.slice(0, ROW_ROBOTS) : robots;
  const anchors = (Array.isArray(DATA.anchors) ? DATA.anchors : []).filter((a) => Array.isArray(a) && a.length >= 2);
  // The scenario's obstacles as closed outlines (circles as 72-gons) and its arena as a rectangle.
  const scenario = isPlainObject(DATA.scenario) ? DATA.scenario : {};
  const isPoint = (p) => Array.isArray(p) && p.length >= 2 && isNumber(p[0]) && isNumber(p[1]);
  const obstacles = (Array.isArray(scenario.obstacles) ? scenario.obstacles : []).map((o, i) => {
    if (!isPlainObject(o)) return null;
    const name = typeof o.name === 'string' && o.name ? o.name : 'obstacles[' + i + ']';
    const c = o.circle;
    if (isPlainObject(c) && isNumber(c.x) && isNumber(c.y) && isNumber(c.radius)) {
      const points = [];
      for (let k = 0; k <= 72; ++k) {
        const a = 2 * Math.PI * k / 72;
        points.push([c.x + c.radius * Math.cos(a), c.y + c.radius * Math.sin(a)]);
      }
      return {name: name, points: points};
    }
    if (Array.isArray(o.polygon) && o.polygon.length >= 3 && o.polygon.every(isPoint)) {
      return {name: name, points: o.polygon.concat([o.polygon[0]])};
    }
    return null;
  }).filter((o) => o !== null);
  const arenaKeys = isPlainObject(scenario.arena) ? scenario.arena : {};
  const arena = isPoint(arenaKeys.min) && isPoint(arenaKeys.max) ? {min: arenaKeys.min, max: arenaKeys.max} : null;

  /** The obstacles (one filled trace) and the arena's walls (one dashed rectangle): drawn under the robots. */
  function obstacleTraces() {
    const traces = [];
    if (obstacles.length) {
      const x = [];
      const y = [];
      const text = [];
      for (const o of obstacles) {
        if (x.length) { x.push(null); y.push(null); text.push(''); }
        for (const p of o.points) { x.push(p[0]); y.push(p[1]); text.push(o.name); }
      }
      traces.push({type: 'scatter', mode: 'lines', name: 'obstacles (' + obstacles.length + ')', x: x, y: y, text: text,
                   hoverinfo: 'text', fill: 'toself', fillcolor: 'rgba(120,85,60,0.35)',
                   line: {color: 'rgb(110,75,50)', width: 1.2}});
    }
    if (arena) {
      const [x0, y0] = arena.min;
      const [x1, y1] = arena.max;
      traces.push({type: 'scatter', mode: 'lines', name: 'arena', hoverinfo: 'name',
                   x: [x0, x1, x1, x0, x0], y: [y0, y0, y1, y1, y0], line: {color: '#333', width: 2, dash: 'dashdot'}});
    }
    return traces;
  }

  const plan = DATA.plan || {};
  const planRobots = Array.isArray(plan.robots) ? plan.robots : [];
  const t0 = arr(seriesOf(robots[0]), 't');
  const duration = t0.length ? t0[t0.length - 1] - t0[0] : null;
  document.body.classList.add('kind-' + (isRun ? 'run' : 'plan'));
  if (limited) document.body.classList.add('limited-formation');

  /** DATA.swarm if it has frames with a row of x and of y for each, else null. */
  function swarmOf(value) {
    if (!isPlainObject(value) || !Array.isArray(value.t) || value.t.length === 0) return null;
    const rows = (key) => Array.isArray(value[key]) && value[key].length === value.t.length && value[key].every(Array.isArray);
    if (!rows('x') || !rows('y')) return null;
    return {t: value.t, x: value.x, y: value.y, heading: rows('heading') ? value.heading : null};
  }

  // Positions drawn for "where the robots are": the true ones for a run, the references for a plan.
  function poseKeys() { return isRun ? ['x', 'y', 'heading'] : ['x_ref', 'y_ref', 'heading_ref']; }
  function hasActual(s) { return isRun && hasData(arr(s, 'x')) && hasData(arr(s, 'y')); }

  const allX = [];
  const allY = [];
  for (const r of robots) {
    const s = seriesOf(r);
    for (const k of ['x_ref', 'x', 'x_est']) allX.push(arr(s, k));
    for (const k of ['y_ref', 'y', 'y_est']) allY.push(arr(s, k));
  }
  allX.push(anchors.map((a) => a[0]));
  allY.push(anchors.map((a) => a[1]));
  for (const o of obstacles) { allX.push(o.points.map((p) => p[0])); allY.push(o.points.map((p) => p[1])); }
  if (arena) { allX.push([arena.min[0], arena.max[0]]); allY.push([arena.min[1], arena.max[1]]); }
  if (swarm) { allX.push(...swarm.x); allY.push(...swarm.y); }
  const xRange = finiteRange(allX);
  const yRange = finiteRange(allY);
  const sceneExtent = Math.max(xRange[1] - xRange[0], yRange[1] - yRange[0], 1);

  // ---------------------------------------------------------------------------------------------
  // Header and overview.

  const LAW_TEXT = {
    kanayama: 'Kanayama: feedforward plus feedback on the pose error',
    pure_pursuit: 'pure pursuit: the arc to a look-ahead point at a fixed distance, the speed kept on schedule',
    regulated_pure_pursuit: 'regulated pure pursuit (Nav2): look-ahead from speed, speed regulated by curvature ' +
                            'and near the goal, rotate to heading',
    open_loop: 'open loop (the paper): reference speeds, no feedback',
  };
  const subtitle = [isRun ? 'Simulation run' : 'Plan', allRobots.length + ' robots'];
  if (isNumber(duration)) subtitle.push(fmt(duration) + ' s');
  if (plan.path && plan.path.kind) subtitle.push(plan.path.kind + ' path');
  document.getElementById('report-subtitle').textContent = subtitle.join(' · ');

  {
    const s = section('overview', 'Overview');
    const infeasible = planRobots.filter((r) => r && r.feasible === false).map((r) => r.name);
    const rows = [
      ['report', isRun ? 'run (plan, simulation, UWB localization)' : 'plan (references only)'],
      ['robots', limited ? allRobots.length + '; the figures draw the first ' + robots.length + ': ' + robots.join(', ')
                         : robots.join(', ')],
      ['formation pairs', limited ? allPairs.length + '; the figures draw the ' + pairs.length + ' among the first ' +
                                    robots.length + ' robots: ' + (pairs.map(pairLabel).join('; ') || '—')
                                  : pairs.map(pairLabel).join('; ') || '—'],
      ['path', plan.path ? (plan.path.kind || '—') + ', length ' + fmt(plan.path.length_m) + ' m' : '—'],
      ['velocity profile', plan.profile ? (plan.profile.kind || '—') + ', peak ' + fmt(plan.profile.peak_speed_mps) +
        ' m/s, duration ' + fmt(plan.profile.duration_s) + ' s' : '—'],
      ['start (leader)', DATA.start ? poseText(DATA.start) : '—'],
      ['goal (leader)', DATA.goal ? poseText(DATA.goal) : '—'],
      ['UWB anchors', String(anchors.length)],
      ...(isRun ? [['tracking law', LAW_TEXT[DATA.law] || String(DATA.law || '—')]] : []),
      ['feasible', planRobots.length ? (infeasible.length ? 'no: ' + infeasible.join(', ') : 'yes') : '—'],
    ];
    table(s, 'table-overview', null, rows, {rowHeaders: true});
    if (limited) {
      message(s, 'This ' + (isRun ? 'run' : 'plan') + ' has ' + allRobots.length + ' robots: the figures draw the ' +
              'series of the first ' + robots.length + ' (plan order) and the pairs among them, the figures with a ' +
              'row per robot those chosen below' +
              (swarm ? '; the playback and the formation snapshots draw every robot, at ' + swarm.t.length +
                       ' instants' : '') + '. The CSV files hold every robot.');
      const chooser = el('select', {id: 'row-robots', multiple: 'multiple', size: '6',
                                    'aria-label': 'Robots drawn in the figures with a row per robot'});
      for (const r of robots) {
        const option = el('option', {value: r, text: r});
        option.selected = rowRobots.includes(r);
        chooser.appendChild(option);
      }
      chooser.addEventListener('change', () => setRowRobots([...chooser.selectedOptions].map((o) => o.value)));
      s.appendChild(el('p', {class: 'row-chooser'}, [
        el('label', {for: 'row-robots', text: 'Robots in the figures with a row per robot (Ctrl- or ⌘-click for several): '}),
        chooser]));
    }
    if (infeasible.length) {
      message(s, 'The plan is infeasible for ' + infeasible.join(', ') + ': see the violations in “Plan and ' +
              'feasibility”.', 'warning');
    }
  }

  function poseText(p) {
    return '(' + fmt(p.x) + ' m, ' + fmt(p.y) + ' m), heading ' +
      (isNumber(p.heading) ? fmt(p.heading * 180 / Math.PI) + '°' : '—');
  }

  // ---------------------------------------------------------------------------------------------
  // Fig. 5-6: paths, formation snapshots, start and goal poses, anchors.

  function snapshotIndices(t, count) {
    if (t.length === 0) return [];
    const first = t[0];
    const last = t[t.length - 1];
    const out = [];
    for (let k = 0; k < count; ++k) {
      const i = nearestIndex(t, first + (last - first) * k / (count - 1));
      if (out[out.length - 1] !== i) out.push(i);
    }
    return out;
  }

  /** One trace of arrows (shaft and head) at the given poses. */
  function poseArrows(poses, name, color, length) {
    const x = [];
    const y = [];
    const symbols = [];
    const sizes = [];
    const angles = [];
    const text = [];
    for (const p of poses) {
      if (!isNumber(p.x) || !isNumber(p.y) || !isNumber(p.heading)) continue;
      const deg = p.heading * 180 / Math.PI;
      x.push(p.x, p.x + length * Math.cos(p.heading), null);
      y.push(p.y, p.y + length * Math.sin(p.heading), null);
      symbols.push('circle', 'arrow', 'circle');
      sizes.push(8, 17, 0);
      angles.push(0, 90 - deg, 0);
      const label = (p.label ? p.label + ': ' : '') + '(' + fmt(p.x) + ', ' + fmt(p.y) + ') m, ' + fmt(deg) + '°';
      text.push(label, label, '');
    }
    return {
      type: 'scatter', mode: 'lines+markers', name: name, x: x, y: y, text: text, hoverinfo: 'text',
      line: {color: color, width: 2.5},
      marker: {color: color, symbol: symbols, size: sizes, angle: angles, line: {width: 0}},
    };
  }

  function robotPose(robot, index, keys) {
    const s = seriesOf(robot);
    return {x: arr(s, keys[0])[index], y: arr(s, keys[1])[index], heading: arr(s, keys[2])[index], label: robot};
  }

  function anchorTrace() {
    return {
      type: 'scatter', mode: 'markers+text', name: 'UWB anchors',
      x: anchors.map((a) => a[0]), y: anchors.map((a) => a[1]),
      text: anchors.map((a, i) => 'A' + (i + 1)), textposition: 'top center', textfont: {size: 12, color: '#555'},
      hovertext: anchors.map((a, i) => 'anchor A' + (i + 1) + ': (' + fmt(a[0]) + ', ' + fmt(a[1]) + ', ' +
                             fmt(a.length > 2 ? a[2] : null) + ') m'),
      hoverinfo: 'text',
      marker: {symbol: 'square', size: 11, color: '#333', line: {color: '#fff', width: 1}},
    };
  }

  /** Height of an equal-aspect plot `width` px wide, so that the data fill it rather than float in it. */
  // Where the safety filters acted (data.safety.marks): one cross per stretch of steps in which a drawn robot's
  // command was changed, where the robot was when it began.
  const safety = isRun && isPlainObject(DATA.safety) ? DATA.safety : null;
  const safetyMarks = (safety && Array.isArray(safety.marks) ? safety.marks : [])
    .filter((m) => isPlainObject(m) && isNumber(m.x) && isNumber(m.y) && isNumber(m.start_s) && isNumber(m.end_s));
  function markText(m) {
    return m.robot + ': filter acted ' + fmt(m.start_s) + '–' + fmt(m.end_s) + ' s' + (m.blocked ? ', braked' : '');
  }
  function safetyMarkTrace() {
    return {type: 'scatter', mode: 'markers', name: 'safety filter acted', x: safetyMarks.map((m) => m.x),
            y: safetyMarks.map((m) => m.y), text: safetyMarks.map(markText), hoverinfo: 'text',
            marker: {symbol: 'x-thin-open', size: 11, color: '#d50000', line: {width: 2, color: '#d50000'}}};
  }

  function aspectHeight(width, legendRows) {
    const plotWidth = Math.max(width - 110, 200);
    const ratio = (yRange[1] - yRange[0] + 0.08 * sceneExtent) / (xRange[1] - xRange[0] + 0.08 * sceneExtent);
    return Math.round(Math.min(900, Math.max(420, plotWidth * ratio + 90 + 24 * (legendRows || 2))));
  }

  function equalAspectLayout(extra) {
    const layout = baseLayout(Object.assign({
      xaxis: axis('x (m)'),
      yaxis: axis('y (m)', {scaleanchor: 'x', scaleratio: 1}),
    }, extra || {}));
    // Keep the legend just below the x axis title, whatever the plot's height.
    if (layout.height) layout.legend.y = -62 / Math.max(layout.height - 120, 200);
    return layout;
  }

  {
    // With the swarm, fewer snapshots for more robots: at most 10 000 robot poses (about a second to draw).
    const snapshots = swarm ? Math.max(2, Math.min(FORMATION_SNAPSHOTS, Math.floor(10000 / allRobots.length)))
                            : FORMATION_SNAPSHOTS;
    const s = section('paths', 'Paths and formation',
      'The robots\' paths (Fig. 5–6 of the paper), the formation drawn at ' + snapshots +
      ' regular instants, the start and goal poses, the UWB anchors' +
      (obstacles.length || arena ? ', the obstacles and the arena' : '') + '. Both axes use the same scale.');
    figure(s, 'fig-paths', 'Paths of all robots',
      (isRun ? 'Dashed: planned references; solid: simulated (true) paths. ' : 'Planned reference paths. ') +
      (swarm ? 'Grey strokes: every robot at regular instants, along its heading' +
               (limited ? '; coloured lines: the first ' + robots.length + ' robots.' : '.')
             : 'Grey polygons: the formation at regular instants.'),
      () => {
        const traces = obstacleTraces();
        robots.forEach((r, i) => {
          const ser = seriesOf(r);
          traces.push({type: 'scatter', mode: 'lines', name: r + (isRun ? ' planned' : ''),
                       x: arr(ser, 'x_ref'), y: arr(ser, 'y_ref'), legendgroup: r,
                       line: {color: robotColor(i), width: isRun ? 1.6 : 2.4, dash: isRun ? 'dash' : 'solid'}});
          if (hasActual(ser)) {
            traces.push({type: 'scatter', mode: 'lines', name: r + ' simulated', x: arr(ser, 'x'), y: arr(ser, 'y'),
                         legendgroup: r, line: {color: robotColor(i), width: 2.2}});
          }
        });
        const every = fmt(isNumber(duration) ? duration / (snapshots - 1) : null, 3);
        if (swarm) {
          // Every robot at the swarm's frames nearest to the regular instants, as a short stroke along its
          // heading: one SVG path for them all, where markers would be one element per robot and instant.
          const fx = [];
          const fy = [];
          const ft = [];
          const length = 0.4 * sceneExtent / Math.sqrt(allRobots.length);
          for (const i of snapshotIndices(swarm.t, snapshots)) {
            const label = ' at t = ' + fmt(swarm.t[i]) + ' s';
            const h = swarm.heading ? swarm.heading[i] : [];
            swarm.x[i].forEach((x, k) => {
              const y = swarm.y[i][k];
              const a = isNumber(h[k]) ? h[k] : 0;
              fx.push(x, isNumber(x) ? x + length * Math.cos(a) : null, null);
              fy.push(y, isNumber(y) ? y + length * Math.sin(a) : null, null);
              ft.push(allRobots[k] + label, allRobots[k] + label, '');
            });
          }
          traces.push({type: 'scatter', mode: 'lines', name: 'all ' + allRobots.length + ' robots (every ' + every + ' s)',
                       x: fx, y: fy, text: ft, hoverinfo: 'text', line: {color: 'rgba(60,60,60,0.7)', width: 2.5}});
        } else {
          // Formation polygons through the robots in order, closed.
          const keys = poseKeys();
          const fx = [];
          const fy = [];
          const ft = [];
          for (const i of snapshotIndices(t0, snapshots)) {
            const points = robots.map((r) => robotPose(r, i, keys));
            if (points.length > 2) points.push(points[0]);
            for (const p of points) { fx.push(p.x); fy.push(p.y); ft.push('t = ' + fmt(t0[i]) + ' s'); }
            fx.push(null); fy.push(null); ft.push('');
          }
          traces.push({type: 'scatter', mode: 'lines+markers', name: 'formation (every ' + every + ' s)',
                       x: fx, y: fy, text: ft, hoverinfo: 'text',
                       line: {color: 'rgba(90,90,90,0.75)', width: 1.2}, marker: {color: '#555', size: 5}});
        }
        const arrowLength = sceneExtent / 14;
        const last = t0.length - 1;
        traces.push(poseArrows(robots.map((r) => robotPose(r, 0, ['x_ref', 'y_ref', 'heading_ref'])),
                               'start poses', '#2e7d32', arrowLength));
        traces.push(poseArrows(robots.map((r) => robotPose(r, last, ['x_ref', 'y_ref', 'heading_ref'])),
                               'goal poses', '#b71c1c', arrowLength));
        if (anchors.length) traces.push(anchorTrace());
        if (safetyMarks.length) traces.push(safetyMarkTrace());
        return {traces: traces, layout: equalAspectLayout({height: aspectHeight(plotWidth('fig-paths'), isRun ? 2 : 1)})};
      }, {tall: true});
  }

  // ---------------------------------------------------------------------------------------------
  // Playback: the robots as oriented triangles, a time slider, play/pause, and the distance errors now.

  {
    const s = section('playback', 'Playback',
      'The ' + (isRun ? 'simulated' : 'planned') + ' motion over time. Robots are drawn as triangles pointing ' +
      'along their heading, enlarged so that they can be seen (not to scale).' +
      (swarm ? ' Every one of the ' + allRobots.length + ' robots is drawn, at ' + swarm.t.length + ' instants.' : ''));
    // The playback's frames: the swarm's for a large formation, else the drawn samples. si(i) is the drawn
    // sample nearest to frame i.
    const pt = swarm ? swarm.t : t0;
    const si = (i) => (swarm ? nearestIndex(t0, pt[i]) : i);
    const swarmColumn = robots.map((r) => allRobots.indexOf(r));  // each drawn robot's place in a swarm frame
    const panel = el('div', {class: 'playback'});
    s.appendChild(panel);
    const controls = el('div', {class: 'playback-controls'});
    const play = el('button', {id: 'playback-play', type: 'button', class: 'play', text: '▶ Play',
                               'aria-label': 'Play'});
    const slider = el('input', {id: 'playback-slider', type: 'range', min: '0', max: String(Math.max(pt.length - 1, 0)),
                                step: '1', value: '0', 'aria-label': 'Time'});
    const speed = el('select', {id: 'playback-speed', 'aria-label': 'Playback speed'});
    const defaultSpeed = niceSpeed(isNumber(duration) ? duration / 20 : 1);
    for (const v of [0.5, 1, 2, 5, 10, 20, 50, 100]) {
      const o = el('option', {value: String(v), text: v + '×'});
      if (v === defaultSpeed) o.selected = true;
      speed.appendChild(o);
    }
    const clock = el('output', {id: 'playback-time', class: 'clock', text: ''});
    controls.append(play, slider, speed, clock);
    panel.appendChild(controls);
    const body = el('div', {class: 'playback-body'});
    panel.appendChild(body);
    const plotHolder = el('div', {class: 'playback-plot'});
    const side = el('div', {class: 'playback-side'});
    body.append(plotHolder, side);
    side.appendChild(el('h3', {text: 'Formation now'}));
    const errorTable = table(side, 'playback-errors', ['pair', 'desired (m)', 'distance (m)', 'error (m)'],
                             pairs.map((p) => [p.a + '–' + p.b, p.desired_m, null, null]), {rowHeaders: true});
    side.appendChild(el('h3', {text: 'Robots now'}));
    const robotTable = table(side, 'playback-robots', ['robot', 'x (m)', 'y (m)', 'heading (°)', 'v (m/s)'],
                             robots.map((r) => [r, null, null, null, null]), {rowHeaders: true});

    const keys = poseKeys();
    const size = sceneExtent / 28;
    const robotTraceIndices = [];
    let formationTraceIndex = -1;
    let estimateTraceIndex = -1;
    let lookaheadTraceIndex = -1;
    let swarmTraceIndex = -1;
    let cursorPlot = null;
    let graph = null;

    function triangle(p) {
      if (!isNumber(p.x) || !isNumber(p.y) || !isNumber(p.heading)) return {x: [], y: []};
      const c = Math.cos(p.heading);
      const sn = Math.sin(p.heading);
      const local = [[1, 0], [-0.6, 0.55], [-0.35, 0], [-0.6, -0.55], [1, 0]];
      return {x: local.map(([a, b]) => p.x + size * (a * c - b * sn)),
              y: local.map(([a, b]) => p.y + size * (a * sn + b * c))};
    }

    /** Every robot at swarm frame i: positions, and marker angles (clockwise degrees from up). */
    function swarmAt(i) {
      const h = swarm.heading ? swarm.heading[i] : null;
      return {x: swarm.x[i], y: swarm.y[i],
              angle: swarm.x[i].map((x, k) => (h && isNumber(h[k]) ? 90 - h[k] * 180 / Math.PI : 0))};
    }

    /** Markers about half the distance between robots if they were spread evenly, 4 to 12 px. */
    function swarmMarkerSize() {
      return Math.max(4, Math.min(12, Math.round(0.5 * plotWidth('fig-playback') / Math.sqrt(allRobots.length))));
    }

    function formationAt(i) {
      const points = robots.map((r) => robotPose(r, i, keys));
      if (points.length > 2) points.push(points[0]);
      return {x: points.map((p) => p.x), y: points.map((p) => p.y)};
    }

    figure(plotHolder, 'fig-playback', 'Formation playback',
      'Slider or ▶ to move in time; faint lines are the full paths' + (isRun ? ', crosses the UWB estimates' : '') +
      (isRun && robots.some((r) => hasData(arr(seriesOf(r), 'x_look'))) ? ', circles the look-ahead points.' : '.'),
      () => {
        const traces = obstacleTraces();
        if (swarm) {
          // One trace per colour, its robots' paths apart: each frame redraws every trace of the figure,
          // and Plotly's cost per trace, not per point, is what makes a step slow.
          const byColor = new Map();
          robots.forEach((r, i) => {
            const ser = seriesOf(r);
            const color = robotColor(i);
            if (!byColor.has(color)) byColor.set(color, {x: [], y: [], names: []});
            const path = byColor.get(color);
            if (path.x.length) { path.x.push(null); path.y.push(null); }
            path.x.push(...arr(ser, keys[0]));
            path.y.push(...arr(ser, keys[1]));
            path.names.push(r);
          });
          for (const [color, path] of byColor) {
            traces.push({type: 'scatter', mode: 'lines', name: path.names.join(', ') + ' paths', showlegend: false,
                         hoverinfo: 'skip', x: path.x, y: path.y, line: {color: color, width: 1.2}, opacity: 0.35});
          }
        } else {
          robots.forEach((r, i) => {
            const ser = seriesOf(r);
            traces.push({type: 'scatter', mode: 'lines', name: r + ' path', showlegend: false, hoverinfo: 'skip',
                         x: arr(ser, keys[0]), y: arr(ser, keys[1]),
                         line: {color: robotColor(i), width: 1.2}, opacity: 0.35});
          });
        }
        if (swarm) {
          const leader = seriesOf(robots[0]);
          traces.push({type: 'scatter', mode: 'lines', name: robots[0] + ' planned path', hoverinfo: 'skip',
                       x: arr(leader, 'x_ref'), y: arr(leader, 'y_ref'), line: {color: '#1a1a1a', width: 1.4, dash: 'dash'}});
          swarmTraceIndex = traces.length;
          robotTraceIndices.push(traces.length);
          const m = swarmAt(0);
          traces.push({type: 'scatter', mode: 'markers', name: 'all ' + allRobots.length + ' robots', x: m.x, y: m.y,
                       hovertext: allRobots, hoverinfo: 'text',
                       marker: {symbol: 'triangle-up', size: swarmMarkerSize(), angle: m.angle,
                                color: allRobots.map((r, k) => (swarmColumn.includes(k) ? robotColor(swarmColumn.indexOf(k)) : '#7a7a7a')),
                                line: {color: '#111', width: 0.5}}});
        } else {
          formationTraceIndex = traces.length;
          const f = formationAt(0);
          traces.push({type: 'scatter', mode: 'lines', name: 'formation', x: f.x, y: f.y, hoverinfo: 'skip',
                       line: {color: '#666', width: 1.2, dash: 'dot'}});
          robots.forEach((r, i) => {
            robotTraceIndices.push(traces.length);
            const tri = triangle(robotPose(r, 0, keys));
            traces.push({type: 'scatter', mode: 'lines', name: r, x: tri.x, y: tri.y, fill: 'toself',
                         fillcolor: robotColor(i), line: {color: '#111', width: 1}, hoverinfo: 'name'});
          });
        }
        if (isRun && robots.some((r) => hasData(arr(seriesOf(r), 'x_est')))) {
          estimateTraceIndex = traces.length;
          traces.push({type: 'scatter', mode: 'markers', name: 'UWB estimates', hoverinfo: 'skip',
                       x: robots.map((r) => arr(seriesOf(r), 'x_est')[si(0)]),
                       y: robots.map((r) => arr(seriesOf(r), 'y_est')[si(0)]),
                       marker: {symbol: 'x-thin', size: 11, line: {width: 2, color: robots.map((r, i) => robotColor(i))}}});
        }
        if (isRun && robots.some((r) => hasData(arr(seriesOf(r), 'x_look')))) {
          lookaheadTraceIndex = traces.length;
          traces.push({type: 'scatter', mode: 'markers', name: 'look-ahead points', hoverinfo: 'skip',
                       x: robots.map((r) => arr(seriesOf(r), 'x_look')[si(0)]),
                       y: robots.map((r) => arr(seriesOf(r), 'y_look')[si(0)]),
                       marker: {symbol: 'circle-open', size: 10, line: {width: 2, color: robots.map((r, i) => robotColor(i))}}});
        }
        if (anchors.length) traces.push(anchorTrace());
        const pad = size * 1.5;
        return {traces: traces, layout: equalAspectLayout({
          xaxis: axis('x (m)', {range: [xRange[0] - pad, xRange[1] + pad]}),
          yaxis: axis('y (m)', {range: [yRange[0] - pad, yRange[1] + pad], scaleanchor: 'x', scaleratio: 1}),
          uirevision: 'playback',
        })};
      }, {tall: true});

    // The pair errors over the whole time, with a cursor at the current time.
    const pe = DATA.pair_errors || {};
    const peT = Array.isArray(pe.t) ? pe.t : [];
    const errorKeys = pairs.filter((p) => Array.isArray(pe[pairKey(p)]));
    figure(side, 'fig-playback-errors', 'Distance errors', null, () => ({
      traces: errorKeys.map((p, i) => ({type: 'scatter', mode: 'lines', name: p.a + '–' + p.b, x: peT,
                                        y: pe[pairKey(p)], line: {width: 1.5, color: ROBOT_COLORS[(i + 4) % 8]}})),
      layout: baseLayout({
        height: 240, margin: {l: 62, r: 12, t: 10, b: 50},
        xaxis: timeAxis(peT), yaxis: axis('error (m)', {range: errorRange(errorKeys.map((p) => pe[pairKey(p)]), 0.01)}),
        showlegend: true,
        legend: {orientation: 'h', x: 0, y: 1.02, yanchor: 'bottom', font: {size: 11}},
        shapes: [cursorShape(peT.length ? peT[0] : 0)],
      }),
    }));

    function cursorShape(time) {
      return {type: 'line', xref: 'x', yref: 'paper', x0: time, x1: time, y0: 0, y1: 1,
              line: {color: '#b71c1c', width: 1.5}};
    }

    function niceSpeed(v) {
      const options = [0.5, 1, 2, 5, 10, 20, 50, 100];
      let best = options[0];
      for (const o of options) if (Math.abs(Math.log(o / v)) < Math.abs(Math.log(best / v))) best = o;
      return best;
    }

    const state = {index: 0, playing: false, lastFrame: null, simTime: pt.length ? pt[0] : 0};

    function setCell(tableNode, row, col, value) {
      const cell = tableNode.tBodies[0].rows[row].cells[col];
      cell.textContent = fmt(value);
      return cell;
    }

    function draw(i) {
      state.index = i;
      slider.value = String(i);
      const time = pt[i];
      clock.textContent = 't = ' + (isNumber(time) ? time.toFixed(2) : '—') + ' s / ' +
                          (isNumber(duration) ? duration.toFixed(1) : '—') + ' s';
      const j = si(i);  // the drawn sample nearest to frame i
      if (graph && swarm) {
        const m = swarmAt(i);
        const update = {x: [m.x], y: [m.y], 'marker.angle': [m.angle]};
        const indices = [swarmTraceIndex];
        if (estimateTraceIndex >= 0) {
          update.x.push(robots.map((r) => arr(seriesOf(r), 'x_est')[j]));
          update.y.push(robots.map((r) => arr(seriesOf(r), 'y_est')[j]));
          update['marker.angle'].push(0);
          indices.push(estimateTraceIndex);
        }
        if (lookaheadTraceIndex >= 0) {
          update.x.push(robots.map((r) => arr(seriesOf(r), 'x_look')[j]));
          update.y.push(robots.map((r) => arr(seriesOf(r), 'y_look')[j]));
          update['marker.angle'].push(0);
          indices.push(lookaheadTraceIndex);
        }
        Plotly.restyle(graph, update, indices);
      } else if (graph) {
        const xs = [];
        const ys = [];
        robots.forEach((r) => { const tri = triangle(robotPose(r, i, keys)); xs.push(tri.x); ys.push(tri.y); });
        const f = formationAt(i);
        xs.push(f.x); ys.push(f.y);
        const indices = robotTraceIndices.concat([formationTraceIndex]);
        if (estimateTraceIndex >= 0) {
          xs.push(robots.map((r) => arr(seriesOf(r), 'x_est')[i]));
          ys.push(robots.map((r) => arr(seriesOf(r), 'y_est')[i]));
          indices.push(estimateTraceIndex);
        }
        if (lookaheadTraceIndex >= 0) {
          xs.push(robots.map((r) => arr(seriesOf(r), 'x_look')[i]));
          ys.push(robots.map((r) => arr(seriesOf(r), 'y_look')[i]));
          indices.push(lookaheadTraceIndex);
        }
        Plotly.restyle(graph, {x: xs, y: ys}, indices);
      }
      if (cursorPlot && isNumber(time)) Plotly.relayout(cursorPlot, {shapes: [cursorShape(time)]});
      const poses = {};
      robots.forEach((r, k) => {
        // With the swarm, the positions at its frame; the speed at the nearest drawn sample.
        const n = swarmColumn[k];
        const p = swarm ? {x: swarm.x[i][n], y: swarm.y[i][n], heading: swarm.heading ? swarm.heading[i][n] : null, label: r}
                        : robotPose(r, i, keys);
        poses[r] = p;
        setCell(robotTable, k, 1, p.x);
        setCell(robotTable, k, 2, p.y);
        setCell(robotTable, k, 3, isNumber(p.heading) ? p.heading * 180 / Math.PI : null);
        setCell(robotTable, k, 4, arr(seriesOf(r), isRun ? 'v' : 'v_ref')[j]);
      });
      const q = isNumber(time) ? nearestIndex(peT, time) : -1;
      pairs.forEach((p, k) => {
        // The error as computed by formation (full precision), else from the positions drawn.
        const given = q >= 0 && Array.isArray(pe[pairKey(p)]) ? pe[pairKey(p)][q] : null;
        const a = poses[p.a];
        const b = poses[p.b];
        const drawn = a && b && isNumber(a.x) && isNumber(b.x) ? Math.hypot(a.x - b.x, a.y - b.y) : null;
        const e = isNumber(given) ? given : isNumber(drawn) && isNumber(p.desired_m) ? drawn - p.desired_m : null;
        const d = isNumber(given) && isNumber(p.desired_m) ? p.desired_m + given : drawn;
        setCell(errorTable, k, 2, d);
        const cell = setCell(errorTable, k, 3, e);
        const rel = isNumber(e) && p.desired_m ? Math.abs(e) / p.desired_m : 0;
        cell.className = 'num' + (rel > 0.1 ? ' bad' : rel > 0.02 ? ' warn' : '');
      });
    }

    function frame(now) {
      if (!state.playing) return;
      if (state.lastFrame !== null) {
        state.simTime += (now - state.lastFrame) / 1000 * Number(speed.value);
      }
      state.lastFrame = now;
      const end = pt[pt.length - 1];
      if (state.simTime >= end) {
        state.simTime = end;
        draw(pt.length - 1);
        pause();
        return;
      }
      const i = nearestIndex(pt, state.simTime);
      if (i !== state.index) draw(i);
      requestAnimationFrame(frame);
    }

    function playNow() {
      if (pt.length < 2) return;
      if (state.index >= pt.length - 1) { state.index = 0; state.simTime = pt[0]; }
      state.simTime = pt[state.index];
      state.playing = true;
      state.lastFrame = null;
      play.textContent = '❚❚ Pause';
      play.setAttribute('aria-label', 'Pause');
      play.classList.add('playing');
      requestAnimationFrame(frame);
    }

    function pause() {
      state.playing = false;
      play.textContent = '▶ Play';
      play.setAttribute('aria-label', 'Play');
      play.classList.remove('playing');
    }

    play.addEventListener('click', () => (state.playing ? pause() : playNow()));
    slider.addEventListener('input', () => {
      const i = Number(slider.value);
      state.simTime = pt[i];
      draw(i);
    });

    report.playback = {
      get index() { return state.index; },
      get time() { return pt[state.index]; },
      get playing() { return state.playing; },
      get frames() { return pt.length; },
      robotTraces: robotTraceIndices,
      get swarmTrace() { return swarmTraceIndex; },
      setIndex: (i) => { state.simTime = pt[i]; draw(Math.max(0, Math.min(pt.length - 1, i))); },
      play: playNow,
      pause: pause,
      attach: () => {
        graph = document.getElementById('fig-playback');
        cursorPlot = document.getElementById('fig-playback-errors');
        draw(state.index);
      },
    };
    draw(0);
  }

  // ---------------------------------------------------------------------------------------------
  // Fig. 7: desired against UWB-estimated positions (run).

  /** Layout of one row of plots per robot, sharing the t axis; the robot's name heads each row. */
  function robotRowsLayout(count, yTitle, t, extra) {
    const gap = 0.07;
    const h = (1 - gap * (count - 1)) / count;
    const layout = baseLayout(Object.assign({height: 120 + 210 * count, annotations: [], shapes: [],
                                             margin: {l: 76, r: 24, t: 30, b: 60}}, extra || {}));
    layout.legend.y = -0.4 / count;
    for (let k = 0; k < count; ++k) {
      const suffix = k === 0 ? '' : String(k + 1);
      const top = 1 - k * (h + gap);
      const last = k === count - 1;
      layout['xaxis' + suffix] = k === 0
        ? timeAxis(t, {anchor: 'y', showticklabels: last, title: last ? {text: 't (s)'} : {text: ''}})
        : axis(last ? 't (s)' : '', {anchor: 'y' + suffix, matches: 'x', showticklabels: last});
      layout['yaxis' + suffix] = axis(yTitle, {domain: [top - h, top], anchor: 'x' + suffix});
      layout.annotations.push({text: '<b>' + rowRobots[k] + '</b>', xref: 'paper', yref: 'paper', x: 0, xanchor: 'left',
                               y: top, yanchor: 'bottom', showarrow: false, font: {size: 14}});
    }
    return layout;
  }

  function axisRefs(k) { const suffix = k === 0 ? '' : String(k + 1); return {xaxis: 'x' + suffix, yaxis: 'y' + suffix}; }

  if (isRun) {
    const s = section('estimates', 'Desired and UWB-estimated positions',
      'Each robot\'s desired (reference) positions against the positions estimated from the UWB ranges ' +
      '(Fig. 7 of the paper), and the errors over time.');
    figure(s, 'fig-estimates', 'Desired and estimated positions', 'Dots: UWB estimates; lines: desired positions.', () => {
      const traces = [];
      robots.forEach((r, i) => {
        const ser = seriesOf(r);
        traces.push({type: 'scatter', mode: 'markers', name: r + ' estimated', legendgroup: r,
                     x: thin(arr(ser, 'x_est'), 500), y: thin(arr(ser, 'y_est'), 500),
                     marker: {color: robotColor(i), size: 5, opacity: 0.45, symbol: 'circle'}});
        traces.push({type: 'scatter', mode: 'lines', name: 'desired', legendgroup: 'desired', showlegend: i === 0, legendrank: 2000,
                     x: arr(ser, 'x_ref'), y: arr(ser, 'y_ref'), line: {color: '#1a1a1a', width: 1.2}});
      });
      return {traces: traces, layout: equalAspectLayout({height: aspectHeight(plotWidth('fig-estimates'), 2)})};
    }, {tall: true});
    figure(s, 'fig-estimate-errors', 'Position errors over time',
      'Solid: distance between the desired and the estimated position; dotted: distance between the estimated ' +
      'and the true position (the localization error).', () => {
        const traces = [];
        const layout = robotRowsLayout(rowRobots.length, 'error (m)', t0);
        rowRobots.forEach((r, k) => {
          const ser = seriesOf(r);
          const t = arr(ser, 't');
          const refs = axisRefs(k);
          layout['yaxis' + (k === 0 ? '' : String(k + 1))].rangemode = 'tozero';
          traces.push(Object.assign({type: 'scatter', mode: 'lines', name: '|desired − estimated|', legendgroup: 'de',
                                     showlegend: k === 0, x: t,
                                     y: dist(arr(ser, 'x_ref'), arr(ser, 'y_ref'), arr(ser, 'x_est'), arr(ser, 'y_est')),
                                     line: {color: '#0072B2', width: 1.4}}, refs));
          traces.push(Object.assign({type: 'scatter', mode: 'lines', name: '|estimated − true|', legendgroup: 'et',
                                     showlegend: k === 0, x: t,
                                     y: dist(arr(ser, 'x_est'), arr(ser, 'y_est'), arr(ser, 'x'), arr(ser, 'y')),
                                     line: {color: '#D55E00', width: 1.1, dash: 'dot'}}, refs));
        });
        return {traces: traces, layout: layout};
      }, {tall: true});
  }

  // ---------------------------------------------------------------------------------------------
  // Fig. 8: each pair's distance error.

  {
    const pe = DATA.pair_errors || {};
    const peT = Array.isArray(pe.t) ? pe.t : [];
    const s = section('distance-errors', 'Formation distance errors',
      'Distance between each pair of robots minus the desired distance (Fig. 8 of the paper), ' +
      (isRun ? 'from the true positions of the simulation.' : 'from the planned references.'));
    figure(s, 'fig-pair-errors', 'Distance errors of the formation', null, () => ({
      traces: pairs.filter((p) => Array.isArray(pe[pairKey(p)])).map((p, i) => ({
        type: 'scatter', mode: 'lines', name: pairLabel(p), x: peT, y: pe[pairKey(p)],
        line: {width: 2, color: ROBOT_COLORS[(i + 4) % 8]}})),
      layout: baseLayout({xaxis: timeAxis(peT),
                          yaxis: axis('distance − desired (m)', {zeroline: true, zerolinecolor: '#999',
                                                                  range: errorRange(pairs.map((p) => pe[pairKey(p)] || []), 0.01)}),
                          hovermode: 'x unified'}),
    }));
  }

  // ---------------------------------------------------------------------------------------------
  // With obstacles or an arena: each robot's clearance over time, against robot.clearance.

  if (robots.some((r) => hasData(arr(seriesOf(r), 'clearance_ref')))) {
    const required = isNumber((scenario.robot || {}).clearance) ? scenario.robot.clearance : 0;
    const s = section('clearance', 'Clearance from the obstacles',
      'The room each robot\'s footprint keeps from the nearest obstacle or the arena\'s wall: the distance from ' +
      'its centre minus robot.radius, negative where it overlaps. The dashed line is robot.clearance, ' +
      'below which a plan is refused.');
    figure(s, 'fig-clearance', 'Clearance of every robot',
      isRun ? 'Dashed: planned references; solid: simulated (true) positions.' : 'Planned references.', () => {
        const traces = [];
        const all = [];
        robots.forEach((r, i) => {
          const ser = seriesOf(r);
          const t = arr(ser, 't');
          traces.push({type: 'scatter', mode: 'lines', name: r + (isRun ? ' planned' : ''), x: t,
                       y: arr(ser, 'clearance_ref'), legendgroup: r,
                       line: {color: robotColor(i), width: isRun ? 1.4 : 2, dash: isRun ? 'dash' : 'solid'}});
          all.push(arr(ser, 'clearance_ref'));
          if (isRun && hasData(arr(ser, 'clearance'))) {
            traces.push({type: 'scatter', mode: 'lines', name: r + ' simulated', x: t, y: arr(ser, 'clearance'),
                         legendgroup: r, line: {color: robotColor(i), width: 2}});
            all.push(arr(ser, 'clearance'));
          }
        });
        const range = finiteRange(all.concat([[0, required]]));
        const pad = 0.05 * (range[1] - range[0]) + 0.1;
        return {traces: traces, layout: baseLayout({
          xaxis: timeAxis(t0),
          yaxis: axis('clearance (m)', {range: [range[0] - pad, range[1] + pad]}),
          shapes: [{type: 'line', xref: 'paper', yref: 'y', x0: 0, x1: 1, y0: required, y1: required,
                    line: {color: '#b71c1c', width: 1.5, dash: 'dash'}}],
          hovermode: 'x unified',
        })};
      });
  }

  // ---------------------------------------------------------------------------------------------
  // The safety filters: the least distance between any two robots over time, and when the filters acted.

  if (safety && hasData(safety.min_distance_m)) {
    const s = section('safety', 'Safety filter',
      'The least true distance between any two robots at each drawn instant (all robots, not only the drawn ' +
      'ones), against contact (2·robot.radius, red) and the distance the filters keep (2·robot.radius + ' +
      'safety.margin, orange). Red bars along the time axis: when a drawn robot\'s filter changed its ' +
      'command' + (safety.mark_count > safetyMarks.length ? ' (the first ' + safetyMarks.length + ' of ' +
      safety.mark_count + ' stretches)' : '') + '; the crosses on the paths show where.');
    figure(s, 'fig-safety', 'Least distance between robots and the filters\' interventions', null, () => {
      const t = Array.isArray(safety.t) ? safety.t : [];
      const traces = [{type: 'scatter', mode: 'lines', name: 'least distance', x: t, y: safety.min_distance_m,
                       line: {color: '#1565c0', width: 2}}];
      const level = (name, y, color) => ({type: 'scatter', mode: 'lines', name: name, x: [t[0], t[t.length - 1]],
                                          y: [y, y], hoverinfo: 'name+y', line: {color: color, width: 1.5, dash: 'dash'}});
      traces.push(level('contact (2·radius)', safety.contact_m, '#b71c1c'));
      traces.push(level('kept by the filters', safety.safety_distance_m, '#ef6c00'));
      const range = finiteRange([safety.min_distance_m, [0, safety.safety_distance_m]]);
      const top = Math.min(range[1], 4 * safety.safety_distance_m) * 1.05;
      if (safetyMarks.length) {
        // Each stretch as a bar at the bottom of the plot, from its first to its last step.
        const x = [];
        const y = [];
        const text = [];
        for (const m of safetyMarks) {
          x.push(m.start_s, Math.max(m.end_s, m.start_s + 0.01), null);
          y.push(0, 0, null);
          text.push(markText(m), markText(m), '');
        }
        traces.push({type: 'scatter', mode: 'lines', name: 'filter acted', x: x, y: y, text: text, hoverinfo: 'text',
                     line: {color: '#d50000', width: 10}});
      }
      return {traces: traces, layout: baseLayout({xaxis: timeAxis(t), yaxis: axis('distance (m)', {range: [0, top]}),
                                                  hovermode: 'closest'})};
    });
  }

  // ---------------------------------------------------------------------------------------------
  // Fig. 9: velocity profiles with the left and right wheels; the angular velocities.

  {
    const s = section('velocities', 'Velocity profiles',
      'Each robot\'s linear velocity with its left and right wheel speeds (Fig. 9 of the paper)' +
      (isRun ? ': planned references as solid lines, simulated (true) velocities as dotted lines.' : '.') +
      ' Grey dotted lines: the wheel speed limits; red dashed lines: the first time a limit is broken.');
    figure(s, 'fig-velocities', 'Velocity profiles of all robots', null, () => {
      const traces = [];
      const layout = robotRowsLayout(rowRobots.length, 'velocity (m/s)', t0);
      const tMid = t0.length ? (t0[0] + t0[t0.length - 1]) / 2 : 0;
      rowRobots.forEach((r, k) => {
        const ser = seriesOf(r);
        const t = arr(ser, 't');
        const refs = axisRefs(k);
        const kinds = [['centre', 'v'], ['left', 'v_left'], ['right', 'v_right']];
        for (const [w, key] of kinds) {
          traces.push(Object.assign({type: 'scatter', mode: 'lines', name: WHEEL[w].name + (isRun ? ' (plan)' : ''),
                                     legendgroup: w + '-ref', showlegend: k === 0, x: t, y: arr(ser, key + '_ref'),
                                     line: {color: WHEEL[w].color, width: 2}}, refs));
        }
        if (isRun) {
          for (const [w, key] of kinds) {
            traces.push(Object.assign({type: 'scatter', mode: 'lines', name: WHEEL[w].name + ' (simulated)',
                                       legendgroup: w + '-sim', showlegend: k === 0, x: t, y: arr(ser, key),
                                       line: {color: WHEEL[w].color, width: 1.2, dash: 'dot'}}, refs));
          }
        }
        const info = planRobots.find((p) => p && p.name === r);
        if (info && isNumber(info.max_wheel_speed_mps)) {
          for (const sign of [1, -1]) {
            layout.shapes.push({type: 'line', xref: refs.xaxis + ' domain', yref: refs.yaxis, x0: 0, x1: 1,
                                y0: sign * info.max_wheel_speed_mps, y1: sign * info.max_wheel_speed_mps,
                                line: {color: '#888', width: 1, dash: 'dot'}});
          }
        }
        for (const v of (info && Array.isArray(info.violations) ? info.violations : [])) {
          if (!isNumber(v.first_time_s)) continue;
          layout.shapes.push({type: 'line', xref: refs.xaxis, yref: refs.yaxis + ' domain', x0: v.first_time_s,
                              x1: v.first_time_s, y0: 0, y1: 1, line: {color: '#c62828', width: 1.5, dash: 'dash'}});
          layout.annotations.push({text: ' ' + (v.kind || 'limit').replace(/_/g, ' ') + ' ' + fmt(v.value) + ' > ' +
                                         fmt(v.limit) + ' at ' + fmt(v.first_time_s) + ' s ',
                                   xref: refs.xaxis, yref: refs.yaxis + ' domain', x: v.first_time_s, y: 0.03,
                                   xanchor: v.first_time_s < tMid ? 'left' : 'right', yanchor: 'bottom', showarrow: false,
                                   font: {size: 12, color: '#c62828'}, bgcolor: 'rgba(255,255,255,0.85)'});
        }
      });
      return {traces: traces, layout: layout};
    }, {tall: true});

    figure(s, 'fig-angular', 'Angular velocities',
      isRun ? 'Solid: planned references; dotted: simulated.' : 'Planned references.', () => {
        const traces = [];
        const trusted = [];
        const noisy = [];
        robots.forEach((r, i) => {
          const ser = seriesOf(r);
          trusted.push(arr(ser, 'omega_ref'));
          traces.push({type: 'scatter', mode: 'lines', name: r + (isRun ? ' (plan)' : ''), legendgroup: r,
                       x: arr(ser, 't'), y: arr(ser, 'omega_ref'), line: {color: robotColor(i), width: 2}});
          if (isRun) {
            noisy.push(arr(ser, 'omega'));
            traces.push({type: 'scatter', mode: 'lines', name: r + ' (simulated)', legendgroup: r, x: arr(ser, 't'),
                         y: arr(ser, 'omega'), line: {color: robotColor(i), width: 1.2, dash: 'dot'}});
          }
        });
        return {traces: traces, layout: baseLayout({
          xaxis: timeAxis(t0),
          yaxis: axis('ω (rad/s)', {zeroline: true, zerolinecolor: '#bbb', range: robustRange(trusted, noisy)}),
          hovermode: 'x unified'})};
      });
  }

  // ---------------------------------------------------------------------------------------------
  // Fig. 10-11: desired against calculated velocities, by the paper's method and the exact one.

  /** Rows of robots, columns of (v, ω), all sharing the t axis. */
  function twoColumnLayout(count, titles) {
    const gapY = 0.07;
    const gapX = 0.1;
    const h = (1 - gapY * (count - 1)) / count;
    const w = (1 - gapX) / 2;
    const layout = baseLayout({height: 120 + 210 * count, annotations: [], margin: {l: 76, r: 24, t: 30, b: 60}});
    layout.legend.y = -0.4 / count;
    for (let k = 0; k < count; ++k) {
      const top = 1 - k * (h + gapY);
      const last = k === count - 1;
      for (let c = 0; c < 2; ++c) {
        const n = 2 * k + c + 1;
        const suffix = n === 1 ? '' : String(n);
        const common = {domain: c === 0 ? [0, w] : [w + gapX, 1], anchor: 'y' + suffix, showticklabels: last};
        layout['xaxis' + suffix] = n === 1
          ? timeAxis(t0, Object.assign(common, {title: {text: last ? 't (s)' : ''}}))
          : axis(last ? 't (s)' : '', Object.assign(common, {matches: 'x'}));
        layout['yaxis' + suffix] = axis(titles[c], {domain: [top - h, top], anchor: 'x' + suffix});
      }
      layout.annotations.push({text: '<b>' + rowRobots[k] + '</b>', xref: 'paper', yref: 'paper', x: 0, xanchor: 'left',
                               y: top, yanchor: 'bottom', showarrow: false, font: {size: 14}});
    }
    return layout;
  }

  function cellRefs(k, c) {
    const n = 2 * k + c + 1;
    const suffix = n === 1 ? '' : String(n);
    return {xaxis: 'x' + suffix, yaxis: 'y' + suffix};
  }

  function clipNote(layout, clipped) {
    if (!clipped) return;
    layout.annotations.push({text: 'Some spikes of the paper\'s method are beyond the y ranges: zoom out (double-click) to see them.',
                             xref: 'paper', yref: 'paper', x: 1, xanchor: 'right', y: 1, yanchor: 'bottom', yshift: 8,
                             showarrow: false, font: {size: 12, color: '#5b5b5b'}});
  }

  {
    const s = section('velocity-methods', 'Desired and calculated velocities',
      'The exact reference velocities (rigid-body motion of the formation) against the velocities calculated ' +
      'by the paper\'s method (numerical differentiation, eq. 10–14 and 22–25; Fig. 10 of the paper)' +
      (isRun ? ' and against the simulated velocities' : '') + ', and their errors (Fig. 11).');
    // Two columns (v, ω), a row a robot: `cell` draws one cell with `line` and gives the series whose y range
    // is kept whole (`keep`) and those fitted robustly (`fit`).
    const velocityGrid = (titles, cell) => () => {
      const traces = [];
      const layout = twoColumnLayout(rowRobots.length, titles);
      let clipped = false;
      rowRobots.forEach((r, k) => {
        const ser = seriesOf(r);
        const t = arr(ser, 't');
        [['v', 0], ['omega', 1]].forEach(([q, c]) => {
          const refs = cellRefs(k, c);
          const line = (name, group, y, style) => traces.push(Object.assign({type: 'scatter', mode: 'lines',
            name: name, legendgroup: group, showlegend: k === 0 && c === 0, x: t, y: y, line: style}, refs));
          const {keep, fit} = cell(ser, q, line);
          const range = robustRange(keep, fit);
          if (range) { layout[refs.yaxis.replace('y', 'yaxis')].range = range; clipped = true; }
        });
      });
      clipNote(layout, clipped);
      return {traces: traces, layout: layout};
    };
    figure(s, 'fig-velocity-compare', 'Desired and calculated velocities', null,
      velocityGrid(['v (m/s)', 'ω (rad/s)'], (ser, q, line) => {
        line('calculated (paper)', 'paper', arr(ser, q + '_paper'), METHOD.paper);
        if (isRun) line('simulated', 'actual', arr(ser, q), METHOD.actual);
        line('desired (exact)', 'exact', arr(ser, q + '_ref'), METHOD.exact);
        return {keep: [arr(ser, q + '_ref')], fit: [arr(ser, q + '_paper')].concat(isRun ? [arr(ser, q)] : [])};
      }), {tall: true});
    figure(s, 'fig-velocity-errors', 'Velocity errors',
      'Calculated minus desired' + (isRun ? ', and simulated minus desired.' : '.'),
      velocityGrid(['v error (m/s)', 'ω error (rad/s)'], (ser, q, line) => {
        const paper = diff(arr(ser, q + '_paper'), arr(ser, q + '_ref'));
        line('paper − exact', 'paper', paper, METHOD.paper);
        const actual = isRun ? diff(arr(ser, q), arr(ser, q + '_ref')) : [];
        if (isRun) line('simulated − exact', 'actual', actual, METHOD.actual);
        return {keep: [], fit: [paper, actual]};
      }), {tall: true});
  }

  // ---------------------------------------------------------------------------------------------
  // Fig. 12-15: the wheel controllers' step responses with and without PID, with their metrics.

  if (isRun) {
    const steps = DATA.step_responses || {};
    const s = section('step-responses', 'Step responses',
      'The linear and angular velocity step responses of the wheel controllers with and without PID ' +
      '(Fig. 12–15 of the paper), and their metrics.');
    const grid = el('div', {class: 'two-up'});
    s.appendChild(grid);
    for (const [name, title, figs] of [['linear', 'Linear velocity', 'Fig. 12 and 14'],
                                       ['angular', 'Angular velocity', 'Fig. 13 and 15']]) {
      const step = steps[name] || {};
      const unit = step.unit || (name === 'linear' ? 'm/s' : 'rad/s');
      const cell = el('div', {class: 'step'});
      grid.appendChild(cell);
      figure(cell, 'fig-step-' + name, title + ' step response', '(' + figs + ' of the paper.)', () => {
        const t = Array.isArray(step.t) ? step.t : [];
        const traces = [
          {type: 'scatter', mode: 'lines', name: 'target', x: t, y: t.map(() => (isNumber(step.target) ? step.target : null)),
           line: {color: '#777', width: 1.5, dash: 'dash'}},
          {type: 'scatter', mode: 'lines', name: 'without PID', x: t, y: Array.isArray(step.without_pid) ? step.without_pid : [],
           line: {color: '#D55E00', width: 2}},
          {type: 'scatter', mode: 'lines', name: 'with PID', x: t, y: Array.isArray(step.with_pid) ? step.with_pid : [],
           line: {color: '#0072B2', width: 2.2}},
        ];
        return {traces: traces, layout: baseLayout({xaxis: timeAxis(t),
                                                    yaxis: axis((name === 'linear' ? 'v' : 'ω') + ' (' + unit + ')'),
                                                    hovermode: 'x unified', legend: {orientation: 'h', x: 1, xanchor: 'right',
                                                      y: 0.02, yanchor: 'bottom', bgcolor: 'rgba(255,255,255,0.85)'}})};
      });
      const m = step.metrics || {};
      const rows = [['rise time (s)', 'rise_time_s'], ['overshoot (%)', 'overshoot_percent'],
                    ['settling time (s)', 'settling_time_s'], ['steady-state error (' + unit + ')', 'steady_state_error']]
        .map(([label, key]) => [label, (m.without_pid || {})[key], (m.with_pid || {})[key]]);
      table(cell, 'table-step-' + name, ['metric', 'without PID', 'with PID'], rows, {rowHeaders: true});
    }
  }

  // ---------------------------------------------------------------------------------------------
  // Summary metrics (run), plan and feasibility, scenario.

  if (isRun) {
    const s = section('summary', 'Summary metrics', 'The run\'s metrics; “—” marks a value that is undefined.');
    const made = valueTables(s, 'table-summary', DATA.summary || {});
    if (!made.length) message(s, 'The run has no summary metrics.');
  }

  {
    const s = section('plan', 'Plan and feasibility');
    const rows = [];
    if (plan.path) {
      rows.push(['path kind', plan.path.kind || '—']);
      if (Array.isArray(plan.path.coefficients)) {
        rows.push(['coefficients', plan.path.coefficients.map((c) => (Array.isArray(c) ? '[' + c.map((x) => fmt(x)).join(', ') + ']' : fmt(c))).join(', ')]);
      }
      rows.push(['path length (m)', plan.path.length_m === undefined ? '—' : plan.path.length_m]);
    }
    if (plan.profile) {
      rows.push(['profile kind', plan.profile.kind || '—']);
      for (const [label, key] of [['acceleration time (s)', 'accel_time_s'], ['cruise end (s)', 'cruise_end_s'],
                                  ['duration (s)', 'duration_s'], ['peak speed (m/s)', 'peak_speed_mps']]) {
        rows.push([label, plan.profile[key] === undefined ? null : plan.profile[key]]);
      }
    }
    table(s, 'table-plan', null, rows, {rowHeaders: true, caption: 'path and velocity profile'});
    table(s, 'table-plan-robots', ['robot', 'offset x (m)', 'offset y (m)', 'max speed (m/s)', 'max wheel speed (m/s)',
                                   'feasible', 'violations'],
          planRobots.map((r) => [r.name, Array.isArray(r.offset) ? r.offset[0] : null, Array.isArray(r.offset) ? r.offset[1] : null,
                                 r.max_speed_mps, r.max_wheel_speed_mps,
                                 typeof r.feasible === 'boolean' ? (r.feasible ? 'yes' : 'no') : '—',
                                 Array.isArray(r.violations) ? r.violations.length : 0]),
          {rowHeaders: true, caption: 'robots'});
    const violations = [];
    for (const r of planRobots) {
      for (const v of (Array.isArray(r.violations) ? r.violations : [])) {
        violations.push([r.name, (v.kind || '—').replace(/_/g, ' '), v.first_time_s, v.value, v.limit]);
      }
    }
    if (violations.length) {
      table(s, 'table-violations', ['robot', 'limit broken', 'first time (s)', 'value', 'limit'], violations,
            {rowHeaders: true, caption: 'feasibility violations'});
    } else {
      message(s, 'No violations: every robot can follow its reference within its limits.', 'ok');
    }
  }

  {
    const s = section('scenario', 'Scenario', 'Every scenario key and value used' +
                      (isRun ? ' for this run.' : ' for this plan.'));
    table(s, 'table-scenario', ['key', 'value'], flatten(DATA.scenario || {}, '', []), {rowHeaders: true});
  }

  // ---------------------------------------------------------------------------------------------
  // Draw the figures one after the other, yielding between them so the page stays responsive.

  function nextFrame() { return new Promise((resolve) => requestAnimationFrame(() => resolve())); }

  // A figure of more than LARGE_POINTS points has its line traces thinned to about that many (forSize).
  // Not WebGL: plotly.js's scattergl is not in the embedded basic bundle, its shaders are compiled with
  // eval, which the page's content security policy forbids, and without a GPU it draws more slowly than SVG.
  const LARGE_POINTS = 100000;

  function pointCount(traces) { return traces.reduce((n, t) => n + (Array.isArray(t.x) ? t.x.length : 0), 0); }

  /** True for a line trace whose points carry nothing but x and y (no per-point text, sizes or symbols). */
  function plainLine(trace) {
    if (trace.mode !== 'lines' || !Array.isArray(trace.x) || !Array.isArray(trace.y) || trace.x.length !== trace.y.length) {
      return false;
    }
    return !Array.isArray(trace.text) && !Array.isArray(trace.hovertext) && !trace.fill;
  }

  /**
   * The line trace's points thinned to about `maxPoints`, keeping in each run of consecutive points its
   * lowest and highest (so that spikes stay drawn), the first and the last point, and gaps (null).
   */
  function minMaxThin(trace, maxPoints) {
    const n = trace.x.length;
    if (n <= maxPoints) return;
    const buckets = Math.max(1, Math.floor((maxPoints - 2) / 2));
    const size = (n - 2) / buckets;
    const keep = [0];
    for (let b = 0; b < buckets; ++b) {
      const from = 1 + Math.floor(b * size);
      const to = Math.min(n - 1, 1 + Math.floor((b + 1) * size));
      let lo = -1;
      let hi = -1;
      let gap = -1;
      for (let i = from; i < to; ++i) {
        const v = trace.y[i];
        if (!isNumber(v) || !isNumber(trace.x[i])) { if (gap < 0) gap = i; continue; }
        if (lo < 0 || v < trace.y[lo]) lo = i;
        if (hi < 0 || v > trace.y[hi]) hi = i;
      }
      for (const i of [lo, hi, gap].filter((k) => k >= 0).sort((a, c) => a - c)) if (keep[keep.length - 1] !== i) keep.push(i);
    }
    if (keep[keep.length - 1] !== n - 1) keep.push(n - 1);
    trace.x = keep.map((i) => trace.x[i]);
    trace.y = keep.map((i) => trace.y[i]);
  }

  /** Thins the line traces of a figure of more than LARGE_POINTS points (minMaxThin) to about that many. */
  function forSize(traces) {
    const points = pointCount(traces);
    if (points <= LARGE_POINTS) return;
    const lines = traces.filter(plainLine);
    const budget = Math.max(LARGE_POINTS - (points - pointCount(lines)), 0);
    const each = Math.max(200, Math.floor(budget / Math.max(lines.length, 1)));
    for (const trace of lines) minMaxThin(trace, each);
  }

  async function drawJob(job) {
    const began = performance.now();
    try {
      const {traces, layout} = job.build();
      job.plot.setAttribute('data-series-count', String(traces.length));
      report.figures[job.id].seriesCount = traces.length;
      report.figures[job.id].pointCount = pointCount(traces);
      forSize(traces);
      report.figures[job.id].drawnPointCount = pointCount(traces);
      await Plotly.newPlot(job.plot, traces, layout, Object.assign({}, PLOT_CONFIG, {
        toImageButtonOptions: Object.assign({}, PLOT_CONFIG.toImageButtonOptions, {filename: job.id})}));
    } catch (error) {
      report.errors.push(job.id + ': ' + error.message);
      job.plot.appendChild(el('p', {class: 'error', text: 'This figure could not be drawn: ' + error.message}));
      console.error('figure ' + job.id + ':', error);
    }
    report.timings[job.id] = Math.round(performance.now() - began);
  }

  /** Draws the per-robot figures again for `names` (drawn robots, kept in plan order; at least one). */
  async function setRowRobots(names) {
    const chosen = robots.filter((r) => names.includes(r));
    if (!chosen.length) return rowRobots.slice();
    rowRobots = chosen;
    const chooser = document.getElementById('row-robots');
    if (chooser) for (const o of chooser.options) o.selected = chosen.includes(o.value);
    for (const job of pending) {
      if (ROW_FIGURES.includes(job.id) && report.figures[job.id]) { await drawJob(job); await nextFrame(); }
    }
    return rowRobots.slice();
  }
  Object.defineProperty(report, 'rowRobots', {get: () => rowRobots.slice(), enumerable: true});
  report.setRowRobots = setRowRobots;

  async function drawAll() {
    for (const job of pending) {
      await drawJob(job);
      await nextFrame();
    }
    if (report.playback) report.playback.attach();
    report.ready = true;
    document.body.setAttribute('data-ready', 'true');
  }

  drawAll();
})();
