// Parse KTX2 files with ktx-parse (an independent parser) and print what it read as JSON:
//   node ktx_dump.mjs PATH_TO_KTX_PARSE_INDEX_MJS FILE...
// Key-value values are printed as text without their terminating NUL; level data
// in hex as the file stores it (zstd-compressed where the file is supercompressed).
import { readFileSync } from 'fs';
import { pathToFileURL } from 'url';

const { read } = await import(pathToFileURL(process.argv[2]).href);
const out = [];
for (const file of process.argv.slice(3)) {
  const c = read(new Uint8Array(readFileSync(file)));
  const d = c.dataFormatDescriptor[0];
  const keyValue = {};
  for (const [k, v] of Object.entries(c.keyValue)) {
    const text = typeof v === 'string' ? v : new TextDecoder().decode(v);
    keyValue[k] = text.endsWith('\0') ? text.slice(0, -1) : text;
  }
  out.push({
    file,
    vkFormat: c.vkFormat,
    typeSize: c.typeSize,
    pixelWidth: c.pixelWidth,
    pixelHeight: c.pixelHeight,
    pixelDepth: c.pixelDepth,
    layerCount: c.layerCount,
    faceCount: c.faceCount,
    supercompressionScheme: c.supercompressionScheme,
    dfd: {
      colorModel: d.colorModel,
      colorPrimaries: d.colorPrimaries,
      transferFunction: d.transferFunction,
      texelBlockDimension: Array.from(d.texelBlockDimension),
      bytesPlane: Array.from(d.bytesPlane),
      samples: d.samples.map((s) => ({
        bitOffset: s.bitOffset,
        bitLength: s.bitLength,
        channelType: s.channelType,
        lower: s.sampleLower >>> 0,
        upper: s.sampleUpper >>> 0,
      })),
    },
    keyValue,
    levels: c.levels.map((l) => ({
      data: Buffer.from(l.levelData).toString('hex'),
      byteOffset: l.levelData.byteOffset,
      uncompressedByteLength: Number(l.uncompressedByteLength),
    })),
  });
}
console.log(JSON.stringify(out));
