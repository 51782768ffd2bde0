// meshoptimizer's own encoder and decoder (the npm package `meshoptimizer`, found through
// NODE_PATH), for tests/meshopt_independent.rs:
//
//   node tests/meshopt_reference.js DIR
//
// DIR/manifest.json lists cases {name, mode, filter, count, stride, bits, version, level,
// encode}.
// For a case with `encode`, DIR/NAME.raw holds its input: for the filters, float32 values
// (four per element for OCTAHEDRAL, QUATERNION and COLOR, stride / 4 for EXPONENTIAL), else the
// element bytes (indices as little-endian integers of `stride` bytes); the filter (at `bits`
// bits) and the glTF codec (encodeGltfBuffer, vertex codec `version`: 0 is the only one
// EXT_meshopt_compression has, KHR_meshopt_compression adds 1) write DIR/NAME.enc. For every case, DIR/NAME.enc is then decoded by the reference decoder
// into DIR/NAME.ref.
const fs = require('fs');
const path = require('path');
const { pathToFileURL } = require('url');

async function main() {
  const dir = process.argv[2];
  // The encoder ships as an ES module: resolve it through NODE_PATH like a CommonJS package,
  // then import it by file URL. The decoder has a CommonJS build.
  const { MeshoptEncoder } = await import(
    pathToFileURL(require.resolve('meshoptimizer/encoder')).href
  );
  const MeshoptDecoder = require('meshoptimizer/decoder.cjs');
  await MeshoptEncoder.ready;
  await MeshoptDecoder.ready;
  const cases = JSON.parse(fs.readFileSync(path.join(dir, 'manifest.json'), 'utf8'));
  for (const c of cases) {
    const file = (ext) => path.join(dir, `${c.name}.${ext}`);
    if (c.encode) {
      const raw = fs.readFileSync(file('raw'));
      let input = new Uint8Array(raw.buffer, raw.byteOffset, raw.byteLength);
      const floats = () => new Float32Array(raw.buffer, raw.byteOffset, raw.byteLength / 4);
      if (c.filter === 'OCTAHEDRAL') {
        input = MeshoptEncoder.encodeFilterOct(floats(), c.count, c.stride, c.bits);
      } else if (c.filter === 'QUATERNION') {
        input = MeshoptEncoder.encodeFilterQuat(floats(), c.count, c.stride, c.bits);
      } else if (c.filter === 'EXPONENTIAL') {
        input = MeshoptEncoder.encodeFilterExp(floats(), c.count, c.stride, c.bits);
      } else if (c.filter === 'COLOR') {
        input = MeshoptEncoder.encodeFilterColor(floats(), c.count, c.stride, c.bits);
      }
      // Attributes at compression level 3 (encodeGltfBuffer uses 2), where the encoder also
      // tries version 1's XOR deltas.
      const encoded = c.level === 3
        ? MeshoptEncoder.encodeVertexBufferLevel(input, c.count, c.stride, 3, c.version)
        : MeshoptEncoder.encodeGltfBuffer(input, c.count, c.stride, c.mode, c.version);
      fs.writeFileSync(file('enc'), encoded);
    }
    const encoded = new Uint8Array(fs.readFileSync(file('enc')));
    const decoded = new Uint8Array(c.count * c.stride);
    MeshoptDecoder.decodeGltfBuffer(decoded, c.count, c.stride, encoded, c.mode, c.filter);
    fs.writeFileSync(file('ref'), decoded);
  }
}

main().catch((e) => {
  console.error('meshopt reference failed: ' + e);
  process.exit(2);
});
