#!/usr/bin/env node
// Plays the Foxglove app's part against a running foxglove_server, with Foxglove's own client
// libraries from npm (the app itself cannot run on a machine without a screen or its web site):
//
//   @foxglove/ws-protocol           FoxgloveClient: the WebSocket protocol (serverInfo, advertise,
//                                   subscribe, binary message data with the log time)
//   @foxglove/rosmsg                parses every advertised ros2msg schema ({ros2: true})
//   @foxglove/rosmsg2-serialization MessageReader: decodes the cdr payloads
//   protobufjs (7, the app's major) decodes protobuf channels from their FileDescriptorSet
//                                   schema (8 would rename fields to camelCase)
//   @foxglove/schemas               the published FrameTransform(s) fields, checked against
//                                   the server's protobuf schema
//   @xmldom/xmldom                  a DOMParser for /robot_description (the app uses the
//                                   browser's; its own URDF parser is not published on npm)
//
// It reads the layout (config/foxglove_layout.json), subscribes to every topic its panels use,
// the transform channels the 3D panel reads and the --also topics, waits (up to --timeout) for
// each one's first message, collects --seconds more and prints ONE JSON summary on stdout
// (the judging is the Python wrapper's, tools/foxglove_app_check.py). Bad usage or no
// connection: one line on stderr, exit 2.
//
//   node check.js --url ws://127.0.0.1:8765 --layout ../../config/foxglove_layout.json
"use strict";

const fs = require("node:fs");
const path = require("node:path");
const { parseArgs } = require("node:util");
const WebSocket = require("ws");
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { parse: parseRosMsg } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const protobuf = require("protobufjs");
const { FileDescriptorSet } = require("protobufjs/ext/descriptor");
const { foxgloveMessageSchemas } = require("@foxglove/schemas/internal");
const { DOMParser } = require("@xmldom/xmldom");

const SDK_SUBPROTOCOL = "foxglove.sdk.v1"; // what foxglove-sdk's server speaks
// schemas the 3D panel takes transforms from (Foxglove's and ROS's)
const TRANSFORM_SCHEMAS = new Set(["foxglove.FrameTransforms", "foxglove.FrameTransform",
  "tf2_msgs/msg/TFMessage", "tf2_msgs/TFMessage"]);
const NUMERIC = new Set(["int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64",
  "float32", "float64", "byte", "char", "bool"]);
const TIME_FIELDS = [{ name: "sec", type: "int32" }, { name: "nanosec", type: "uint32" }];
const LIBRARIES = ["@foxglove/ws-protocol", "@foxglove/rosmsg", "@foxglove/rosmsg2-serialization",
  "@foxglove/schemas", "protobufjs", "ws", "@xmldom/xmldom"];

function fail(message) {
  process.stderr.write(`foxglove_app_client: error: ${message}\n`);
  process.exit(2);
}

function options() {
  let values;
  try {
    ({ values } = parseArgs({ options: {
      url: { type: "string" }, layout: { type: "string" },
      seconds: { type: "string", default: "10" }, timeout: { type: "string", default: "30" },
      also: { type: "string", multiple: true, default: [] } } }));
  } catch (error) {
    fail(error.message);
  }
  if (!values.url || !/^wss?:\/\//.test(values.url)) fail("--url ws://HOST:PORT is required");
  if (!values.layout) fail("--layout FILE is required");
  for (const key of ["seconds", "timeout"]) {
    const value = Number(values[key]);
    if (!Number.isFinite(value) || value <= 0) fail(`--${key} must be > 0, got ${values[key]}`);
    values[key] = value;
  }
  return values;
}

function versions() {
  const found = { node: process.version };
  for (const name of LIBRARIES) {
    const manifest = path.join(__dirname, "node_modules", ...name.split("/"), "package.json");
    found[name] = JSON.parse(fs.readFileSync(manifest, "utf8")).version;
  }
  return found;
}

// ------------------------------------------------------------------------------- the layout

/** A message path of the Foxglove app's syntax, the subset of plain fields and indices:
 *  /topic.field[3].sub -> {topic, tokens: ["field", 3, "sub"]}; anything else is unsupported. */
function parseMessagePath(messagePath) {
  const match = /^(\/[^.[\]{}@]+)(.*)$/.exec(messagePath);
  if (!match) return { topic: null, tokens: [], error: `no topic in ${JSON.stringify(messagePath)}` };
  const tokens = [];
  const rest = match[2];
  const token = /\.([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]/y;
  while (token.lastIndex < rest.length) {
    const at = token.lastIndex;
    const part = token.exec(rest);
    if (!part) {
      return { topic: match[1], tokens, error: `unsupported path syntax at ${JSON.stringify(rest.slice(at))}` };
    }
    tokens.push(part[1] !== undefined ? part[1] : Number(part[2]));
  }
  return { topic: match[1], tokens, error: null };
}

/** Every panel of the layout: the topics and message paths it reads. */
function layoutPanels(layout) {
  const panels = {};
  for (const [id, config] of Object.entries(layout.configById ?? {})) {
    const kind = id.split("!")[0];
    const panel = { kind, topics: [], paths: [], children: [] };
    if (kind === "Plot") {
      for (const series of config.paths ?? []) {
        panel.paths.push({ path: series.value, label: series.label ?? null,
          timestampMethod: series.timestampMethod ?? null });
      }
    } else if (kind === "Table" && config.topicPath) {
      panel.paths.push({ path: config.topicPath, label: null, timestampMethod: null });
    } else if (kind === "3D") {
      panel.topics.push(...Object.keys(config.topics ?? {}));
      for (const layer of Object.values(config.layers ?? {})) {
        if (layer.topic) panel.topics.push(layer.topic);
      }
      panel.followTf = config.followTf ?? null;
      panel.transforms = true; // the 3D panel reads every transform channel
    } else if (kind === "Tab") {
      panel.children = (config.tabs ?? []).map((tab) => tab.layout);
    }
    for (const entry of panel.paths) {
      entry.parsed = parseMessagePath(entry.path);
      if (entry.parsed.topic) panel.topics.push(entry.parsed.topic);
    }
    panel.topics = [...new Set(panel.topics)];
    panels[id] = panel;
  }
  return panels;
}

// ------------------------------------------------------------------------------- the schemas

/** A decoder for a channel, as the app builds one, or {error}. */
function channelDecoder(channel) {
  try {
    if (channel.schemaEncoding === "ros2msg" && channel.encoding === "cdr") {
      const definitions = parseRosMsg(channel.schema, { ros2: true });
      const reader = new MessageReader(definitions);
      return { definitions, decode(data) {
        const message = reader.readMessage(data);
        const used = reader.lastReadHadTrailingBytes() ? reader.lastReadByteLength() : data.byteLength;
        return { message, trailing: new Uint8Array(data.buffer, data.byteOffset + used, data.byteLength - used) };
      } };
    }
    if (channel.schemaEncoding === "protobuf" && channel.encoding === "protobuf") {
      const descriptor = FileDescriptorSet.decode(Buffer.from(channel.schema, "base64"));
      const type = protobuf.Root.fromDescriptor(descriptor).lookupType(channel.schemaName);
      return { protobufType: type, decode(data) {
        const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
        return { message: type.toObject(type.decode(bytes), { longs: Number, defaults: true }),
          trailing: new Uint8Array(0) };
      } };
    }
    return { error: `no decoder for ${channel.encoding}/${channel.schemaEncoding}` };
  } catch (error) {
    return { error: `${channel.schemaEncoding} schema of ${channel.topic} does not parse: ${error.message}` };
  }
}

function findDefinition(definitions, type) {
  const normal = (name) => name.replace("/msg/", "/");
  return definitions.find((d) => d.name !== undefined && normal(d.name) === normal(type));
}

/** The leaf type of a path in the parsed ros2msg definitions, or {error}. */
function schemaLeaf(definitions, tokens) {
  let fields = definitions[0].definitions.filter((f) => !f.isConstant);
  let current = null; // the field the last token named
  let indexed = false;
  for (const token of tokens) {
    if (typeof token === "number") {
      if (!current || !current.isArray || indexed) return { error: `[${token}] on a non-array` };
      if (current.arrayLength !== undefined && token >= current.arrayLength) {
        return { error: `[${token}] beyond ${current.name}[${current.arrayLength}]` };
      }
      indexed = true;
      continue;
    }
    if (current) {
      if (current.isArray && !indexed) return { error: `.${token} on the array ${current.name}` };
      if (current.type === "time" || current.type === "duration") fields = TIME_FIELDS;
      else if (!current.isComplex) return { error: `.${token} below the ${current.type} ${current.name}` };
      else {
        const definition = findDefinition(definitions, current.type);
        if (!definition) return { error: `no definition of ${current.type}` };
        fields = definition.definitions.filter((f) => !f.isConstant);
      }
    }
    current = fields.find((f) => f.name === token);
    indexed = false;
    if (!current) return { error: `no field ${token} (${fields.map((f) => f.name).join(", ")})` };
  }
  if (!current) return { type: "message", numeric: false };
  const type = current.isArray && !indexed ? `${current.type}[]` : current.type;
  return { type, numeric: NUMERIC.has(type) };
}

/** The published FrameTransform(s) fields missing from a protobuf type (by name, recursively
 *  through the nested messages of @foxglove/schemas). */
function missingSchemaFields(type, schemaName) {
  const schema = foxgloveMessageSchemas[schemaName];
  if (!schema) return [];
  const missing = [];
  for (const field of schema.fields) {
    const pbField = type.fields[field.name];
    const nested = field.type.type === "nested" ? field.type.schema : null;
    if (!pbField) {
      missing.push(`${schemaName}.${field.name}`);
    } else if (nested?.protoEquivalent) { // time: google.protobuf.Timestamp, renamed by the app
      if (pbField.resolvedType?.fullName !== `.${nested.protoEquivalent}`) {
        missing.push(`${schemaName}.${field.name} as ${nested.protoEquivalent}`);
      }
    } else if (nested && pbField.resolvedType) {
      missing.push(...missingSchemaFields(pbField.resolvedType, field.type.schema.name));
    }
  }
  return missing;
}

// ------------------------------------------------------------------------------- decoded data

function toNumber(value) {
  if (typeof value === "bigint") return Number(value);
  if (typeof value === "boolean") return value ? 1 : 0;
  return typeof value === "number" ? value : undefined;
}

/** Walks a decoded message along the tokens: {value, label} (label: name[i] of a named vector). */
function resolvePath(message, tokens) {
  let node = message;
  let parent = null;
  for (const token of tokens) {
    if (node === null || node === undefined) return { found: false };
    parent = node;
    node = typeof token === "number" ? (token < node.length ? node[token] : undefined) : node[token];
  }
  if (node === undefined) return { found: false };
  const last = tokens[tokens.length - 1];
  const label = typeof last === "number" && parent !== null && Array.isArray(message.name)
    && message.name.length === parent.length ? message.name[last] : undefined;
  return { found: true, value: node, label };
}

function stampNs(stamp) {
  if (!stamp) return null;
  if ("seconds" in stamp) return Number(stamp.seconds) * 1e9 + Number(stamp.nanos ?? 0);
  return Number(stamp.sec) * 1e9 + Number(stamp.nanosec ?? stamp.nsec ?? 0);
}

function headers(message) {
  if (message?.header) return [message.header];
  if (Array.isArray(message?.markers)) return message.markers.map((m) => m.header).filter(Boolean);
  return [];
}

/** The transforms of a decoded Foxglove or ROS transform message, normalised. */
function transformsOf(message) {
  const list = Array.isArray(message.transforms) ? message.transforms : [message];
  return list.map((t) => t.transform
    ? { parent: t.header.frame_id, child: t.child_frame_id, stamp: stampNs(t.header.stamp),
      translation: t.transform.translation, rotation: t.transform.rotation }
    : { parent: t.parent_frame_id, child: t.child_frame_id, stamp: stampNs(t.timestamp),
      translation: t.translation, rotation: t.rotation });
}

class Range {
  constructor() { this.min = Infinity; this.max = -Infinity; this.count = 0; this.nonFinite = 0; }
  add(value) {
    if (!Number.isFinite(value)) { this.nonFinite += 1; return; }
    this.count += 1;
    this.min = Math.min(this.min, value);
    this.max = Math.max(this.max, value);
  }
  json() {
    return this.count ? { min: this.min, max: this.max, count: this.count, non_finite: this.nonFinite }
      : { min: null, max: null, count: 0, non_finite: this.nonFinite };
  }
}

// ------------------------------------------------------------------------------- quaternions

function quatMultiply(a, b) {
  return { w: a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
    x: a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
    y: a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
    z: a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w };
}

function quatConjugate(q) { return { w: q.w, x: -q.x, y: -q.y, z: -q.z }; }

/** URDF rpy (fixed axes x, then y, then z) as a quaternion. */
function quatFromRpy([roll, pitch, yaw]) {
  const axis = (angle, x, y, z) => ({ w: Math.cos(angle / 2), x: x * Math.sin(angle / 2),
    y: y * Math.sin(angle / 2), z: z * Math.sin(angle / 2) });
  return quatMultiply(axis(yaw, 0, 0, 1), quatMultiply(axis(pitch, 0, 1, 0), axis(roll, 1, 0, 0)));
}

/** The angle [rad] of the rotation from a to b (atan2 form: exact near 0, unlike acos). */
function angleBetween(a, b) {
  const d = quatMultiply(quatConjugate(a), b);
  return 2 * Math.atan2(Math.hypot(d.x, d.y, d.z), Math.abs(d.w));
}

/** The signed angle about a unit axis of a relative rotation, and how far the rotation is
 *  from one about that axis (the norm of its vector part across the axis). */
function angleAbout(q, axis) {
  const along = q.x * axis[0] + q.y * axis[1] + q.z * axis[2];
  const across = Math.hypot(q.x - along * axis[0], q.y - along * axis[1], q.z - along * axis[2]);
  return { angle: wrapAngle(2 * Math.atan2(along, q.w)), offAxis: across };
}

function wrapAngle(a) { return Math.atan2(Math.sin(a), Math.cos(a)); }

// ------------------------------------------------------------------------------- the URDF

function parseUrdf(text) {
  const problems = [];
  let document;
  try {
    document = new DOMParser({ onError: (level, message) => {
      if (level !== "warning") problems.push(message);
    } }).parseFromString(text, "text/xml");
  } catch (error) {
    return { parsed: false, error: error.message };
  }
  const robot = document?.documentElement;
  if (problems.length || !robot || robot.nodeName !== "robot") {
    return { parsed: false, error: problems[0] ?? `root element ${robot?.nodeName} is not <robot>` };
  }
  const numbers = (element, name, fallback) => {
    const value = element?.getAttribute(name);
    return value ? value.trim().split(/\s+/).map(Number) : fallback;
  };
  const children = (element, tag) => Array.from(element.childNodes).filter((n) => n.nodeName === tag);
  const links = children(robot, "link").map((link) => link.getAttribute("name"));
  const geometry = {};
  const meshes = [];
  for (const link of children(robot, "link")) {
    for (const visual of children(link, "visual")) {
      for (const shape of children(visual, "geometry").flatMap((g) => Array.from(g.childNodes))) {
        if (shape.nodeType !== 1) continue;
        geometry[shape.nodeName] = (geometry[shape.nodeName] ?? 0) + 1;
        if (shape.nodeName === "mesh") meshes.push(shape.getAttribute("filename"));
      }
    }
  }
  const joints = children(robot, "joint").map((joint) => {
    const origin = children(joint, "origin")[0];
    const axis = numbers(children(joint, "axis")[0], "xyz", [1, 0, 0]);
    const norm = Math.hypot(...axis);
    return { name: joint.getAttribute("name"), type: joint.getAttribute("type"),
      parent: children(joint, "parent")[0]?.getAttribute("link"),
      child: children(joint, "child")[0]?.getAttribute("link"),
      xyz: numbers(origin, "xyz", [0, 0, 0]), rpy: numbers(origin, "rpy", [0, 0, 0]),
      axis: axis.map((a) => a / norm) };
  });
  return { parsed: true, name: robot.getAttribute("name"), links, joints, geometry, meshes };
}

// ------------------------------------------------------------------------------- connecting

/** Opens a WebSocket offering these subprotocols: {accepted, negotiated} or {accepted: false, reason}. */
function probeSubprotocol(url, offer, timeoutS) {
  return new Promise((resolve) => {
    const ws = new WebSocket(url, offer);
    const timer = setTimeout(() => { ws.terminate(); resolve({ accepted: false, reason: "timeout" }); },
      timeoutS * 1000);
    const done = (result) => { clearTimeout(timer); resolve(result); };
    ws.on("unexpected-response", (_request, response) => {
      done({ accepted: false, reason: `HTTP ${response.statusCode}` });
      ws.terminate();
    });
    ws.on("open", () => { done({ accepted: true, negotiated: ws.protocol }); ws.close(); });
    ws.on("error", (error) => done({ accepted: false, reason: error.message }));
  });
}

async function main() {
  const args = options();
  let layout;
  try {
    layout = JSON.parse(fs.readFileSync(args.layout, "utf8"));
  } catch (error) {
    fail(`--layout ${args.layout}: ${error.message}`);
  }
  const panels = layoutPanels(layout);
  const wanted = new Set([...Object.values(panels).flatMap((p) => p.topics), ...args.also]);

  // The library's own subprotocol (what Foxglove's ws-protocol clients offer), then the SDK's.
  // Both alone, then both offered (the library's first), as a client speaking either would.
  const legacy = FoxgloveClient.SUPPORTED_SUBPROTOCOL;
  const subprotocols = {};
  for (const offer of [[legacy], [SDK_SUBPROTOCOL], [legacy, SDK_SUBPROTOCOL]]) {
    subprotocols[offer.join(", ")] = await probeSubprotocol(args.url, offer, args.timeout);
  }
  const used = [legacy, SDK_SUBPROTOCOL].find((p) => subprotocols[p].accepted);
  if (!used) fail(`${args.url} refused every subprotocol: ${JSON.stringify(subprotocols)}`);

  const ws = new WebSocket(args.url, [used]);
  const client = new FoxgloveClient({ ws });
  const state = { serverInfo: null, channels: new Map(), subscriptions: new Map(), errors: [],
    statuses: [], description: null, transforms: new Map(), jointStates: new Map(),
    connected: false, closed: null };

  client.on("open", () => { state.connected = true; });
  client.on("error", (error) => { state.errors.push(String(error?.message ?? error)); });
  client.on("close", (event) => { state.closed = event?.code ?? "closed"; });
  client.on("serverInfo", (info) => { state.serverInfo = info; });
  client.on("status", (status) => { state.statuses.push(status); });
  client.on("advertise", (channels) => {
    for (const channel of channels) {
      const decoder = channelDecoder(channel);
      const entry = { channel, decoder, subscribed: false, messages: 0, decodeErrors: [],
        trailing: { messages: 0, maxBytes: 0, nonZero: 0 }, logTime: new Range(), logTimeBackwards: 0, lastLogTime: -Infinity,
        receiveOffset: new Range(), stamp: new Range(), frameIds: new Set(), namespaces: new Set(),
        maxMarkers: 0, paths: new Map() };
      if (decoder.protobufType) {
        entry.schemaFieldsMissing = missingSchemaFields(decoder.protobufType,
          channel.schemaName.replace(/^foxglove\./, ""));
      }
      for (const series of Object.values(panels).flatMap((p) => p.paths)) {
        if (series.parsed.topic === channel.topic && !series.parsed.error) {
          entry.paths.set(series.path, { tokens: series.parsed.tokens, resolved: 0, unresolved: 0,
            notNumeric: 0, range: new Range(), labels: new Set() });
        }
      }
      state.channels.set(channel.id, entry);
      const transforms = TRANSFORM_SCHEMAS.has(channel.schemaName);
      if ((wanted.has(channel.topic) || transforms) && !decoder.error) {
        state.subscriptions.set(client.subscribe(channel.id), entry);
        entry.subscribed = true;
        entry.subscribedAt = Date.now();
      }
    }
  });
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const entry = state.subscriptions.get(subscriptionId);
    if (!entry) return;
    if (entry.messages === 0) entry.firstAfterS = (Date.now() - entry.subscribedAt) / 1e3;
    entry.messages += 1;
    const logTime = Number(timestamp);
    entry.logTime.add(logTime / 1e9);
    if (logTime < entry.lastLogTime) entry.logTimeBackwards += 1;
    entry.lastLogTime = logTime;
    entry.receiveOffset.add(Date.now() / 1e3 - logTime / 1e9);
    let decoded;
    try {
      decoded = entry.decoder.decode(data);
    } catch (error) {
      if (entry.decodeErrors.length < 3) entry.decodeErrors.push(error.message);
      return;
    }
    // CDR ignores bytes after the message: zeros are the writer's alignment padding, anything
    // else would mean the schema does not describe the payload
    if (decoded.trailing.length) {
      entry.trailing.messages += 1;
      entry.trailing.maxBytes = Math.max(entry.trailing.maxBytes, decoded.trailing.length);
      if (decoded.trailing.some((b) => b !== 0)) entry.trailing.nonZero += 1;
    }
    take(state, entry, decoded.message);
  });

  const connected = Date.now();
  while (!state.connected && state.closed === null && Date.now() - connected < args.timeout * 1000) {
    await new Promise((resolve) => setTimeout(resolve, 20));
  }
  if (!state.connected) fail(`no connection to ${args.url} within ${args.timeout} s (${state.errors.join("; ")})`);
  // The window opens once every subscribed channel has sent its first message (the server
  // subscribes on DDS only now, and discovery takes its time) or after --timeout.
  const opened = Date.now();
  const silent = () => [...state.subscriptions.values()].filter((e) => e.messages === 0);
  while ((state.subscriptions.size === 0 || silent().length) && Date.now() - opened < args.timeout * 1000) {
    await new Promise((resolve) => setTimeout(resolve, 20));
  }
  state.firstMessagesAfterS = (Date.now() - opened) / 1e3;
  state.silent = silent().map((e) => e.channel.topic);
  await new Promise((resolve) => setTimeout(resolve, args.seconds * 1000));
  client.close();
  process.stdout.write(JSON.stringify(summary(args, used, subprotocols, panels, state), null, 1) + "\n");
  process.exit(0);
}

/** Files one decoded message into its channel's statistics. */
function take(state, entry, message) {
  const topic = entry.channel.topic;
  for (const header of headers(message)) {
    entry.stamp.add(stampNs(header.stamp) / 1e9);
    entry.frameIds.add(header.frame_id);
  }
  if (Array.isArray(message.markers)) {
    entry.maxMarkers = Math.max(entry.maxMarkers, message.markers.length);
    for (const marker of message.markers) entry.namespaces.add(marker.ns);
  }
  if (TRANSFORM_SCHEMAS.has(entry.channel.schemaName)) {
    for (const t of transformsOf(message)) {
      const key = `${t.parent}\u0000${t.child}`;
      if (!state.transforms.has(key)) state.transforms.set(key, { parent: t.parent, child: t.child, list: [] });
      state.transforms.get(key).list.push(t);
    }
  }
  if (entry.channel.schemaName === "std_msgs/msg/String" && topic === "/robot_description") {
    state.description = message.data;
  }
  if (entry.channel.schemaName === "sensor_msgs/msg/JointState" && topic === "/joint_states") {
    const positions = {};
    message.name.forEach((name, i) => { positions[name] = message.position[i]; });
    state.jointStates.set(stampNs(message.header.stamp), positions);
  }
  for (const stats of entry.paths.values()) {
    const result = resolvePath(message, stats.tokens);
    const value = result.found ? toNumber(result.value) : undefined;
    if (!result.found) stats.unresolved += 1;
    else if (value === undefined && stats.tokens.length) stats.notNumeric += 1;
    else stats.resolved += 1;
    if (value !== undefined) stats.range.add(value);
    if (result.label !== undefined) stats.labels.add(result.label);
  }
}

// ------------------------------------------------------------------------------- the summary

function channelSummary(entry) {
  const c = entry.channel;
  return { id: c.id, schema_name: c.schemaName, encoding: c.encoding, schema_encoding: c.schemaEncoding,
    schema_parsed: !entry.decoder.error, schema_error: entry.decoder.error ?? null,
    schema_fields_missing: entry.schemaFieldsMissing ?? null,
    subscribed: entry.subscribed, first_message_after_subscribe_s: entry.firstAfterS ?? null,
    messages: entry.messages, decode_errors: entry.decodeErrors,
    trailing_bytes: { messages: entry.trailing.messages, max_bytes: entry.trailing.maxBytes,
      non_zero: entry.trailing.nonZero }, log_time_s: entry.logTime.json(),
    log_time_backwards: entry.logTimeBackwards, receive_minus_log_time_s: entry.receiveOffset.json(),
    header_stamp_s: entry.stamp.json(), frame_ids: [...entry.frameIds].sort(),
    marker_namespaces: [...entry.namespaces].sort(), max_markers: entry.maxMarkers };
}

function armSummary(state, panels) {
  const urdf = state.description === null ? { parsed: false, error: "no /robot_description message" }
    : parseUrdf(state.description);
  const transforms = [...state.transforms.values()].map(({ parent, child, list }) => {
    const first = list[0];
    let moved = 0;
    let translated = 0;
    let unit = 0;
    const stamps = new Range();
    for (const t of list) {
      moved = Math.max(moved, angleBetween(first.rotation, t.rotation));
      translated = Math.max(translated, Math.hypot(t.translation.x - first.translation.x,
        t.translation.y - first.translation.y, t.translation.z - first.translation.z));
      unit = Math.max(unit, Math.abs(Math.hypot(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w) - 1));
      stamps.add(t.stamp / 1e9);
    }
    return { parent, child, messages: list.length, max_rotation_change_rad: moved,
      max_translation_change_m: translated, max_quaternion_norm_error: unit, stamp_s: stamps.json() };
  });
  const arm = { urdf, transforms, joints: [] };
  if (!urdf.parsed) return arm;
  const byPair = new Map([...state.transforms.values()].map((t) => [`${t.parent}\u0000${t.child}`, t]));
  for (const joint of urdf.joints) {
    const found = byPair.get(`${joint.parent}\u0000${joint.child}`);
    const row = { name: joint.name, type: joint.type, parent: joint.parent, child: joint.child,
      transform: Boolean(found), max_origin_error_m: null, max_off_axis: null,
      angle_vs_joint_states: { compared: 0, max_error_rad: null }, angle_range_rad: null };
    if (found) {
      // the URDF layer draws the child at parent * origin * rotation(axis, q): undo the origin
      const origin = quatFromRpy(joint.rpy);
      const angles = new Range();
      let originError = 0;
      let offAxis = 0;
      let angleError = 0;
      for (const t of found.list) {
        originError = Math.max(originError, Math.hypot(t.translation.x - joint.xyz[0],
          t.translation.y - joint.xyz[1], t.translation.z - joint.xyz[2]));
        const relative = quatMultiply(quatConjugate(origin), t.rotation);
        const { angle, offAxis: off } = angleAbout(relative, joint.axis);
        offAxis = Math.max(offAxis, joint.type === "fixed" ? angleBetween(relative, { w: 1, x: 0, y: 0, z: 0 }) : off);
        angles.add(angle);
        const positions = state.jointStates.get(t.stamp);
        if (joint.type !== "fixed" && positions && joint.name in positions) {
          angleError = Math.max(angleError, Math.abs(wrapAngle(angle - positions[joint.name])));
          row.angle_vs_joint_states.compared += 1;
        }
      }
      row.max_origin_error_m = originError;
      row.max_off_axis = offAxis;
      row.angle_range_rad = angles.json();
      if (row.angle_vs_joint_states.compared) row.angle_vs_joint_states.max_error_rad = angleError;
    }
    arm.joints.push(row);
  }
  const children = new Set(urdf.joints.map((j) => j.child));
  arm.root_links = urdf.links.filter((l) => !children.has(l));
  const framed = new Set(transforms.flatMap((t) => [t.parent, t.child]));
  arm.links_without_transform = urdf.links.filter((l) => !framed.has(l));
  arm.transform_children_not_in_urdf = transforms.map((t) => t.child).filter((c) => !urdf.links.includes(c));
  const follow = Object.values(panels).find((p) => p.kind === "3D")?.followTf ?? null;
  arm.follow_frame = follow;
  arm.follow_frame_in_urdf = follow === null ? null : urdf.links.includes(follow);
  return arm;
}

function summary(args, used, subprotocols, panels, state) {
  // the paths of every panel, resolved against the schema and against every decoded message
  const byTopic = new Map([...state.channels.values()].map((e) => [e.channel.topic, e]));
  const panelRows = {};
  for (const [id, panel] of Object.entries(panels)) {
    const row = { kind: panel.kind, topics: {}, paths: [], children: panel.children };
    for (const topic of panel.topics) {
      const entry = byTopic.get(topic);
      row.topics[topic] = entry ? { advertised: true, messages: entry.messages, schema_parsed: !entry.decoder.error }
        : { advertised: false, messages: 0, schema_parsed: false };
    }
    for (const series of panel.paths) {
      const entry = byTopic.get(series.parsed.topic);
      const out = { path: series.path, label: series.label, timestamp_method: series.timestampMethod,
        syntax_error: series.parsed.error, topic: series.parsed.topic, advertised: Boolean(entry),
        schema_type: null, schema_error: null, messages: 0, resolved: 0, unresolved: 0,
        not_numeric: 0, range: null, names: [] };
      if (entry && !series.parsed.error && entry.decoder.definitions) {
        const leaf = schemaLeaf(entry.decoder.definitions, series.parsed.tokens);
        out.schema_type = leaf.type ?? null;
        out.schema_error = leaf.error ?? null;
      }
      const stats = entry?.paths.get(series.path);
      if (stats) {
        Object.assign(out, { messages: entry.messages, resolved: stats.resolved, unresolved: stats.unresolved,
          not_numeric: stats.notNumeric, range: stats.range.json(), names: [...stats.labels] });
      }
      row.paths.push(out);
    }
    if (panel.kind === "3D") {
      row.follow_tf = panel.followTf;
      row.transform_channels = [...state.channels.values()].filter((e) => TRANSFORM_SCHEMAS.has(e.channel.schemaName))
        .map((e) => e.channel.topic);
    }
    panelRows[id] = row;
  }
  const channels = {};
  for (const entry of state.channels.values()) channels[entry.channel.topic] = channelSummary(entry);
  return { url: args.url, libraries: versions(), subprotocols, subprotocol_used: used,
    seconds: args.seconds, first_messages_after_s: state.firstMessagesAfterS,
    silent_at_window_start: state.silent,
    server_info: state.serverInfo && { name: state.serverInfo.name, capabilities: state.serverInfo.capabilities,
      supported_encodings: state.serverInfo.supportedEncodings ?? null, metadata: state.serverInfo.metadata ?? null },
    client_errors: state.errors.slice(0, 10), statuses: state.statuses.slice(0, 10), channels,
    panels: panelRows, arm: armSummary(state, panels) };
}

process.on("unhandledRejection", (error) => fail(String(error?.stack ?? error)));
main();
