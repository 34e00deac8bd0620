// Runs the parity module: node run.mjs path/to/ergoscan_wasm_parity.wasm [designs|episodes]
// designs (default): the chain designs' values as a JSON array (JSON numbers round-trip f64
// exactly; NaN prints as null). episodes: the recorded trials' text (case lines and JSON lines),
// as the module wrote it. functions: the names of the module's functions (its name section), one a
// line.
import { readFile } from "node:fs/promises";

const bytes = await readFile(process.argv[2]);
const mode = process.argv[3] ?? "designs";
const { instance } = await WebAssembly.instantiate(bytes, {});
const e = instance.exports;
if (mode === "functions") {
  const [section] = WebAssembly.Module.customSections(new WebAssembly.Module(bytes), "name");
  const b = new Uint8Array(section ?? new ArrayBuffer(0));
  let p = 0;
  const leb = () => {
    let r = 0, s = 0, x;
    do { x = b[p++]; r |= (x & 0x7f) << s; s += 7; } while (x & 0x80);
    return r >>> 0;
  };
  const names = [];
  while (p < b.length) {
    const id = b[p++];
    const end = leb() + p;
    if (id === 1) {
      for (let n = leb(); n > 0; n--) {
        leb();
        const l = leb();
        names.push(new TextDecoder().decode(b.subarray(p, p + l)));
        p += l;
      }
    }
    p = end;
  }
  console.log(names.join("\n"));
} else if (mode === "episodes") {
  const ptr = e.episodes_run();
  const len = e.episodes_len();
  process.stdout.write(Buffer.from(new Uint8Array(e.memory.buffer, ptr, len)));
} else {
  const len = e.parity_len();
  const ptr = e.parity_run();
  const values = Array.from(new Float64Array(e.memory.buffer, ptr, len));
  console.log(JSON.stringify(values));
}
