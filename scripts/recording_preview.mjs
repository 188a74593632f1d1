// A picture of a `formation run --record` / `formation launch --record` file laid out like
// docs/foxglove-layout.json, for where the Foxglove app is not at hand (the README's picture, CI):
//   node scripts/recording_preview.mjs FILE.mcap OUT.html
// Reads the file with the packages pinned in tests/record/ (@mcap/core, fzstd, and the ros2msg parser and
// CDR reader), decodes every message it draws with the schema stored in the file, and writes one HTML page
// of inline SVG (no script, nothing fetched): the top-down 3D panel (each robot's /<robot>/reference path,
// its /<robot>/odom trajectory and final pose, frame map), the cmd_vel linear.x and angular.z plots, and
// each follower's odom position against its /<robot>/reference_pose. Every drawn series carries
// data-topic (and data-field or data-kind) so that tests/record/check_preview.mjs can count them.
// Limits: the file is read whole, so at most 2 GiB (Node refuses more: "cannot read: File size ... is
// greater than 2 GiB"); the drawn topics' points stay in memory, about 100 bytes a message.
import { createRequire } from "node:module";
import { readFileSync, writeFileSync } from "node:fs";
import { basename } from "node:path";

const require = createRequire(new URL("../tests/record/package.json", import.meta.url));
const { McapIndexedReader } = require("@mcap/core");
const { decompress } = require("fzstd");
const { parse: parseMessageDefinition } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");

const [file, out] = process.argv.slice(2);
if (!file || !out || process.argv.length !== 4) {
  console.error("usage: node scripts/recording_preview.mjs FILE.mcap OUT.html");
  process.exit(2);
}
function fail(message) {
  console.error(`recording_preview: ${file}: ${message}`);
  process.exit(1);
}

// Robot names are ROS 2 name tokens and `leader` is reserved for the formation's root (docs/refusals.md).
const kLeader = "leader";
// The layout's colours for the default scenario's robots, then more for larger formations.
const kPalette = ["#e6194b", "#3cb44b", "#4363d8", "#f58231", "#911eb4", "#42d4f4", "#f032e6", "#bfef45",
                  "#fabed4", "#469990", "#dcbeff", "#9a6324"];
// Points per drawn series: enough for the panels' pixel widths, small enough for a page of a few MB.
const kTrajectoryPoints = 1500;
const kPlotBuckets = 700;

async function openRecording(path) {
  let bytes;
  try {
    bytes = readFileSync(path);
  } catch (error) {
    fail(`cannot read: ${error.message}`);
  }
  const readable = {
    size: async () => BigInt(bytes.length),
    read: async (offset, length) => new Uint8Array(bytes.buffer, bytes.byteOffset + Number(offset), Number(length)),
  };
  try {
    return await McapIndexedReader.Initialize({
      readable,
      decompressHandlers: { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) },
    });
  } catch (error) {
    fail(`not a readable MCAP file: ${error.message}`);
  }
}

const reader = await openRecording(file);
const wanted = { odom: "nav_msgs/msg/Odometry", reference: "nav_msgs/msg/Path", cmd_vel: "geometry_msgs/msg/Twist",
                 reference_pose: "geometry_msgs/msg/PoseStamped" };
const channels = new Map();  // channel id -> {robot, kind, reader}
const robots = [];
for (const [id, channel] of reader.channelsById) {
  const match = /^\/([A-Za-z][A-Za-z0-9_]*)\/(odom|reference|cmd_vel|reference_pose)$/.exec(channel.topic);
  if (!match) continue;
  const [, robot, kind] = match;
  const schema = reader.schemasById.get(channel.schemaId);
  if (schema === undefined) fail(`channel ${channel.topic} has no schema`);
  if (schema.name !== wanted[kind]) fail(`${channel.topic} is ${schema.name}, expected ${wanted[kind]}`);
  if (schema.encoding !== "ros2msg" || channel.messageEncoding !== "cdr") {
    fail(`${channel.topic}: schema encoding ${schema.encoding}, message encoding ${channel.messageEncoding} (expected ros2msg, cdr)`);
  }
  const definition = parseMessageDefinition(new TextDecoder().decode(schema.data), { ros2: true });
  channels.set(id, { robot, kind, type: schema.name, reader: new MessageReader(definition) });
  if (kind === "odom" && !robots.includes(robot)) robots.push(robot);
}
if (robots.length === 0) fail("no /<robot>/odom topic of type nav_msgs/msg/Odometry");

const data = new Map(robots.map((robot) => [robot, { reference: null, odom: [], cmd: [], refPose: [] }]));
const seconds = (stamp) => stamp.sec + stamp.nanosec * 1e-9;
const yawOf = (q) => Math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z));
const checkFrame = (topic, header) => {
  if (header.frame_id !== "map") fail(`${topic}: frame_id "${header.frame_id}"; the 3D view is in frame map`);
};
let decoded = 0;
for await (const record of reader.readMessages({ topics: [...channels.keys()].map((id) => reader.channelsById.get(id).topic) })) {
  const channel = channels.get(record.channelId);
  const robotData = data.get(channel.robot);
  if (robotData === undefined) continue;  // a topic of a robot without odom: nothing to draw it with
  const message = channel.reader.readMessage(record.data);
  const topic = `/${channel.robot}/${channel.kind}`;
  decoded += 1;
  if (channel.kind === "odom") {
    checkFrame(topic, message.header);
    const { position, orientation } = message.pose.pose;
    robotData.odom.push({ t: seconds(message.header.stamp), x: position.x, y: position.y, yaw: yawOf(orientation) });
  } else if (channel.kind === "reference") {
    checkFrame(topic, message.header);
    robotData.reference = message.poses.map((pose) => ({ x: pose.pose.position.x, y: pose.pose.position.y }));
  } else if (channel.kind === "cmd_vel") {
    // A Twist has no header: the recorder logs it at the stamp of the step it commands (docs/dds.md).
    robotData.cmd.push({ t: Number(record.logTime) * 1e-9, v: message.linear.x, w: message.angular.z });
  } else {
    checkFrame(topic, message.header);
    robotData.refPose.push({ t: seconds(message.header.stamp), x: message.pose.position.x, y: message.pose.position.y });
  }
}
for (const [robot, robotData] of data) {
  if (robotData.odom.length === 0) fail(`/${robot}/odom has no messages`);
}
const color = new Map(robots.map((robot, i) => [robot, kPalette[i % kPalette.length]]));
const followers = robots.filter((robot) => robot !== kLeader);

// ---- SVG helpers -------------------------------------------------------------------------------------
const esc = (text) => String(text).replace(/&/g, "&amp;").replace(/</g, "&lt;").replace(/>/g, "&gt;").replace(/"/g, "&quot;");
const num = (value) => (Math.abs(value) < 1e-9 ? "0" : Number(value.toFixed(2)).toString());

// Round tick steps (1, 2, 5 × 10^k) giving about `count` ticks over [lo, hi].
function ticks(lo, hi, count) {
  const raw = (hi - lo) / count;
  const magnitude = 10 ** Math.floor(Math.log10(raw));
  return ticksEvery(lo, hi, [1, 2, 5, 10].map((f) => f * magnitude).find((s) => s >= raw));
}
function ticksEvery(lo, hi, step) {
  const values = [];
  for (let k = Math.ceil(lo / step - 1e-9); k * step <= hi + step * 1e-9; k += 1) values.push(k === 0 ? 0 : k * step);
  return { values, step };
}
const tickLabel = (value, step) => value.toFixed(Math.max(0, -Math.floor(Math.log10(step) + 1e-9)));

// A panel's grid lines at the ticks, their labels and the axes' titles. The zero line is drawn as an axis,
// except across time (`timeAxis`), whose zero is only where the recording began.
function gridAndLabels(parts, { x, left, right, top, bottom, sx, sy }, xt, yt, xTitle, yTitle, { timeAxis = false } = {}) {
  for (const v of xt.values) {
    parts.push(`<line x1="${num(sx(v))}" y1="${top}" x2="${num(sx(v))}" y2="${bottom}" stroke="${!timeAxis && v === 0 ? kAxis : kGrid}"/>`);
    parts.push(`<text x="${num(sx(v))}" y="${bottom + 17}" font-size="12" fill="${kMuted}" text-anchor="middle" ${kFont}>${tickLabel(v, xt.step)}</text>`);
  }
  for (const v of yt.values) {
    parts.push(`<line x1="${left}" y1="${num(sy(v))}" x2="${right}" y2="${num(sy(v))}" stroke="${v === 0 ? kAxis : kGrid}"/>`);
    parts.push(`<text x="${left - 6}" y="${num(sy(v) + 4)}" font-size="12" fill="${kMuted}" text-anchor="end" ${kFont}>${tickLabel(v, yt.step)}</text>`);
  }
  parts.push(`<text x="${(left + right) / 2}" y="${bottom + (timeAxis ? 34 : 36)}" font-size="12.5" fill="${kMuted}" text-anchor="middle" ${kFont}>${xTitle}</text>`);
  parts.push(`<text transform="translate(${x + 16},${(top + bottom) / 2}) rotate(-90)" font-size="12.5" fill="${kMuted}" text-anchor="middle" ${kFont}>${yTitle}</text>`);
}

function extent(values, pad) {
  let lo = Math.min(...values), hi = Math.max(...values);
  if (!(hi > lo)) { lo -= 0.5; hi += 0.5; }
  const margin = (hi - lo) * pad;
  return [lo - margin, hi + margin];
}

// Every n-th point and the last: a trajectory keeps its shape at the panel's resolution.
function stride(points, limit) {
  if (points.length <= limit) return points;
  const step = Math.ceil(points.length / limit);
  const result = points.filter((_, i) => i % step === 0);
  if (result[result.length - 1] !== points[points.length - 1]) result.push(points[points.length - 1]);
  return result;
}
// The first, minimum, maximum and last point of each time bucket, in time order: a spike of one step
// still shows at the plot's resolution.
function minMax(points, t0, t1, buckets) {
  if (points.length <= 4 * buckets) return points;
  const groups = new Map();
  for (const p of points) {
    const b = Math.min(buckets - 1, Math.floor(((p.t - t0) / (t1 - t0)) * buckets));
    const g = groups.get(b);
    if (!g) groups.set(b, { first: p, min: p, max: p, last: p });
    else {
      if (p.v < g.min.v) g.min = p;
      if (p.v > g.max.v) g.max = p;
      g.last = p;
    }
  }
  const result = [];
  for (const b of [...groups.keys()].sort((a, c) => a - c)) {
    const g = groups.get(b);
    for (const p of [...new Set([g.first, g.min, g.max, g.last])].sort((a, c) => a.t - c.t)) result.push(p);
  }
  return result;
}

const kFont = "font-family=\"DejaVu Sans, Arial, sans-serif\"";
const kText = "#e8e8ee", kMuted = "#a0a0b0", kGrid = "#3a3a46", kAxis = "#70707e";

function legend(x, y, items, width) {
  const rowH = 18;
  const parts = [`<rect x="${x}" y="${y}" width="${width}" height="${items.length * rowH + 8}" rx="4" fill="#1c1c24" fill-opacity="0.88" stroke="${kGrid}"/>`];
  items.forEach((item, i) => {
    const cy = y + 4 + rowH * i + rowH / 2;
    const dash = item.dash ? ` stroke-dasharray="${item.dash}"` : "";
    parts.push(item.arrow
      ? `<path d="M${x + 10},${cy - 5} L${x + 30},${cy} L${x + 10},${cy + 5} Z" fill="${item.color}"/>`
      : `<line x1="${x + 8}" y1="${cy}" x2="${x + 32}" y2="${cy}" stroke="${item.color}" stroke-width="${item.width ?? 2.5}"${dash} stroke-opacity="${item.opacity ?? 1}"/>`);
    parts.push(`<text x="${x + 40}" y="${cy + 4.5}" font-size="13" fill="${kText}" ${kFont}>${esc(item.label)}</text>`);
  });
  return parts.join("");
}

function panelFrame(x, y, w, h, title) {
  return `<rect x="${x}" y="${y}" width="${w}" height="${h}" fill="#15151b" stroke="#2c2c36"/>` +
         `<rect x="${x}" y="${y}" width="${w}" height="26" fill="#202029"/>` +
         `<text x="${x + 10}" y="${y + 18}" font-size="13.5" fill="${kText}" ${kFont}>${esc(title)}</text>`;
}

// A plot of series [{label, color, points: [{t, v}], topic, field, dash}] against time.
function timePlot({ x, y, w, h, title, unit, series, t0, t1 }) {
  const left = x + 62, right = x + w - 14, top = y + 38, bottom = y + h - 40;
  const values = series.flatMap((s) => s.points.map((p) => p.v));
  const [v0, v1] = extent(values, 0.06);
  const sx = (t) => left + ((t - t0) / (t1 - t0)) * (right - left);
  const sy = (v) => bottom - ((v - v0) / (v1 - v0)) * (bottom - top);
  const parts = [panelFrame(x, y, w, h, title)];
  gridAndLabels(parts, { x, left, right, top, bottom, sx, sy }, ticks(t0, t1, 8), ticks(v0, v1, 5), "time (s, message stamps)", esc(unit), { timeAxis: true });
  parts.push(`<clipPath id="clip${x}_${y}"><rect x="${left}" y="${top}" width="${right - left}" height="${bottom - top}"/></clipPath>`);
  const drawn = [];
  for (const s of series) {
    const xy = minMax(s.points, t0, t1, kPlotBuckets).map((p) => [sx(p.t), sy(p.v)]);
    drawn.push(...xy);
    const pts = xy.map(([px, py]) => `${num(px)},${num(py)}`).join(" ");
    const dash = s.dash ? ` stroke-dasharray="${s.dash}"` : "";
    parts.push(`<polyline data-topic="${esc(s.topic)}" data-field="${esc(s.field)}" clip-path="url(#clip${x}_${y})" points="${pts}" fill="none" stroke="${s.color}" stroke-width="${s.width ?? 1.6}"${dash} stroke-linejoin="round"/>`);
  }
  // Floating, as the layout's legends: in the corner that hides the fewest drawn points.
  const legendW = 14 + 40 + 7.5 * Math.max(...series.map((s) => s.label.length)), legendH = series.length * 18 + 8;
  const corners = [[right - legendW - 6, top + 6], [left + 6, top + 6], [right - legendW - 6, bottom - legendH - 6], [left + 6, bottom - legendH - 6]];
  const hidden = ([lx, ly]) => drawn.filter(([px, py]) => px >= lx && px <= lx + legendW && py >= ly && py <= ly + legendH).length;
  const [lx, ly] = corners.reduce((best, corner) => (hidden(corner) < hidden(best) ? corner : best));
  parts.push(legend(lx, ly, series, legendW));
  return parts.join("");
}

// The 3D panel seen from above: map x to the right, y up, one metre the same length on both axes.
function topDown({ x, y, w, h, title }) {
  const left = x + 58, right = x + w - 14, top = y + 38, bottom = y + h - 44;
  const xs = [], ys = [];
  for (const robotData of data.values()) {
    for (const p of robotData.odom) { xs.push(p.x); ys.push(p.y); }
    for (const p of robotData.reference ?? []) { xs.push(p.x); ys.push(p.y); }
  }
  let [x0, x1] = extent(xs, 0.05), [y0, y1] = extent(ys, 0.05);
  // Equal aspect: widen the shorter extent about its middle to fill the panel.
  const scale = Math.min((right - left) / (x1 - x0), (bottom - top) / (y1 - y0));
  const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  x0 = cx - (right - left) / scale / 2; x1 = cx + (right - left) / scale / 2;
  y0 = cy - (bottom - top) / scale / 2; y1 = cy + (bottom - top) / scale / 2;
  const sx = (v) => left + (v - x0) * scale, sy = (v) => bottom - (v - y0) * scale;
  const parts = [panelFrame(x, y, w, h, title)];
  const xt = ticks(x0, x1, 10);
  // The same spacing on both axes: the grid's squares.
  gridAndLabels(parts, { x, left, right, top, bottom, sx, sy }, xt, ticksEvery(y0, y1, xt.step), "map x (m)", "map y (m)");
  const items = [];
  for (const robot of robots) {
    const robotData = data.get(robot);
    const c = color.get(robot);
    if (robotData.reference) {
      const pts = robotData.reference.map((p) => `${num(sx(p.x))},${num(sy(p.y))}`).join(" ");
      parts.push(`<polyline data-topic="/${robot}/reference" data-kind="path" points="${pts}" fill="none" stroke="${c}" stroke-opacity="0.5" stroke-width="5" stroke-linejoin="round"/>`);
      items.push({ label: `/${robot}/reference`, color: c, width: 5, opacity: 0.5 });
    }
    const pts = stride(robotData.odom, kTrajectoryPoints).map((p) => `${num(sx(p.x))},${num(sy(p.y))}`).join(" ");
    parts.push(`<polyline data-topic="/${robot}/odom" data-kind="trajectory" points="${pts}" fill="none" stroke="${c}" stroke-width="1.6" stroke-linejoin="round"/>`);
    items.push({ label: `/${robot}/odom`, color: c, width: 1.6 });
  }
  // The final poses last, above every line; the arrow is in pixels (a robot is centimetres at this scale).
  for (const robot of robots) {
    const last = data.get(robot).odom.at(-1);
    const px = sx(last.x), py = sy(last.y), c = Math.cos(last.yaw), s = -Math.sin(last.yaw);
    const at = (f, l) => `${num(px + f * c - l * s)},${num(py + f * s + l * c)}`;
    parts.push(`<path data-topic="/${robot}/odom" data-kind="final-pose" data-x="${last.x}" data-y="${last.y}" data-yaw="${last.yaw}" ` +
               `d="M${at(16, 0)} L${at(-8, 8)} L${at(-3, 0)} L${at(-8, -8)} Z" fill="${color.get(robot)}" stroke="#ffffff" stroke-width="1"/>`);
  }
  items.push({ label: "final odom pose", color: "#d0d0d8", arrow: true });
  const legendW = 14 + 40 + 7.5 * Math.max(...items.map((i) => i.label.length));
  parts.push(legend(left + 8, top + 8, items, legendW));
  const bar = xt.step;
  parts.push(`<line x1="${right - 16 - bar * scale}" y1="${bottom - 14}" x2="${right - 16}" y2="${bottom - 14}" stroke="${kText}" stroke-width="3"/>` +
             `<text x="${right - 16 - (bar * scale) / 2}" y="${bottom - 20}" font-size="12" fill="${kText}" text-anchor="middle" ${kFont}>${tickLabel(bar, bar)} m</text>`);
  return parts.join("");
}

// ---- the page: the layout's split, 55 % 3D on the left, the four plots stacked on the right -------------
const W = 1400, H = 1000, header = 34;
const leftW = Math.round(W * 0.55);
const allTimes = robots.flatMap((robot) => [data.get(robot).odom[0].t, data.get(robot).odom.at(-1).t]);
const t0 = Math.min(...allTimes), t1 = Math.max(...allTimes) > t0 ? Math.max(...allTimes) : t0 + 1;
const plots = [];
const cmdTopics = robots.filter((robot) => data.get(robot).cmd.length > 0);
plots.push({ title: `cmd_vel linear.x (m/s) — ${cmdTopics.map((r) => `/${r}/cmd_vel`).join(", ")}`, unit: "linear.x (m/s)",
             series: cmdTopics.map((robot) => ({ label: robot, color: color.get(robot), topic: `/${robot}/cmd_vel`, field: "linear.x",
                                                 points: data.get(robot).cmd.map((p) => ({ t: p.t, v: p.v })) })) });
plots.push({ title: `cmd_vel angular.z (rad/s) — ${cmdTopics.map((r) => `/${r}/cmd_vel`).join(", ")}`, unit: "angular.z (rad/s)",
             series: cmdTopics.map((robot) => ({ label: robot, color: color.get(robot), topic: `/${robot}/cmd_vel`, field: "angular.z",
                                                 points: data.get(robot).cmd.map((p) => ({ t: p.t, v: p.w })) })) });
for (const robot of followers) {
  const robotData = data.get(robot);
  if (robotData.refPose.length === 0) continue;
  const odomTopic = `/${robot}/odom`, refTopic = `/${robot}/reference_pose`;
  plots.push({ title: `${robot}: ${odomTopic} vs ${refTopic} position (m)`, unit: "position (m)", series: [
    { label: "odom x", color: "#f5a623", topic: odomTopic, field: "pose.pose.position.x", points: robotData.odom.map((p) => ({ t: p.t, v: p.x })) },
    { label: "reference x", color: "#ffe08a", topic: refTopic, field: "pose.position.x", dash: "6 4", width: 2.2, points: robotData.refPose.map((p) => ({ t: p.t, v: p.x })) },
    { label: "odom y", color: "#2fb7e8", topic: odomTopic, field: "pose.pose.position.y", points: robotData.odom.map((p) => ({ t: p.t, v: p.y })) },
    { label: "reference y", color: "#a6e4ff", topic: refTopic, field: "pose.position.y", dash: "6 4", width: 2.2, points: robotData.refPose.map((p) => ({ t: p.t, v: p.y })) },
  ] });
}
// The layout's right column: the two cmd_vel plots, then the followers' plots, in equal heights.
const plotH = (H - header) / plots.length;
const body = [topDown({ x: 0, y: header, w: leftW, h: H - header,
                       title: `3D (top-down, frame map) — /<robot>/reference (nav_msgs/Path), /<robot>/odom (nav_msgs/Odometry)` })];
plots.forEach((plot, i) => body.push(timePlot({ ...plot, x: leftW, y: header + i * plotH, w: W - leftW, h: plotH, t0, t1 })));

const summary = `${basename(file)} · ${robots.join(", ")} · ${num(t1 - t0)} s · ` +
                `${decoded} messages decoded with the file's ros2msg schemas · drawn after docs/foxglove-layout.json by scripts/recording_preview.mjs, not by Foxglove`;
const html = `<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>${esc(basename(file))}: recording preview</title>
<style>html,body{margin:0;background:#101015}svg{display:block}</style></head>
<body><svg width="${W}" height="${H}" viewBox="0 0 ${W} ${H}" role="img" aria-label="${esc(summary)}">
<rect width="${W}" height="${header}" fill="#0b0b10"/>
<text x="12" y="22" font-size="13.5" fill="${kText}" ${kFont}>${esc(summary)}</text>
${body.join("\n")}
</svg></body></html>
`;
try {
  writeFileSync(out, html);
} catch (error) {
  fail(`cannot write ${out}: ${error.message}`);
}
console.log(`recording_preview: wrote ${out} (${robots.length} robots, ${plots.length} plots, ${decoded} messages)`);
