// The official TypeScript MCP client against SpaceMind's MCP server, over stdio and Streamable HTTP.
//   node client.mjs stdio <spacemind> <domain>
//   node client.mjs http <url>        (the bearer token, when the server wants one: $SPACEMIND_MCP_TOKEN)
// Lists tools, calls image_bright, set_position and image_zoom, checks the content types, prints one
// "PASS ..." / "FAIL ..." line per check and exits non-zero on any failure.
import { Client } from "@modelcontextprotocol/sdk/client/index.js";
import { StdioClientTransport } from "@modelcontextprotocol/sdk/client/stdio.js";
import { StreamableHTTPClientTransport } from "@modelcontextprotocol/sdk/client/streamableHttp.js";

const [mode, a, b] = process.argv.slice(2);
let failures = 0;
const check = (ok, what) => {
  console.log(`${ok ? "PASS" : "FAIL"} ${mode}: ${what}`);
  if (!ok) failures++;
};

const transport = mode === "stdio"
  ? new StdioClientTransport({ command: a, args: ["mcp", "--domain", b], stderr: "ignore" })
  : new StreamableHTTPClientTransport(new URL(a), process.env.SPACEMIND_MCP_TOKEN
      ? { requestInit: { headers: { Authorization: `Bearer ${process.env.SPACEMIND_MCP_TOKEN}` } } }
      : undefined);
const client = new Client({ name: "spacemind-test-client", version: "1.0.0" });
try {
  await client.connect(transport);
  check(client.getServerVersion()?.name === "spacemind-tools", "initialize reports the server");
  const { tools } = await client.listTools();
  const names = tools.map((t) => t.name);
  for (const n of ["image_bright", "set_position", "image_zoom"]) check(names.includes(n), `tools/list has ${n}`);
  check(tools.every((t) => t.inputSchema?.type === "object"), "every tool has an object inputSchema");

  const move = await client.callTool({ name: "set_position", arguments: { dx: 0.5, dy: 0, dz: 0 } });
  check(!move.isError && move.content[0].type === "text" && move.content[0].text.startsWith("Position change sent"),
        "set_position returns text once observed");
  const bright = await client.callTool({ name: "image_bright", arguments: {} });
  check(!bright.isError && bright.content[0].type === "text" && typeof bright.structuredContent?.mean === "number",
        "image_bright returns text and structuredContent");
  const zoom = await client.callTool({ name: "image_zoom", arguments: { scale: 2 } });
  const img = zoom.content.find((c) => c.type === "image");
  check(!zoom.isError && img && img.mimeType === "image/png" && img.data.length > 100, "image_zoom returns MCP image content (image/png)");
  const bad = await client.callTool({ name: "set_position", arguments: { dx: "far", dy: 0, dz: 0 } });
  check(bad.isError === true && bad.content[0].text.includes("argument 'dx'"), "bad arguments -> isError naming the argument");
  let unknownRejected = false;
  try {
    await client.callTool({ name: "warp_drive", arguments: {} });
  } catch (e) {
    unknownRejected = String(e).includes("-32602") || String(e).includes("unknown tool");
  }
  check(unknownRejected, "unknown tool -> JSON-RPC error -32602");
} catch (e) {
  check(false, `unexpected error: ${e}`);
} finally {
  await client.close().catch(() => {});
}
console.log(`${failures === 0 ? "ALL PASS" : failures + " FAILED"} ${mode}`);
process.exit(failures === 0 ? 0 : 1);
