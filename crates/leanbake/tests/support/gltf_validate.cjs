// Validate a glTF asset with the Khronos glTF validator and print its report's issues as JSON:
//   node gltf_validate.cjs PATH_TO_GLTF_VALIDATOR_PACKAGE ASSET
// External resources (buffers, images) are read from beside the asset.
const validator = require(process.argv[2]);
const fs = require('fs');
const path = require('path');

const asset = process.argv[3];
const resource = (uri) =>
  new Promise((resolve, reject) => {
    try {
      resolve(new Uint8Array(fs.readFileSync(path.join(path.dirname(asset), decodeURIComponent(uri)))));
    } catch (e) {
      reject(e.toString());
    }
  });
validator
  .validateBytes(new Uint8Array(fs.readFileSync(asset)), { uri: asset, externalResourceFunction: resource })
  .then((report) => console.log(JSON.stringify(report.issues)))
  .catch((e) => {
    console.error(e);
    process.exit(1);
  });
