// KTX 2.0 through an independent implementation: the npm package `ktx-parse` (found through
// NODE_PATH). Two modes, for tests/ktx2_independent.rs:
//
//   node tests/ktx2_parse.js describe FILE
//     Parses FILE with ktx-parse and prints one `name=value` line per field it found: the
//     header, the first DFD block and its samples, each level's file offset and lengths, and the
//     key/value keys. Exits 1 when ktx-parse refuses the file.
//
//   node tests/ktx2_parse.js write OUT VKFORMAT WIDTH HEIGHT LEVEL0 [LEVEL1 ...]
//     Writes OUT with ktx-parse from raw level files (level 0 first, each already in the
//     format's layout). The descriptor is filled in here from the KTX 2.0 / Khronos Data Format
//     specifications, not from tessera: RGBSDA R8G8 or BC5 (model 132), BT.709, linear.
const fs = require('fs');
const { pathToFileURL } = require('url');

async function main() {
  // ktx-parse ships as an ES module: resolve it through NODE_PATH like a CommonJS package, then
  // import it by file URL (works on every Node version that has dynamic import).
  const ktx = await import(pathToFileURL(require.resolve('ktx-parse')).href);
  const [mode, ...args] = process.argv.slice(2);
  if (mode === 'describe') return describe(ktx, args[0]);
  if (mode === 'write') return write(ktx, args);
  throw new Error(`unknown mode ${mode}`);
}

function describe(ktx, file) {
  const bytes = new Uint8Array(fs.readFileSync(file));
  const c = ktx.read(bytes);
  const out = [];
  const put = (k, v) => out.push(`${k}=${v}`);
  for (const k of ['vkFormat', 'typeSize', 'pixelWidth', 'pixelHeight', 'pixelDepth', 'layerCount',
    'faceCount', 'levelCount', 'supercompressionScheme']) {
    put(k, c[k]);
  }
  put('dfdBlocks', c.dataFormatDescriptor.length);
  const d = c.dataFormatDescriptor[0];
  for (const k of ['vendorId', 'descriptorType', 'versionNumber', 'colorModel', 'colorPrimaries',
    'transferFunction', 'flags']) {
    put(`dfd.${k}`, d[k]);
  }
  put('dfd.texelBlockDimension', d.texelBlockDimension.join(','));
  put('dfd.bytesPlane', d.bytesPlane.join(','));
  put('dfd.samples', d.samples.length);
  d.samples.forEach((s, i) => {
    put(`sample${i}.bitOffset`, s.bitOffset);
    put(`sample${i}.bitLength`, s.bitLength);
    put(`sample${i}.channelType`, s.channelType);
    put(`sample${i}.samplePosition`, s.samplePosition.join(','));
    put(`sample${i}.sampleLower`, s.sampleLower >>> 0);
    put(`sample${i}.sampleUpper`, s.sampleUpper >>> 0);
  });
  put('levels', c.levels.length);
  c.levels.forEach((l, i) => {
    // levelData is a view into the file's bytes, so its offset within them is the file offset.
    put(`level${i}.byteOffset`, l.levelData.byteOffset - bytes.byteOffset);
    put(`level${i}.byteLength`, l.levelData.byteLength);
    put(`level${i}.uncompressedByteLength`, l.uncompressedByteLength);
  });
  put('keys', Object.keys(c.keyValue).sort().join(','));
  console.log(out.join('\n'));
}

function write(ktx, [outFile, vkFormat, width, height, ...levelFiles]) {
  const c = ktx.createDefaultContainer();
  c.vkFormat = Number(vkFormat);
  c.pixelWidth = Number(width);
  c.pixelHeight = Number(height);
  c.levelCount = levelFiles.length;
  c.levels = levelFiles.map((f) => {
    const levelData = new Uint8Array(fs.readFileSync(f));
    return { levelData, uncompressedByteLength: levelData.byteLength };
  });
  const d = c.dataFormatDescriptor[0];
  d.colorPrimaries = ktx.KHR_DF_PRIMARIES_BT709;
  d.transferFunction = ktx.KHR_DF_TRANSFER_LINEAR;
  if (c.vkFormat === ktx.VK_FORMAT_R8G8_UNORM) {
    d.colorModel = ktx.KHR_DF_MODEL_RGBSDA;
    d.texelBlockDimension = [0, 0, 0, 0];
    d.bytesPlane = [2, 0, 0, 0, 0, 0, 0, 0];
    d.samples = [0, 1].map((channel) => ({
      bitOffset: 8 * channel, bitLength: 7, channelType: channel,
      samplePosition: [0, 0, 0, 0], sampleLower: 0, sampleUpper: 255,
    }));
  } else if (c.vkFormat === ktx.VK_FORMAT_BC5_UNORM_BLOCK) {
    d.colorModel = 132; // KHR_DF_MODEL_BC5 (Khronos Data Format 1.3, table "BC5 channels")
    d.texelBlockDimension = [3, 3, 0, 0];
    d.bytesPlane = [16, 0, 0, 0, 0, 0, 0, 0];
    d.samples = [0, 1].map((channel) => ({
      bitOffset: 64 * channel, bitLength: 63, channelType: channel,
      samplePosition: [0, 0, 0, 0], sampleLower: 0, sampleUpper: 0xffffffff,
    }));
  } else {
    throw new Error(`vkFormat ${c.vkFormat} is not one this script writes`);
  }
  fs.writeFileSync(outFile, ktx.write(c));
}

main().catch((e) => {
  console.error('ktx-parse failed: ' + (e && e.message ? e.message : e));
  process.exit(1);
});
