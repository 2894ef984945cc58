// An independent reader of rfdi's recordings: the TypeScript MCAP library (@mcap/core) reads the
// file, @foxglove/omgidl-parser and -serialization decode each sample's CDR with the IDL the file
// itself carries as its schemas. Nothing here shares code with rfdi's own writer or reader.
// tests/system/recording_test.cc runs it on recordings of `rfdi sim --record` and
// `rfdi run --record`, and on recordings cut off mid-chunk.
//
//   node check_recording.mjs --mcap FILE [--steps N] [--report R.json] [--trace T.csv]
//        [--same-as OTHER.mcap] [--truncated --info INFO.json] [--expect-health] [--expect-events]
//
// A whole file (default): read through its index (footer, summary, chunk and message indexes)
// and again as a stream (every record, every CRC); the two agree with the statistics; every
// channel has the omgidl schema of its type and "cdr" messages; with --steps each per-step
// channel has N messages; with --report the alerts, diagnoses and detections decoded from the
// file are the report's (--expect-events: and there are some); with --trace the state, truth, torque, residual and signature at every
// step are the trace's row k; with --same-as every deterministic channel holds the same bytes
// in the same order as OTHER's.
// --truncated: the file must not be whole; it is read as a stream up to where it stops, and what
// was read (chunks, messages per channel, end time of the last whole chunk) must be what
// `rfdi mcap-info --json` said (INFO.json).
// Prints one line per check; exits 1 if any failed.
import fs from "node:fs";
import zlib from "node:zlib";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";

const args = parseArgs(process.argv.slice(2));
let passed = 0;
let failed = 0;

function parseArgs(argv) {
  const out = { truncated: false, expectHealth: false, expectEvents: false };
  for (let i = 0; i < argv.length; ++i) {
    const a = argv[i];
    if (a === "--truncated") out.truncated = true;
    else if (a === "--expect-health") out.expectHealth = true;
    else if (a === "--expect-events") out.expectEvents = true;
    else if (a.startsWith("--") && i + 1 < argv.length) out[a.slice(2).replace(/-(.)/g, (_, c) => c.toUpperCase())] = argv[++i];
    else throw new Error(`unknown argument ${a}`);
  }
  if (!out.mcap) throw new Error("--mcap FILE is required");
  return out;
}

function check(ok, what, detail = "") {
  if (ok) {
    ++passed;
    console.log(`ok - ${what}`);
  } else {
    ++failed;
    console.log(`not ok - ${what}${detail ? ": " + detail : ""}`);
  }
  return ok;
}

// The channels rfdi records, with their types and whether they carry one sample per step.
const CHANNELS = {
  "rfdi/plant/state": ["rfdi::msg::JointState", true],
  "rfdi/plant/truth": ["rfdi::msg::PlantTruth", true],
  "rfdi/plant/inject": ["rfdi::msg::FaultInjection", false],
  "rfdi/plant/injected": ["rfdi::msg::InjectionResult", false],
  "rfdi/control/torque": ["rfdi::msg::TorqueCommand", true],
  "rfdi/detector/residual": ["rfdi::msg::Residual", true],
  "rfdi/detector/detection": ["rfdi::msg::FaultDetection", false],
  "rfdi/identifier/signature": ["rfdi::msg::FaultSignature", true],
  "rfdi/supervisor/diagnosis": ["rfdi::msg::FaultDiagnosis", false],
  "rfdi/supervisor/accommodation": ["rfdi::msg::AccommodationCommand", false],
  "rfdi/supervisor/status": ["rfdi::msg::SupervisorStatus", true],
  "rfdi/supervisor/alert": ["rfdi::msg::Alert", false],
  "rfdi/operator/ack": ["rfdi::msg::AlertAck", false],
  "rfdi/health": ["rfdi::msg::Heartbeat", false],
};
// Published deterministically in lockstep (and in sim): the same bytes in both recordings.
const DETERMINISTIC = Object.keys(CHANNELS).filter(
  (t) => !["rfdi/health", "rfdi/plant/inject", "rfdi/plant/injected", "rfdi/operator/ack"].includes(t));

function fileReadable(path) {
  const fd = fs.openSync(path, "r");
  const size = BigInt(fs.fstatSync(fd).size);
  return {
    size: async () => size,
    read: async (offset, length) => {
      const buf = Buffer.alloc(Number(length));
      fs.readSync(fd, buf, 0, Number(length), Number(offset));
      return new Uint8Array(buf.buffer, buf.byteOffset, buf.byteLength);
    },
    close: () => fs.closeSync(fd),
  };
}

// Every record of the file in order, as the stream reader parses them; stops where it can go no
// further (the end of a whole file, or a cut).
function streamRecords(bytes) {
  const reader = new McapStreamReader({ includeChunks: true, validateCrcs: true });
  reader.append(bytes);
  const records = [];
  let error;
  try {
    for (let r; (r = reader.nextRecord()); ) records.push(r);
  } catch (e) {
    error = e;
  }
  return { records, done: reader.done(), error };
}

// Decoders by channel id, from the schemas in the file.
function decoders(channels, schemas) {
  const out = new Map();
  for (const [id, ch] of channels) {
    const schema = schemas.get(ch.schemaId);
    const defs = parseIDL(new TextDecoder().decode(schema.data));
    out.set(id, new MessageReader(schema.name, defs));
  }
  return out;
}

// The IDL's enumerators by value, for names the report uses ("warning", "free_swinging").
function enumNames(schemas) {
  const schema = [...schemas.values()][0];
  const names = {};
  for (const d of parseIDL(new TextDecoder().decode(schema.data))) {
    if (d.aggregatedKind !== "module" || !d.definitions.every((x) => x.isConstant)) continue;
    const short = d.name.split("::").pop();
    names[short] = {};
    for (const e of d.definitions) names[short][e.value] = e.name;
  }
  return names;
}

function reportName(idlName) {
  if (idlName === "NO_FAULT" || idlName === "NO_ACTION") return "none";
  return idlName.toLowerCase();
}

function near(a, b) {
  return a === b || Math.abs(a - b) <= 1e-8 * Math.max(1, Math.abs(a), Math.abs(b));
}

function hex(u8) {
  return Buffer.from(u8.buffer, u8.byteOffset, u8.byteLength).toString("hex");
}

function readTrace(path) {
  const lines = fs.readFileSync(path, "utf8").trim().split("\n");
  const header = lines[0].split(",");
  return lines.slice(1).map((l) => {
    const v = l.split(",");
    const row = {};
    header.forEach((h, i) => (row[h] = v[i]));
    return row;
  });
}

async function readWhole(path) {
  const readable = fileReadable(path);
  const indexed = await McapIndexedReader.Initialize({ readable });
  const messages = [];
  for await (const m of indexed.readMessages({ validateCrcs: true })) messages.push(m);
  const attachments = [];
  for await (const a of indexed.readAttachments()) attachments.push(a);
  const metadata = [];
  for await (const m of indexed.readMetadata()) metadata.push(m);
  readable.close();
  return { indexed, messages, attachments, metadata };
}

async function checkWhole() {
  const bytes = fs.readFileSync(args.mcap);
  const { indexed, messages, attachments, metadata } = await readWhole(args.mcap);
  const { channelsById: channels, schemasById: schemas, statistics: stats } = indexed;
  const topicOf = (id) => channels.get(id).topic;

  // The stream: every record, CRCs checked, ending with the footer and magic.
  const stream = streamRecords(bytes);
  check(stream.done && !stream.error, "the stream reader reads the whole file", stream.error?.message);
  const dataEnd = stream.records.find((r) => r.type === "DataEnd");
  const dataEndAt = Number(indexed.dataEndOffset);
  check(dataEnd && dataEnd.dataSectionCrc === zlib.crc32(bytes.subarray(0, dataEndAt)),
    "the Data End record's CRC is the data section's");
  const streamMessages = stream.records.filter((r) => r.type === "Message");
  const chunks = stream.records.filter((r) => r.type === "Chunk");
  check(indexed.chunkIndexes.length === chunks.length && chunks.length > 0,
    `a chunk index for each of the ${chunks.length} chunks`);
  check(streamMessages.length === messages.length && BigInt(messages.length) === stats.messageCount,
    `indexed reading, stream reading and the statistics agree: ${messages.length} messages`);
  check(indexed.summaryOffsetsByOpcode.size >= 5, "summary offsets for the summary's groups");
  check(stream.records.some((r) => r.type === "MessageIndex"), "message indexes after the chunks");

  const rfdi = metadata.find((m) => m.name === "rfdi");
  const mode = rfdi?.metadata.get("mode");

  // Channels and schemas.
  const counts = new Map();
  for (const m of messages) counts.set(topicOf(m.channelId), (counts.get(topicOf(m.channelId)) ?? 0) + 1);
  const topics = [...channels.values()].map((c) => c.topic).sort();
  check(JSON.stringify(topics) === JSON.stringify(Object.keys(CHANNELS).sort()),
    `every rfdi topic is a channel (${topics.length})`);
  for (const ch of channels.values()) {
    const schema = schemas.get(ch.schemaId);
    const [type] = CHANNELS[ch.topic] ?? [];
    const n = counts.get(ch.topic) ?? 0;
    console.log(`# ${ch.topic}: ${n} messages (${schema?.name})`);
    check(schema && schema.name === type && schema.encoding === "omgidl" && ch.messageEncoding === "cdr",
      `${ch.topic}: omgidl schema ${type}, cdr messages`);
    check(BigInt(n) === (stats.channelMessageCounts.get(ch.id) ?? 0n), `${ch.topic}: its count is the statistics'`);
    if (args.steps !== undefined && CHANNELS[ch.topic][1]) {
      // In realtime the recorder does not subscribe to the status, which nobody reads there.
      const want = ch.topic === "rfdi/supervisor/status" && mode === "realtime" ? 0 : Number(args.steps);
      check(n === want, `${ch.topic}: ${want} messages (${args.steps} steps, ${mode})`, `${n}`);
    }
  }
  if (args.expectHealth) check((counts.get("rfdi/health") ?? 0) > 0, "heartbeats recorded");
  check(attachments.length === 2 && attachments[0].name === "config.pbtxt" &&
    attachments[1].name === "report.json", "the configuration and the report attached");
  check(rfdi && rfdi.metadata.get("fastdds_version").startsWith("2.9") && rfdi.metadata.get("rfdi_version"),
    "metadata: versions");

  // Decoding, and the values against the report and the trace.
  const decode = decoders(channels, schemas);
  const enums = enumNames(schemas);
  // Per channel in file order (the order each was published in; the indexed reader orders by log
  // time, which several samples of one step share in sim).
  const by = (topic) => streamMessages.filter((m) => topicOf(m.channelId) === topic)
    .map((m) => ({ m, v: decode.get(m.channelId).readMessage(m.data) }));
  const states = by("rfdi/plant/state");
  check(states.every((s, k) => s.v.k === BigInt(k)), "states decode, in step order");
  check(messages.every((m) => m.publishTime <= m.logTime), "no sample logged before it was published");

  const attachedReport = JSON.parse(new TextDecoder().decode(attachments[1].data));
  if (args.report) {
    const report = JSON.parse(fs.readFileSync(args.report, "utf8"));
    const { timing: _a, ...r1 } = report;
    const { timing: _b, ...r2 } = attachedReport;
    check(JSON.stringify(r1) === JSON.stringify(r2), "the attached report is the report written");
    // The alerts: the last sample of each id is the alert as the report has it.
    const alerts = new Map();
    for (const { v } of by("rfdi/supervisor/alert")) alerts.set(v.id, v);
    const decoded = [...alerts.values()].map((a) => ({
      id: Number(a.id),
      severity: enums.Severity[a.severity].toLowerCase(),
      joint: a.joint === 0 ? null : a.joint,
      t_s: a.t,
      text: a.text,
      class: reportName(enums.FaultClass[a.cls]),
      response: reportName(enums.ResponseAction[a.response]),
      acknowledged: a.acknowledged,
    }));
    if (args.expectEvents) check(decoded.length > 0, "alerts recorded");
    check(JSON.stringify(decoded) === JSON.stringify(report.alerts),
      `the ${decoded.length} alerts decoded are the report's`,
      `${JSON.stringify(decoded).slice(0, 300)} vs ${JSON.stringify(report.alerts).slice(0, 300)}`);
    const diagnoses = by("rfdi/supervisor/diagnosis").map(({ v }) => ({
      joint: v.joint, class: reportName(enums.FaultClass[v.cls]), t_s: v.t, confidence: v.confidence,
      committed: v.committed,
    }));
    const want = report.diagnoses.map((d) => ({
      joint: d.joint, class: d.class, t_s: d.t_s, confidence: d.confidence, committed: d.committed,
    }));
    if (args.expectEvents) check(diagnoses.length > 0, "diagnoses recorded");
    check(JSON.stringify(diagnoses) === JSON.stringify(want),
      `the ${diagnoses.length} diagnoses decoded are the report's`);
    const detections = by("rfdi/detector/detection").map(({ v }) => v.joint).sort();
    const wantDet = report.detections.map((d) => d.joint).sort();
    check(JSON.stringify(detections) === JSON.stringify(wantDet), `detections of joints ${detections}`);
  }
  if (args.trace) {
    const rows = readTrace(args.trace);
    check(rows.length === states.length, `the trace's ${rows.length} rows, one a state`);
    const truth = by("rfdi/plant/truth"), torque = by("rfdi/control/torque");
    const residual = by("rfdi/detector/residual"), sig = by("rfdi/identifier/signature");
    let bad = "";
    for (let k = 0; k < rows.length && !bad; ++k) {
      const row = rows[k];
      const vec = (name, arr) => {
        for (let i = 0; i < arr.length; ++i) {
          if (!near(Number(row[`${name}${i + 1}`]), arr[i])) bad = `step ${k}: ${name}${i + 1} ${row[`${name}${i + 1}`]} vs ${arr[i]}`;
        }
      };
      vec("q", states[k].v.q);
      vec("dq", states[k].v.dq);
      vec("tau", torque[k].v.tau);
      vec("eps", residual[k].v.eps);
      vec("D", residual[k].v.dead_zone);
      vec("zeta_hat", sig[k].v.zeta_hat);
      vec("zeta_hat_tau", sig[k].v.zeta_tau);
      vec("zeta", truth[k].v.zeta);
      vec("dq_true", truth[k].v.dq);
      vec("held", truth[k].v.held.map(Number));
      vec("brake", torque[k].v.brake.map(Number));
      if (Number(row.t).toFixed(3) !== states[k].v.t.toFixed(3)) bad = `step ${k}: t`;
    }
    check(!bad, "state, truth, torque, residual and signature at every step are the trace's row", bad);
  }
  if (args.sameAs) {
    const other = streamRecords(fs.readFileSync(args.sameAs)).records;
    const otherTopics = new Map(other.filter((r) => r.type === "Channel").map((r) => [r.id, r.topic]));
    for (const topic of DETERMINISTIC) {
      const mine = streamMessages.filter((m) => topicOf(m.channelId) === topic).map((m) => hex(m.data));
      const theirs = other.filter((r) => r.type === "Message" && otherTopics.get(r.channelId) === topic)
        .map((m) => hex(m.data));
      let first = -1;
      for (let i = 0; i < Math.max(mine.length, theirs.length) && first < 0; ++i) if (mine[i] !== theirs[i]) first = i;
      check(first < 0, `${topic}: the same ${mine.length} samples, byte for byte, as ${args.sameAs}`,
        `${mine.length} vs ${theirs.length}, first difference at ${first}`);
    }
  }
}

function checkTruncated() {
  const bytes = fs.readFileSync(args.mcap);
  const info = JSON.parse(fs.readFileSync(args.info, "utf8"));
  const { records, done, error } = streamRecords(bytes);
  check(!done, "the file is not whole", error?.message);
  const channels = new Map();
  const counts = new Map();
  let chunks = 0, end = 0n, start;
  let timeBase = "";
  for (const r of records) {
    if (r.type === "Channel") channels.set(r.id, r.topic);
    if (r.type === "Metadata" && r.name === "rfdi") timeBase = r.metadata.get("time_base");
    if (r.type === "Chunk") {
      ++chunks;
      end = r.messageEndTime;
    }
    if (r.type === "Message") {
      counts.set(r.channelId, (counts.get(r.channelId) ?? 0) + 1);
      if (start === undefined || r.logTime < start) start = r.logTime;
    }
  }
  const messages = [...counts.values()].reduce((a, b) => a + b, 0);
  console.log(`# read ${chunks} whole chunks, ${messages} messages, then: ${error?.message ?? "end of data"}`);
  check(channels.size === Object.keys(CHANNELS).length, "every channel defined before the cut");
  check(chunks > 0 && chunks === info.truncated_after_chunk,
    `whole chunks read: ${chunks}, as rfdi mcap-info says`, `${info.truncated_after_chunk}`);
  check(messages === info.messages, `messages read: ${messages}, as rfdi mcap-info says`, `${info.messages}`);
  for (const c of info.channels) {
    check((counts.get(c.id) ?? 0) === c.messages, `${c.topic}: ${c.messages} messages`, `${counts.get(c.id) ?? 0}`);
  }
  const t0 = timeBase === "simulated" ? 0n : start;
  const tEnd = Number(end - t0) * 1e-9;
  check(Math.abs(tEnd - info.t_end_s) < 1e-6, `the last whole chunk ends at t = ${tEnd.toFixed(3)} s, as rfdi says`);
  const states = records.filter((r) => r.type === "Message" && channels.get(r.channelId) === "rfdi/plant/state");
  if (states.length > 0) {
    const schema = records.find((r) => r.type === "Schema" && r.name === "rfdi::msg::JointState");
    const reader = new MessageReader(schema.name, parseIDL(new TextDecoder().decode(schema.data)));
    const last = reader.readMessage(states[states.length - 1].data);
    check(Number(last.k) === info.last_state_step, `the last state read is step ${last.k}, as rfdi says`);
  }
}

try {
  if (args.truncated) checkTruncated();
  else await checkWhole();
} catch (e) {
  check(false, "reading the recording", e.stack);
}
console.log(`check_recording: ${passed} passed, ${failed} failed`);
process.exit(failed === 0 ? 0 : 1);
