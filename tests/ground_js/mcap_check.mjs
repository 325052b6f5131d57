// Reads an MCAP file with the official MCAP readers and decoders and prints what they see, so that
// tests/libs/test_mcap.cpp can hold SpaceMind's writer to them.
//
//   node mcap_check.mjs FILE [--truncated]
//
// A complete file is read with McapIndexedReader (summary, indexes, summary and data-section CRCs)
// and with McapStreamReader (chunk CRCs), and both must yield the same messages. --truncated: a
// recorder killed mid-way; only the stream reader, which must run out of data before a footer.
// stdout: one JSON line per message in file order,
//   {"topic", "schema", "sequence", "log_time", "publish_time", "decoded"}
// (nanoseconds and other 64-bit integers as strings, byte arrays as {"bytes": N}), then
//   {"summary": {"messages", "channels": {topic: count}, "crc_checked": true, "indexed"}}.
// Any reader or decoder error: a message on stderr and exit status 1.
import { readFile } from "node:fs/promises";
import { crc32 } from "node:zlib";

import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader as IdlMessageReader } from "@foxglove/omgidl-serialization";
import { parse as parseRosMsg } from "@foxglove/rosmsg";
import { MessageReader as Ros2MessageReader } from "@foxglove/rosmsg2-serialization";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";

function decoderFor(schema, channel) {
  const text = () => new TextDecoder().decode(schema.data);
  if (schema?.encoding === "omgidl") {
    const reader = new IdlMessageReader(schema.name, parseIDL(text()));
    return (data) => reader.readMessage(data);
  }
  if (schema?.encoding === "ros2msg") {
    const reader = new Ros2MessageReader(parseRosMsg(text(), { ros2: true }));
    return (data) => reader.readMessage(data);
  }
  if (channel.messageEncoding === "json") return (data) => JSON.parse(new TextDecoder().decode(data));
  return (data) => data;
}

// JSON has no 64-bit integers or byte strings.
function plain(_key, value) {
  if (typeof value === "bigint") return value.toString();
  if (value instanceof Uint8Array || value instanceof Int8Array) return { bytes: value.length };
  if (ArrayBuffer.isView(value)) return Array.from(value);
  return value;
}

// Decodes messages of the channels it has been told about, one decoder per channel.
class Decoder {
  #decoders = new Map();
  constructor(schemasById, channelsById) {
    this.schemasById = schemasById;
    this.channelsById = channelsById;
  }
  line(message) {
    const channel = this.channelsById.get(message.channelId);
    if (!channel) throw new Error(`message on unknown channel ${message.channelId}`);
    const schema = this.schemasById.get(channel.schemaId);
    if (!this.#decoders.has(channel.id)) this.#decoders.set(channel.id, decoderFor(schema, channel));
    return JSON.stringify(
      {
        topic: channel.topic,
        schema: schema?.name ?? "",
        sequence: message.sequence,
        log_time: message.logTime,
        publish_time: message.publishTime,
        decoded: this.#decoders.get(channel.id)(message.data),
      },
      plain,
    );
  }
}

// Messages in file order; done: whether the reader reached a valid footer.
function streamRead(bytes, decompressHandlers) {
  const reader = new McapStreamReader({ validateCrcs: true, decompressHandlers });
  const decoder = new Decoder(new Map(), new Map());
  const lines = [];
  reader.append(bytes);
  for (let record; (record = reader.nextRecord()); ) {
    if (record.type === "Schema") decoder.schemasById.set(record.id, record);
    else if (record.type === "Channel") decoder.channelsById.set(record.id, record);
    else if (record.type === "Message") lines.push(decoder.line(record));
  }
  return { lines, done: reader.done() };
}

async function indexedRead(bytes, decompressHandlers) {
  const readable = {
    size: async () => BigInt(bytes.length),
    read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
  };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  // The readers check the summary CRC and each chunk's, not the data section's.
  if (reader.dataSectionCrc === undefined) throw new Error("DataEnd has no data section CRC");
  const actual = crc32(bytes.subarray(0, Number(reader.dataEndOffset)));
  if (actual !== reader.dataSectionCrc)
    throw new Error(`data section CRC ${actual} (DataEnd says ${reader.dataSectionCrc})`);
  const decoder = new Decoder(reader.schemasById, reader.channelsById);
  const lines = [];
  for await (const message of reader.readMessages({ validateCrcs: true })) lines.push(decoder.line(message));
  return { lines, statistics: reader.statistics, channelsById: reader.channelsById };
}

function countByTopic(lines) {
  const counts = {};
  for (const line of lines) {
    const { topic } = JSON.parse(line);
    counts[topic] = (counts[topic] ?? 0) + 1;
  }
  return counts;
}

// The statistics record must count what the readers found.
function checkStatistics(statistics, channelsById, lines) {
  if (!statistics) throw new Error("no Statistics record in the summary");
  if (statistics.messageCount !== BigInt(lines.length))
    throw new Error(`Statistics counts ${statistics.messageCount} messages, the readers found ${lines.length}`);
  const counts = countByTopic(lines);
  for (const [id, count] of statistics.channelMessageCounts) {
    const topic = channelsById.get(id)?.topic;
    if (BigInt(counts[topic] ?? 0) !== count)
      throw new Error(`Statistics counts ${count} messages on ${topic}, the readers found ${counts[topic] ?? 0}`);
  }
}

async function main(args) {
  const file = args.find((a) => !a.startsWith("--"));
  const truncated = args.includes("--truncated");
  if (!file || args.some((a) => a.startsWith("--") && a !== "--truncated"))
    throw new Error("usage: node mcap_check.mjs FILE [--truncated]");
  const bytes = await readFile(file);
  const decompressHandlers = await loadDecompressHandlers();

  const stream = streamRead(bytes, decompressHandlers);
  if (truncated && stream.done) throw new Error("--truncated, but the stream reader found a complete file");
  if (!truncated && !stream.done) throw new Error("the stream reader ran out of data before the footer");
  if (!truncated) {
    const indexed = await indexedRead(bytes, decompressHandlers);
    // The indexed reader yields log-time order, the stream reader file order: compare as sets.
    if (JSON.stringify([...indexed.lines].sort()) !== JSON.stringify([...stream.lines].sort()))
      throw new Error(`the indexed reader found ${indexed.lines.length} messages that differ from the stream reader's ${stream.lines.length}`);
    checkStatistics(indexed.statistics, indexed.channelsById, indexed.lines);
  }
  for (const line of stream.lines) process.stdout.write(line + "\n");
  const summary = { messages: stream.lines.length, channels: countByTopic(stream.lines), crc_checked: true, indexed: !truncated };
  process.stdout.write(JSON.stringify({ summary }) + "\n");
}

main(process.argv.slice(2)).catch((error) => {
  process.stderr.write(`mcap_check: ${error.message}\n`);
  process.exit(1);
});
