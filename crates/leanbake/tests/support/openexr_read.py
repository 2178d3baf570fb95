# Read EXR files with the OpenEXR python module (the reference implementation's binding, an
# independent reader) and print what it made of each as JSON:
#   python3 openexr_read.py FILE... prints [{"compression": NAME, "size": [W, H],
#   "dtype": "float16"|"float32", "sha256": HEX} or {"error": MESSAGE}, ...], one entry per
#   file. The binding reads the base level only: the digest is of level 0's R, G, B, A (those
#   the file has: R alone in a one-channel texture) interleaved, little-endian.
import hashlib
import json
import sys

import numpy as np
import OpenEXR


def value(v):
    return v() if callable(v) else v


out = []
for path in sys.argv[1:]:
    try:
        part = OpenEXR.File(path, separate_channels=True).parts[0]
        names = [c for c in "RGBA" if c in part.channels]
        rgba = np.stack([part.channels[c].pixels for c in names], axis=-1)
        le = rgba.astype(rgba.dtype.newbyteorder("<"), copy=False)
        out.append({
            "compression": str(value(part.compression)),
            "size": [int(value(part.width)), int(value(part.height))],
            "dtype": str(rgba.dtype),
            "sha256": hashlib.sha256(np.ascontiguousarray(le).tobytes()).hexdigest(),
        })
    except Exception as e:  # the binding's refusals come as several exception types
        out.append({"error": f"{type(e).__name__}: {e}"})
json.dump(out, sys.stdout)
