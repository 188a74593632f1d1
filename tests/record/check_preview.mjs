// Checks the page scripts/recording_preview.mjs drew from a recording against the run's robots.csv:
//   node check_preview.mjs PREVIEW.html ROBOTS.csv
// One /<robot>/reference path, one /<robot>/odom trajectory and one final pose per robot of robots.csv,
// the final pose at the robot's last estimate (x_est, y_est, heading_est) exactly; a cmd_vel linear.x and
// angular.z line per robot; each follower's odom x, y against its reference_pose x, y, and none for the
// leader; nothing else drawn with a topic, every point a finite number, nothing the page would fetch.
import { readFileSync } from "node:fs";

const [htmlFile, robotsCsv] = process.argv.slice(2);
function check(condition, message) {
  if (!condition) {
    console.error(`check_preview: ${htmlFile}: ${message}`);
    process.exit(1);
  }
}

const lines = readFileSync(robotsCsv, "utf8").trim().split("\n");
const header = lines[0].split(",");
const column = (name) => header.indexOf(name);
const last = new Map();  // robot -> its last row, in robots.csv's order of robots
for (const line of lines.slice(1)) {
  const cells = line.split(",");
  last.set(cells[column("robot")], cells);
}
const robots = [...last.keys()];
const followers = robots.filter((robot) => robot !== "leader");
check(robots.includes("leader") && followers.length > 0, `robots.csv's robots: ${robots.join(", ")}`);

const html = readFileSync(htmlFile, "utf8");
check(!/<script|\bsrc=|\bhref=|@import|url\((?!#)|https?:/i.test(html), "the page refers to something outside itself");
const elements = [...html.matchAll(/<(polyline|path) ([^>]*data-topic="[^"]*"[^>]*)\/>/g)].map(([, tag, attributes]) => {
  const attribute = (name) => new RegExp(`\\b${name}="([^"]*)"`).exec(attributes)?.[1];
  return { tag, topic: attribute("data-topic"), kind: attribute("data-kind"), field: attribute("data-field"),
           points: attribute("points"), d: attribute("d"), x: attribute("data-x"), y: attribute("data-y"), yaw: attribute("data-yaw") };
});
const count = (topic, key, value) => elements.filter((e) => e.topic === topic && e[key] === value);
const one = (topic, key, value) => {
  const found = count(topic, key, value);
  check(found.length === 1, `${found.length} elements for ${topic} ${key}=${value}, expected 1`);
  return found[0];
};

for (const robot of robots) {
  for (const kind of ["path", "trajectory"]) {
    const line = one(`/${robot}/${kind === "path" ? "reference" : "odom"}`, "kind", kind);
    check(line.tag === "polyline" && line.points.split(" ").length >= 2, `/${robot} ${kind}: a polyline of at least 2 points`);
  }
  const pose = one(`/${robot}/odom`, "kind", "final-pose");
  const row = last.get(robot);
  check(Number(pose.x) === Number(row[column("x_est")]) && Number(pose.y) === Number(row[column("y_est")]),
        `/${robot}/odom final pose (${pose.x}, ${pose.y}), robots.csv's last estimate (${row[column("x_est")]}, ${row[column("y_est")]})`);
  const turn = Number(pose.yaw) - Number(row[column("heading_est")]);
  check(Math.abs(Math.atan2(Math.sin(turn), Math.cos(turn))) < 1e-9, `/${robot}/odom final yaw ${pose.yaw}, heading_est ${row[column("heading_est")]}`);
  for (const field of ["linear.x", "angular.z"]) one(`/${robot}/cmd_vel`, "field", field);
}
for (const robot of followers) {
  for (const field of ["pose.pose.position.x", "pose.pose.position.y"]) one(`/${robot}/odom`, "field", field);
  for (const field of ["pose.position.x", "pose.position.y"]) one(`/${robot}/reference_pose`, "field", field);
}
check(count("/leader/reference_pose", "tag", "polyline").length === 0, "the leader has a tracking plot");
const expected = 5 * robots.length + 4 * followers.length;
check(elements.length === expected, `${elements.length} elements with data-topic, expected ${expected}`);
for (const e of elements) {
  const numbers = (e.points ?? e.d.replace(/[MLZ]/g, " ")).trim().split(/[ ,]+/);
  check(numbers.every((n) => Number.isFinite(Number(n))), `${e.topic}: a coordinate that is not a number`);
}
console.log(JSON.stringify({ robots, followers, elements: elements.length }));
