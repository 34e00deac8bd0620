// Runs the parity module: node run.mjs path/to/ergoscan_wasm_parity.wasm
// Prints the values as a JSON array (JSON numbers round-trip f64 exactly; NaN prints as null).
import { readFile } from "node:fs/promises";

const bytes = await readFile(process.argv[2]);
const { instance } = await WebAssembly.instantiate(bytes, {});
const { memory, parity_len, parity_run } = instance.exports;
const len = parity_len();
const ptr = parity_run();
const values = Array.from(new Float64Array(memory.buffer, ptr, len));
console.log(JSON.stringify(values));
