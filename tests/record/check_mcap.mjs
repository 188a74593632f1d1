// An independent reader of a `formation run --record` or `formation launch --record` file: @mcap/core's
// indexed reader (summary, chunk indexes, CRCs), fzstd for the chunks, @foxglove/rosmsg and
// @foxglove/rosmsg2-serialization for the ros2msg schemas and the CDR messages. Checks the recording
// against the run's robots.csv:
//   node check_mcap.mjs FILE.mcap ROBOTS.csv [--launch] [--same-as OTHER.mcap] [--uwb-rate HZ] [--broadcast-rate HZ]
// A run's recording must hold every message exactly; a launch's at least 99.9 % of them (--launch), with
// every value that arrived exact. --same-as: both files have the same topics and types, and every stamp
// of FILE's topics is one of OTHER's. Prints what it counted as JSON; exits 1 on the first failed check.
import { readFileSync } from "node:fs";
import { McapIndexedReader } from "@mcap/core";
import { parse as parseMessageDefinition } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { decompress } from "fzstd";

const args = process.argv.slice(2);
const option = (name) => {
  const i = args.indexOf(name);
  return i >= 0 ? args[i + 1] : undefined;
};
const [file, robotsCsv] = args;
const launch = args.includes("--launch");
const sameAs = option("--same-as");
const uwbRate = Number(option("--uwb-rate") ?? 10);
// control.broadcast_rate; none: a leader_state every step (the default).
const broadcastRate = option("--broadcast-rate") === undefined ? undefined : Number(option("--broadcast-rate"));
const kCompleteness = 0.999;

function fail(message) {
  console.error(`check_mcap: ${file}: ${message}`);
  process.exit(1);
}
function check(condition, message) {
  if (!condition) fail(message);
}

async function open(path) {
  const bytes = readFileSync(path);
  const readable = {
    size: async () => BigInt(bytes.length),
    read: async (offset, length) => new Uint8Array(bytes.buffer, bytes.byteOffset + Number(offset), Number(length)),
  };
  return McapIndexedReader.Initialize({
    readable,
    decompressHandlers: { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) },
  });
}

// Every message of every channel, decoded with its schema: topic -> [{logTime, publishTime, message}].
async function readAll(reader) {
  const decoders = new Map();
  for (const [id, channel] of reader.channelsById) {
    const schema = reader.schemasById.get(channel.schemaId);
    check(schema !== undefined, `channel ${channel.topic} has no schema`);
    check(channel.messageEncoding === "cdr", `${channel.topic}: message encoding ${channel.messageEncoding}`);
    check(schema.encoding === "ros2msg", `${channel.topic}: schema encoding ${schema.encoding}`);
    const qos = channel.metadata.get("offered_qos_profiles") ?? "";
    check(/^- history: 1\n  depth: \d+\n  reliability: [12]\n  durability: [12]\n/.test(qos), `${channel.topic}: offered_qos_profiles ${JSON.stringify(qos)}`);
    check(/^RIHS01_[0-9a-f]{64}$/.test(channel.metadata.get("topic_type_hash") ?? ""), `${channel.topic}: topic_type_hash`);
    const definition = parseMessageDefinition(new TextDecoder().decode(schema.data), { ros2: true });
    decoders.set(id, { topic: channel.topic, type: schema.name, reader: new MessageReader(definition) });
  }
  const topics = new Map();
  for (const { topic } of decoders.values()) topics.set(topic, []);
  for await (const record of reader.readMessages()) {
    const decoder = decoders.get(record.channelId);
    const message = decoder.reader.readMessage(record.data);
    topics.get(decoder.topic).push({ logTime: record.logTime, publishTime: record.publishTime, message });
  }
  return { decoders, topics };
}

const stampNs = (stamp) => BigInt(stamp.sec) * 1000000000n + BigInt(stamp.nanosec);
// The simulator's step times are k·dt to the nanosecond (TimeGrid); robots.csv prints them exactly.
const nsOf = (t) => BigInt(Math.round(t * 1e9));

// robots.csv: t -> robot -> row.
function readRobots(path) {
  const lines = readFileSync(path, "utf8").trim().split("\n");
  const header = lines[0].split(",");
  const rows = new Map();
  const robots = new Set();
  for (const line of lines.slice(1)) {
    const cells = line.split(",");
    const row = Object.fromEntries(header.map((name, i) => [name, i === 1 || name === "status" ? cells[i] : Number(cells[i])]));
    robots.add(row.robot);
    const key = nsOf(row.t);
    if (!rows.has(key)) rows.set(key, new Map());
    rows.get(key).set(row.robot, row);
  }
  return { rows, robots: [...robots], times: [...rows.keys()] };
}

const reader = await open(file);
check(reader.header.profile === "ros2", `profile ${reader.header.profile}`);
check(reader.chunkIndexes.length > 0, "no chunk index");
check(reader.statistics !== undefined, "no statistics");
const { decoders, topics } = await readAll(reader);
let total = 0;
for (const list of topics.values()) total += list.length;
check(BigInt(total) === reader.statistics.messageCount, `statistics count ${reader.statistics.messageCount}, read ${total}`);
for (const [id, count] of reader.statistics.channelMessageCounts) {
  check(BigInt(topics.get(decoders.get(id).topic).length) === count, `statistics of ${decoders.get(id).topic}`);
}

const { rows, robots, times } = readRobots(robotsCsv);
const steps = times.length;
const dt = Number(times[1] - times[0]) * 1e-9;
const period = Math.max(1, Math.round(1 / uwbRate / dt));
const rangingSteps = Math.ceil(steps / period);
const broadcastSteps = broadcastRate === undefined ? steps : Math.ceil(steps / Math.max(1, Math.round(1 / broadcastRate / dt)));
const expected = { "/clock": steps };
for (const robot of robots) {
  for (const suffix of ["joint_states", "cmd_vel", "odom", "status", "reference_pose"]) expected[`/${robot}/${suffix}`] = steps;
  expected[`/${robot}/uwb/ranges`] = rangingSteps;
  expected[`/${robot}/leader_state`] = broadcastSteps;
  expected[`/${robot}/reference`] = 1;
}
check(
  JSON.stringify([...topics.keys()].sort()) === JSON.stringify(Object.keys(expected).sort()),
  `topics ${[...topics.keys()].sort()} instead of ${Object.keys(expected).sort()}`,
);

// Counts: all of them for a run, at least 99.9 % for a launch; never more, and no stamp twice.
const counts = {};
for (const [topic, list] of topics) {
  counts[topic] = list.length;
  const want = expected[topic];
  check(list.length <= want, `${topic}: ${list.length} messages, more than the run's ${want}`);
  check(launch ? list.length >= kCompleteness * want : list.length === want, `${topic}: ${list.length} of ${want} messages`);
  const stamps = new Set();
  for (const { logTime, publishTime, message } of list) {
    check(logTime === publishTime, `${topic}: log time ${logTime} != publish time ${publishTime}`);
    const stamp = message.header?.stamp ?? message.clock;
    if (stamp !== undefined) check(stampNs(stamp) === logTime, `${topic}: stamp ${stampNs(stamp)} != log time ${logTime}`);
    if (topic.endsWith("/reference")) continue;
    check(rows.has(logTime), `${topic}: ${logTime} ns is no step of the run`);
    check(!stamps.has(logTime), `${topic}: two messages at ${logTime} ns`);
    stamps.add(logTime);
  }
}

// Values against robots.csv: exact where the run's bytes are robots.csv's numbers.
const yaw = (q) => Math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z));
const values = {};
for (const robot of robots) {
  const compare = (suffix, fields) => {
    let matched = 0;
    for (const { logTime, message } of topics.get(`/${robot}/${suffix}`)) {
      const row = rows.get(logTime).get(robot);
      if (fields.every(([get, column]) => get(message) === row[column])) ++matched;
    }
    values[`/${robot}/${suffix}`] = matched;
    const n = topics.get(`/${robot}/${suffix}`).length;
    check(matched === n, `/${robot}/${suffix}: ${n - matched} of ${n} messages differ from robots.csv`);
  };
  compare("cmd_vel", [[(m) => m.linear.x, "v_cmd"], [(m) => m.angular.z, "omega_cmd"]]);
  compare("odom", [[(m) => m.pose.pose.position.x, "x_est"], [(m) => m.pose.pose.position.y, "y_est"]]);
  compare("reference_pose", [[(m) => m.pose.position.x, "x_ref"], [(m) => m.pose.position.y, "y_ref"]]);
  for (const { message } of topics.get(`/${robot}/odom`)) {
    check(message.header.frame_id === "map" && message.child_frame_id === `${robot}/base_link`, `/${robot}/odom frames`);
  }
  for (const { logTime, message } of topics.get(`/${robot}/odom`)) {
    const heading = rows.get(logTime).get(robot).heading_est;
    const error = Math.abs(Math.atan2(Math.sin(yaw(message.pose.pose.orientation) - heading), Math.cos(yaw(message.pose.pose.orientation) - heading)));
    check(error < 1e-12, `/${robot}/odom: yaw ${yaw(message.pose.pose.orientation)} vs heading_est ${heading}`);
  }
  // The planned path: once at t = 0, from the first reference to the last.
  const [path] = topics.get(`/${robot}/reference`);
  check(path.logTime === 0n, `/${robot}/reference at ${path.logTime} ns`);
  const poses = path.message.poses;
  check(poses.length >= 2 && poses.length <= 2000, `/${robot}/reference: ${poses.length} poses`);
  const first = rows.get(times[0]).get(robot);
  const last = rows.get(times[steps - 1]).get(robot);
  check(poses[0].pose.position.x === first.x_ref && poses[0].pose.position.y === first.y_ref, `/${robot}/reference starts elsewhere`);
  check(poses.at(-1).pose.position.x === last.x_ref && poses.at(-1).pose.position.y === last.y_ref, `/${robot}/reference ends elsewhere`);
  check(stampNs(poses.at(-1).header.stamp) === times[steps - 1], `/${robot}/reference's last stamp`);
}
for (const { logTime, message } of topics.get("/clock")) check(stampNs(message.clock) === logTime, "/clock stamp");

const result = { file, launch, steps, robots, chunks: reader.chunkIndexes.length, messages: total, counts, exact_values: values };

if (sameAs !== undefined) {
  const other = await readAll(await open(sameAs));
  const types = (d) => JSON.stringify([...d.values()].map(({ topic, type }) => `${topic} ${type}`).sort());
  check(types(decoders) === types(other.decoders), `topics or types differ from ${sameAs}`);
  // Within this file's time span, the other's messages of each topic are this one's (all, or 99.9 %).
  const end = times[steps - 1];
  let shared = 0;
  for (const [topic, list] of topics) {
    const theirs = new Set(other.topics.get(topic).map(({ logTime }) => logTime));
    for (const { logTime } of list) {
      check(theirs.has(logTime), `${topic}: stamp ${logTime} ns is not in ${sameAs}`);
      ++shared;
    }
    const within = [...theirs].filter((t) => t <= end).length;
    check(launch ? list.length >= kCompleteness * within : list.length === within,
          `${topic}: ${list.length} messages, ${sameAs} has ${within} up to ${end} ns`);
  }
  result.same_as = { file: sameAs, shared_stamps: shared };
}
console.log(JSON.stringify(result, null, 1));
