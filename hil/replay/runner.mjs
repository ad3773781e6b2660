// Runs a real MicroPython (official WebAssembly port, 1.27) for hil/replay/micropython.py.
// argv: <path to micropython.mjs> <heap bytes>
// stdin: requests, one JSON object per line: {"files": {path: text}}, {"binfiles": {path: base64}},
//        {"code": text} or {"read": path} (answers the file's bytes as base64 in "out")
// stdout: one JSON line per request: {"ok": bool, "out": text, "error": text}
import { createInterface } from "node:readline";
const [mjs, heap] = process.argv.slice(2);
const { loadMicroPython } = await import(mjs);
let out = [];
const mp = await loadMicroPython({ heapsize: parseInt(heap), stdout: (s) => out.push(s), stderr: (s) => out.push(s), linebuffer: false });
const rl = createInterface({ input: process.stdin, terminal: false });
const dec = new TextDecoder();
function mkdirs(p) {
  const parts = p.split("/").filter((x) => x); let cur = "";
  for (const d of parts.slice(0, -1)) { cur += "/" + d; try { mp.FS.mkdir(cur); } catch (e) {} }
}
for await (const line of rl) {
  const req = JSON.parse(line);
  out = [];
  let ok = true, error = "";
  try {
    if (req.files) for (const [p, text] of Object.entries(req.files)) { mkdirs(p); mp.FS.writeFile(p, text); }
    if (req.binfiles) for (const [p, b64] of Object.entries(req.binfiles)) { mkdirs(p); mp.FS.writeFile(p, Buffer.from(b64, "base64")); }
    if (req.code) mp.runPython(req.code);
    if (req.read) out.push(Buffer.from(mp.FS.readFile(req.read)).toString("base64"));
  } catch (e) { ok = false; error = e.type ? e.type + ": " + e.message : String(e); }
  const text = out.map((c) => (typeof c === "string" ? c : dec.decode(c))).join("");
  process.stdout.write(JSON.stringify({ ok, out: text, error }) + "\n");
}
