#!/usr/bin/env bash
# scripts/recording_preview.mjs on `formation run --record` of the default scenario's first 30 s: the page
# checked against the run's robots.csv by check_preview.mjs; and the script's refusals.
#   test_preview.sh FORMATION NODE WORKDIR
set -euo pipefail
formation=$1 node=$2 work=$3
here=$(dirname "$0")
preview=$here/../../scripts/recording_preview.mjs
rm -rf "$work"
mkdir -p "$work"

"$formation" run "$here/first_30s.yaml" --record "$work/run.mcap" -o "$work/run" --no-report > "$work/run.log"
"$node" "$preview" "$work/run.mcap" "$work/preview.html" > "$work/preview.log"
grep -q "^recording_preview: wrote $work/preview.html (3 robots, 4 plots, 27012 messages)$" "$work/preview.log"
"$node" "$here/check_preview.mjs" "$work/preview.html" "$work/run/robots.csv"

# shellcheck source=expect_error.sh
source "$here/expect_error.sh"
expect_error "usage: node scripts/recording_preview.mjs FILE.mcap OUT.html" "$node" "$preview" "$work/run.mcap"
expect_error "recording_preview: $work/none.mcap: cannot read: ENOENT" "$node" "$preview" "$work/none.mcap" "$work/x.html"
expect_error "recording_preview: $work/run/robots.csv: not a readable MCAP file" \
  "$node" "$preview" "$work/run/robots.csv" "$work/x.html"
# A valid MCAP file with no channels, written by @mcap/core: nothing for the 3D panel to draw.
"$node" --input-type=module -e '
import { createRequire } from "node:module";
import { writeFileSync } from "node:fs";
const { McapWriter } = createRequire(process.argv[1])("@mcap/core");
const chunks = [];
const writer = new McapWriter({ writable: { position: () => BigInt(chunks.reduce((n, c) => n + c.length, 0)),
                                            write: async (data) => { chunks.push(data.slice()); } } });
await writer.start({ profile: "ros2", library: "test_preview" });
await writer.end();
writeFileSync(process.argv[2], Buffer.concat(chunks));' "$(realpath "$here/package.json")" "$work/empty.mcap"
expect_error "recording_preview: $work/empty.mcap: no /<robot>/odom topic of type nav_msgs/msg/Odometry" \
  "$node" "$preview" "$work/empty.mcap" "$work/x.html"
expect_error "recording_preview: $work/run.mcap: cannot write /nonexistent-dir/x.html" \
  "$node" "$preview" "$work/run.mcap" /nonexistent-dir/x.html
echo "test_preview: the preview of a 30 s recording checked"
